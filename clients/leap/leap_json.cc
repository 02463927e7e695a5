#include "clients/leap/leap_json.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <utility>

#include "clients/leap/json_fields.h"

namespace democap::leap {
namespace {

using internal::Field;
using internal::FieldPath;
using internal::GetBool;
using internal::GetInt;
using internal::Index;
using nlohmann::json;

// A hand's samples whose timeVisible is the device clock (see docs/leap.md)
// get the time visible of the nearest genuine sample of the same tracker hand,
// advanced by the time between them.
void RepairTimeVisible(std::vector<TimedHandFrame>& frames) {
  struct Sample {
    democap::v1::Hand* hand;
    int64_t t_us;
    double time_visible_s;  // as read
    bool device_clock;
  };
  std::map<int64_t, std::vector<Sample>> by_id;
  for (TimedHandFrame& f : frames) {
    const double device_s = static_cast<double>(f.frame.capture_time_us()) * 1e-6;
    for (democap::v1::Hand& h : *f.frame.mutable_hands()) {
      const double tv = h.time_visible_s();
      // Leap prints 6 significant digits: the device clock to within 5e-6 of itself.
      const bool device = device_s > 0 && std::abs(tv - device_s) <= 1e-5 * device_s;
      by_id[h.tracker_hand_id()].push_back({&h, f.t_us, tv, device});
    }
  }
  for (auto& [id, samples] : by_id) {
    std::vector<size_t> genuine;
    for (size_t i = 0; i < samples.size(); ++i) {
      if (!samples[i].device_clock) genuine.push_back(i);
    }
    if (genuine.empty()) continue;
    size_t g = 0;  // genuine[g] is the last genuine sample at or before i, or the first one
    for (size_t i = 0; i < samples.size(); ++i) {
      while (g + 1 < genuine.size() && genuine[g + 1] <= i) ++g;
      if (!samples[i].device_clock) continue;
      size_t ref = genuine[g];
      if (ref < i && g + 1 < genuine.size() &&
          samples[genuine[g + 1]].t_us - samples[i].t_us < samples[i].t_us - samples[ref].t_us) {
        ref = genuine[g + 1];
      }
      const double tv = samples[ref].time_visible_s +
                        static_cast<double>(samples[i].t_us - samples[ref].t_us) * 1e-6;
      samples[i].hand->set_time_visible_s(std::max(0.0, tv));
    }
  }
}

// Builds the document as json::parse does, but keeps the position of any
// failure (json::parse reports a number overflow, e.g. 1e999, without one).
class PositionedDomBuilder {
 public:
  explicit PositionedDomBuilder(json& root) : dom_(root, /*allow_exceptions=*/false) {}

  bool null() { return dom_.null(); }
  bool boolean(bool v) { return dom_.boolean(v); }
  bool number_integer(json::number_integer_t v) { return dom_.number_integer(v); }
  bool number_unsigned(json::number_unsigned_t v) { return dom_.number_unsigned(v); }
  bool number_float(json::number_float_t v, const json::string_t& s) {
    return dom_.number_float(v, s);
  }
  bool string(json::string_t& v) { return dom_.string(v); }
  bool binary(json::binary_t& v) { return dom_.binary(v); }
  bool start_object(std::size_t n) { return dom_.start_object(n); }
  bool key(json::string_t& v) { return dom_.key(v); }
  bool end_object() { return dom_.end_object(); }
  bool start_array(std::size_t n) { return dom_.start_array(n); }
  bool end_array() { return dom_.end_array(); }
  template <class Exception>
  bool parse_error(std::size_t chars_read, const std::string& /*last_token*/, const Exception& e) {
    failed_ = true;
    chars_read_ = chars_read;
    cause_ = e.what();
    return false;
  }

  bool failed() const { return failed_; }
  size_t chars_read() const { return chars_read_; }
  // nlohmann's message without its "[json.exception.…] " and "parse error at line …: " prefixes.
  std::string cause() const {
    std::string c = cause_;
    if (c.rfind("[json.exception.", 0) == 0 && c.find("] ") != std::string::npos) {
      c.erase(0, c.find("] ") + 2);
    }
    if (c.rfind("parse error at line ", 0) == 0 && c.find(": ") != std::string::npos) {
      c.erase(0, c.find(": ") + 2);
    }
    return c;
  }

