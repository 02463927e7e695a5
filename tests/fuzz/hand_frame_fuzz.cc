// libFuzzer target: ValidateHandFrame (server/core/hand_validation.h) over
// arbitrary HandFrame bytes, as a tracker's StreamHands sends them. Bytes
// that do not parse are what gRPC refuses before the server sees them; every
// message that parses must be accepted or refused with INVALID_ARGUMENT.
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "democap/v1/hand.pb.h"
#include "server/core/hand_validation.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  democap::v1::HandFrame frame;
  if (!frame.ParseFromArray(data, static_cast<int>(size))) return 0;
  const auto st = democap::core::ValidateHandFrame(frame);
  if (!st.ok() && (st.code() != democap::Code::kInvalidArgument || st.message().empty())) {
    std::fprintf(stderr, "hand_frame_fuzz: code %d, message '%s'\n", static_cast<int>(st.code()),
                 st.message().c_str());
    std::abort();
  }
  return 0;
}
