// Writes the hand_frame_fuzz seeds: every frame of the Leap excerpts in
// <corpus>/leap_json/, converted by the Leap reader, serialized as a tracker
// sends it (with a session id and a sequence) into <corpus>/hand_frame/.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "clients/leap/leap_json.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_hand_frame_seeds CORPUS_DIR\n");
    return 2;
  }
  const fs::path corpus = argv[1];
  fs::create_directories(corpus / "hand_frame");
  int written = 0;
  for (const auto& f : fs::directory_iterator(corpus / "leap_json")) {
    auto rec = democap::leap::LoadLeapJson(f.path().string());
    if (!rec.ok()) {
      std::fprintf(stderr, "%s\n", rec.status().ToString().c_str());
      return 1;
    }
    for (const auto& tf : rec->frames) {
      auto frame = tf.frame;
      frame.set_session_id("1");
      const fs::path out = corpus / "hand_frame" /
                           (f.path().stem().string() + "-" + std::to_string(frame.sequence()));
      std::ofstream(out, std::ios::binary) << frame.SerializeAsString();
      ++written;
    }
  }
  std::printf("%d seeds\n", written);
  return 0;
}