 private:
  nlohmann::detail::json_sax_dom_parser<json> dom_;
  bool failed_ = false;
  size_t chars_read_ = 0;
  std::string cause_;
};

Status MalformedJson(std::string_view text, const PositionedDomBuilder& b,
                     const std::string& name) {
  // The parser counts characters read, up to and including the offending one.
  const size_t offset = std::min(b.chars_read() > 0 ? b.chars_read() - 1 : 0, text.size());
  size_t line = 1, column = 1;
  for (size_t i = 0; i < offset; ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return InvalidArgument(name + ": malformed JSON at byte offset " + std::to_string(offset) +
                         " (line " + std::to_string(line) + ", column " + std::to_string(column) +
                         "): " + b.cause());
}

}  // namespace

Result<LeapRecording> ParseLeapJson(std::string_view text, const std::string& name_for_errors) {
  const std::string& name = name_for_errors;
  json doc;
  PositionedDomBuilder builder(doc);
  json::sax_parse(text.begin(), text.end(), &builder);
  if (builder.failed()) return MalformedJson(text, builder, name);
  if (!doc.is_object()) {
    return InvalidArgument(name + ": expected a JSON object with \"frames\", got " +
                           doc.type_name());
  }
  auto frames_it = doc.find("frames");
  if (frames_it == doc.end()) {
    return InvalidArgument(name + ": \"frames\" is missing (not a Leap recording?)");
  }
  const json& frames = *frames_it;
  if (!frames.is_array()) {
    return InvalidArgument(name + ": frames: expected an array, got " + frames.type_name());
  }
  if (frames.empty()) return InvalidArgument(name + ": frames: empty");

  LeapRecording rec;
  rec.path = name;
  rec.frames.reserve(frames.size());
  int64_t first_ts = 0, prev_ts = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    const json& frame = frames[i];
    const std::string fp = Index(name + ": frames", i);
    if (!frame.is_object()) {
      return InvalidArgument(fp + ": expected an object, got " + frame.type_name());
    }
    int64_t ts;
    LEAP_ASSIGN_OR_RETURN(ts, GetInt(frame, fp, "timestamp"));
    if (i == 0) {
      first_ts = ts;
    } else if (ts <= prev_ts) {
      return InvalidArgument(FieldPath(fp, "timestamp") + ": " + std::to_string(ts) +
                             " is not after frames[" + std::to_string(i - 1) + "]'s " +
                             std::to_string(prev_ts));
    }
    prev_ts = ts;

    const json* hands;
    LEAP_ASSIGN_OR_RETURN(hands, Field(frame, fp, "hands"));
    if (!hands->is_array()) {
      return InvalidArgument(FieldPath(fp, "hands") + ": expected an array, got " +
                             hands->type_name());
    }
    if (hands->size() > 2) {
      return InvalidArgument(FieldPath(fp, "hands") + ": " + std::to_string(hands->size()) +
                             " hands; a HandFrame holds at most one per side");
    }
    // Hand ids, to match pointables by handId.
    std::vector<int64_t> ids;
    for (size_t h = 0; h < hands->size(); ++h) {
      const std::string hp = Index(FieldPath(fp, "hands"), h);
      if (!(*hands)[h].is_object()) {
        return InvalidArgument(hp + ": expected an object, got " + (*hands)[h].type_name());
      }
      int64_t id;
      LEAP_ASSIGN_OR_RETURN(id, GetInt((*hands)[h], hp, "id"));
      for (size_t k = 0; k < ids.size(); ++k) {
        if (ids[k] == id) {
          return InvalidArgument(FieldPath(hp, "id") + ": " + std::to_string(id) +
                                 " is also hands[" + std::to_string(k) + "]'s id");
        }
      }
      ids.push_back(id);
    }
    std::vector<std::vector<PointableRef>> per_hand(ids.size());
    if (!ids.empty()) {
      const json* pointables;
      LEAP_ASSIGN_OR_RETURN(pointables, Field(frame, fp, "pointables"));
      if (!pointables->is_array()) {
        return InvalidArgument(FieldPath(fp, "pointables") + ": expected an array, got " +
                               pointables->type_name());
      }
      for (size_t k = 0; k < pointables->size(); ++k) {
        const json& p = (*pointables)[k];
        const std::string pp = Index(FieldPath(fp, "pointables"), k);
        if (!p.is_object()) {
          return InvalidArgument(pp + ": expected an object, got " + p.type_name());
        }
        // Tools (pens, sticks) are pointables too, but not fingers.
        if (p.contains("tool")) {
          bool tool;
          LEAP_ASSIGN_OR_RETURN(tool, GetBool(p, pp, "tool"));
          if (tool) continue;
        }
        int64_t hand_id;
        LEAP_ASSIGN_OR_RETURN(hand_id, GetInt(p, pp, "handId"));
        for (size_t h = 0; h < ids.size(); ++h) {
          if (ids[h] == hand_id) per_hand[h].push_back({&p, k});
        }
        // A pointable of no listed hand (a lone finger, an old frame's) is ignored.
      }
    }

    TimedHandFrame out;
    out.t_us = ts - first_ts;
    out.frame.set_sequence(i);
    out.frame.set_capture_time_us(ts);
    for (size_t h = 0; h < ids.size(); ++h) {
      democap::v1::Hand hand;
      LEAP_ASSIGN_OR_RETURN(hand, ConvertHand((*hands)[h], per_hand[h], fp, h));
      for (const democap::v1::Hand& other : out.frame.hands()) {
        if (other.side() == hand.side()) {
          return InvalidArgument(Index(FieldPath(fp, "hands"), h) + ": a second " +
                                 (hand.side() == democap::v1::HAND_SIDE_LEFT ? "left" : "right") +
                                 " hand; a HandFrame holds at most one per side");
        }
      }
      *out.frame.add_hands() = std::move(hand);
    }
    rec.max_hands = std::max(rec.max_hands, out.frame.hands_size());
    rec.frames.push_back(std::move(out));
  }
  RepairTimeVisible(rec.frames);
  rec.duration_us = rec.frames.back().t_us;
  return rec;
}

Result<LeapRecording> LoadLeapJson(const std::string& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(status)) return NotFound(path + ": no such file");
  if (!std::filesystem::is_regular_file(status)) {
    return IoError(path + ": not a regular file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError(path + ": cannot open: " + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return IoError(path + ": read failed: " + std::strerror(errno));
  Result<LeapRecording> rec = ParseLeapJson(text.str(), path);
  if (rec.ok()) rec->path = path;
  return rec;
}

}  // namespace democap::leap
