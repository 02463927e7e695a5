// web_probe: reads what the web tests compare the page against straight from
// the capture server's gRPC, printed as protobuf's JSON (one message a line),
// so the check does not go through the bridge under test.
//   web_probe ADDR frames SESSION FROM TO
//   web_probe ADDR assembly NAME
#include <grpcpp/grpcpp.h>

#include <cstdio>
#include <string>

#include <google/protobuf/util/json_util.h>

#include "democap/v1/archive.grpc.pb.h"
#include "democap/v1/session.grpc.pb.h"

namespace {

void Print(const google::protobuf::Message& m) {
  std::string out;
  google::protobuf::util::JsonPrintOptions o;
  o.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(m, &out, o);
  std::printf("%s\n", out.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr,
                 "usage: web_probe ADDR frames SESSION FROM TO | web_probe ADDR assembly NAME\n");
    return 2;
  }
  auto channel = grpc::CreateChannel(argv[1], grpc::InsecureChannelCredentials());
  const std::string what = argv[2];
  grpc::ClientContext ctx;
  if (what == "frames" && argc == 6) {
    democap::v1::GetFramesRequest req;
    req.set_session_id(argv[3]);
    req.set_from_tick(std::stoll(argv[4]));
    req.set_to_tick(std::stoll(argv[5]));
    auto reader = democap::v1::ArchiveService::NewStub(channel)->GetFrames(&ctx, req);
    democap::v1::Frame f;
    while (reader->Read(&f)) Print(f);
    auto st = reader->Finish();
    if (!st.ok()) return std::fprintf(stderr, "GetFrames: %s\n", st.error_message().c_str()), 1;
    return 0;
  }
  if (what == "assembly" && argc == 4) {
    democap::v1::GetAssemblyRequest req;
    req.set_name(argv[3]);
    democap::v1::Assembly a;
    auto st = democap::v1::SessionService::NewStub(channel)->GetAssembly(&ctx, req, &a);
    if (!st.ok()) return std::fprintf(stderr, "GetAssembly: %s\n", st.error_message().c_str()), 1;
    Print(a);
    return 0;
  }
  std::fprintf(stderr, "web_probe: bad arguments\n");
  return 2;
}
