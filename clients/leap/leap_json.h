// Reader for Leap Motion recordings in the JSON frame format of the Leap
// service's WebSocket protocol v6 (as leap.js and leapjs-playback write it):
// millimetres, device clock in microseconds. Converts each frame into a
// democap.v1.HandFrame in the democap hand model (metres, unit quaternions
// w,x,y,z, Leap bone bases). docs/leap.md describes every conversion rule, the
// metacarpal reconstruction and its numbers, and what the real recordings in
// tests/data/leap/ contain.
//
// All functions are pure (no globals) and may be called from any thread.
// Expected failures come back as a Status whose message names the input, the
// place ("frames[12].hands[0].palmNormal", "frames[3].pointables[7].width")
// and the cause; nothing throws.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "democap/v1/hand.pb.h"
#include "server/common/status.h"

namespace democap::leap {

// One frame of a recording.
struct TimedHandFrame {
  int64_t t_us = 0;  // since the recording's first frame
  // hands filled; capture_time_us = the device timestamp; sequence = the
  // 0-based frame index; session_id empty; no tracker_pose.
  democap::v1::HandFrame frame;
};

struct LeapRecording {
  std::string path;                    // as given to LoadLeapJson, or name_for_errors
  std::vector<TimedHandFrame> frames;  // in file order, timestamps strictly increasing
  int64_t duration_us = 0;             // last frame's t_us
  int max_hands = 0;                   // most hands in any one frame (0..2)
};

// Reads and converts the whole file. NOT_FOUND / IO_ERROR when it cannot be
// read; otherwise as ParseLeapJson with the path as the name.
Result<LeapRecording> LoadLeapJson(const std::string& path);

// Converts a whole recording held in memory, {"frames": [frame, ...], ...}.
// INVALID_ARGUMENT, prefixed by `name_for_errors`, when the text is not JSON
// (with the parser's byte offset, line and column), "frames" is missing or
// empty, a timestamp does not increase, a number is not finite or out of range,
// or a hand cannot be converted (see ConvertHand). Frames without hands are
// kept with an empty hands list. Also repairs the hands' time_visible_s where
// the recording put the device clock in timeVisible (docs/leap.md).
Result<LeapRecording> ParseLeapJson(std::string_view text, const std::string& name_for_errors);

// A pointable of a frame and its index in the frame's "pointables" array (for
// error messages). The json must outlive the call.
struct PointableRef {
  const nlohmann::json* json = nullptr;
  size_t index = 0;
};

// Converts one entry of a frame's "hands" array and the pointables whose
// handId is its id (tools already left out): exactly one per finger type
// 0 (thumb) .. 4 (pinky), in any order. `frame_path` prefixes error messages,
// e.g. "pinch.json: frames[3]"; `hand_index` is the hand's index in "hands".
// time_visible_s is copied unrepaired. INVALID_ARGUMENT naming the field when
// a required field is missing, of the wrong type, not finite or out of range,
// "type" is neither "left" nor "right", or a finger is missing or repeated.
Result<democap::v1::Hand> ConvertHand(const nlohmann::json& hand,
                                      const std::vector<PointableRef>& pointables,
                                      std::string_view frame_path, size_t hand_index);

}  // namespace democap::leap
