// libFuzzer target: the web bridge's handling of what the page sends
// (clients/web/bridge_api.h): an HTTP request target, split and decoded by
// ParseTarget and answered by Backend::Handle, whose routes check every
// parameter before they call the capture server. The backend's channel goes
// to a closed loopback port, so a request that passes its checks ends in the
// RPC error path (UNAVAILABLE, 503) at once; every answer must be a JSON body
// with an HTTP status the bridge documents.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "clients/web/bridge_api.h"

namespace web = democap::web::internal;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // Port 1 (tcpmux) listens nowhere here: connecting is refused at once.
  static web::Backend backend("127.0.0.1:1");
  std::string path;
  web::Params params;
  web::Reply reply;
  if (auto bad = web::ParseTarget(std::string_view(reinterpret_cast<const char*>(data), size),
                                  &path, &params)) {
    reply = *bad;
  } else if (path.rfind("/api/", 0) == 0) {
    reply = backend.Handle(path, params);
  } else {
    return 0;  // a static file: WebBridge::Impl::StaticFile, not reached here
  }
  const bool known = reply.status == 200 || reply.status == 400 || reply.status == 404 ||
                     reply.status == 409 || reply.status == 502 || reply.status == 503;
  if (!known || !nlohmann::json::accept(reply.body)) {
    std::fprintf(stderr, "web_request_fuzz: HTTP %d, body '%s'\n", reply.status,
                 reply.body.substr(0, 200).c_str());
    std::abort();
  }
  return 0;
}
