#include "clients/common/grpc_client.h"

#include <fstream>
#include <sstream>

namespace democap::client {

std::shared_ptr<grpc::Channel> OpenChannel(const std::string& address,
                                           const ChannelOptions& options) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(kMaxReceiveMessageBytes);
  if (options.quick_reconnect) {
    args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 200);
    args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 200);
    args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  }
  if (options.tls_ca_pem.empty())
    return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
  grpc::SslCredentialsOptions ssl;
  ssl.pem_root_certs = options.tls_ca_pem;
  ssl.pem_cert_chain = options.tls_cert_pem;
  ssl.pem_private_key = options.tls_key_pem;
  auto creds = grpc::SslCredentials(ssl);
  if (!options.token.empty())
    creds = grpc::CompositeChannelCredentials(creds, grpc::AccessTokenCredentials(options.token));
  return grpc::CreateCustomChannel(address, creds, args);
}

std::string ReadPemFile(const std::string& path, const char* flag, std::string* out) {
  std::ifstream in(path);
  if (!in) return std::string(flag) + " " + path + ": cannot be read";
  std::stringstream text;
  text << in.rdbuf();
  *out = text.str();
  if (out->find("-----BEGIN ") == std::string::npos)
    return std::string(flag) + " " + path + ": not a PEM file";
  return "";
}

std::string LoadSecurity(const std::string& ca_path, const std::string& cert_path,
                         const std::string& key_path, const std::string& token,
                         ChannelOptions* options) {
  if (cert_path.empty() != key_path.empty())
    return "--tls-cert and --tls-key: give both or neither";
  if (ca_path.empty() && !cert_path.empty())
    return "--tls-cert needs --tls-ca (the CA that signed the server's certificate)";
  if (ca_path.empty() && !token.empty())
    return "--token needs TLS (--tls-ca): a token sent in plaintext can be read off the wire";
  std::string error;
  if (!ca_path.empty() && !(error = ReadPemFile(ca_path, "--tls-ca", &options->tls_ca_pem)).empty())
    return error;
  if (!cert_path.empty() &&
      (!(error = ReadPemFile(cert_path, "--tls-cert", &options->tls_cert_pem)).empty() ||
       !(error = ReadPemFile(key_path, "--tls-key", &options->tls_key_pem)).empty()))
    return error;
  options->token = token;
  return "";
}

std::string GrpcCodeName(grpc::StatusCode code) {
  // In the order of grpc::StatusCode (0..16).
  static const char* kNames[] = {"OK",
                                 "CANCELLED",
                                 "UNKNOWN",
                                 "INVALID_ARGUMENT",
                                 "DEADLINE_EXCEEDED",
                                 "NOT_FOUND",
                                 "ALREADY_EXISTS",
                                 "PERMISSION_DENIED",
                                 "RESOURCE_EXHAUSTED",
                                 "FAILED_PRECONDITION",
                                 "ABORTED",
                                 "OUT_OF_RANGE",
                                 "UNIMPLEMENTED",
                                 "INTERNAL",
                                 "UNAVAILABLE",
                                 "DATA_LOSS",
                                 "UNAUTHENTICATED"};
  const int c = static_cast<int>(code);
  return c >= 0 && c <= 16 ? kNames[c] : std::to_string(c);
}

std::string DescribeStatus(const grpc::Status& status) {
  return GrpcCodeName(status.error_code()) + ": " + status.error_message();
}

}  // namespace democap::client
