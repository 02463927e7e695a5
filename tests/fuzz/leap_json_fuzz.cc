// libFuzzer target: the Leap JSON reader (clients/leap/leap_json.h) over
// arbitrary bytes. Any input must give a recording or a Status, never a
// crash, a sanitizer report or an exception; a recording it gives must keep
// the header's promises (timestamps strictly increasing, at most two hands).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "clients/leap/leap_json.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto r = democap::leap::ParseLeapJson(std::string_view(reinterpret_cast<const char*>(data), size),
                                        "fuzz.json");
  if (!r.ok()) return 0;
  const auto& rec = r.value();
  int64_t last = -1;
  for (const auto& f : rec.frames) {
    if (f.t_us <= last || f.frame.hands_size() > 2) {
      std::fprintf(stderr, "leap_json_fuzz: t_us %lld after %lld, %d hands\n",
                   static_cast<long long>(f.t_us), static_cast<long long>(last),
                   f.frame.hands_size());
      std::abort();
    }
    last = f.t_us;
  }
  return 0;
}
