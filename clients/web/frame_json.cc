#include "clients/web/frame_json.h"

#include "server/common/proto_json.h"

namespace democap::web {
namespace {

using nlohmann::json;

json Vec(const democap::v1::Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }
json QuatJson(const democap::v1::Quat& q) { return json::array({q.w(), q.x(), q.y(), q.z()}); }

json HandToJson(const democap::v1::HandState& hs) {
  const auto& h = hs.hand();
  json joints = json::array(), widths = json::array();
  // Per digit its 5 joints along the chain: the metacarpal's prev joint, then
  // each bone's next joint (Leap bones are contiguous).
  for (const auto& d : h.digits()) {
    if (d.bones_size() == 0) continue;
    const auto& b0 = d.bones(0).prev_joint_m();
    joints.insert(joints.end(), {b0.x(), b0.y(), b0.z()});
    for (const auto& b : d.bones()) {
      const auto& n = b.next_joint_m();
      joints.insert(joints.end(), {n.x(), n.y(), n.z()});
    }
    widths.push_back(d.bones(0).width_m());
  }
  json contacts = json::object();
  for (const auto& c : hs.contacts()) {
    auto& list = contacts[ShortEnumName(democap::v1::Finger_Name(c.finger()), "FINGER_")];
    if (list.is_null()) list = json::array();
    for (const auto& p : c.parts()) list.push_back(p);
  }
  json out{{"side", ShortEnumName(democap::v1::HandSide_Name(h.side()), "HAND_SIDE_")},
           {"palm", Vec(h.palm_position_m())},
           {"palm_q", QuatJson(h.palm_orientation())},
           {"grab", h.grab_strength()},
           {"pinch", h.pinch_strength()},
           {"joints", std::move(joints)},
           {"widths", std::move(widths)},
           {"contacts", std::move(contacts)},
           {"seq", hs.input_sequence()},
           {"age_us", hs.input_age_us()}};
  // With a hand mapping: the control mode and the tracked palm (docs/hand-mapping.md).
  if (hs.has_tracked()) {
    out["mode"] = ShortEnumName(democap::v1::HandControlMode_Name(hs.mode()), "HAND_CONTROL_MODE_");
    out["tracked_palm"] = Vec(hs.tracked().palm_position_m());
  }
  return out;
}

json EventToJson(const democap::v1::Event& e) {
  json out{{"tick", e.tick()},
           {"kind", ShortEnumName(democap::v1::EventKind_Name(e.kind()), "EVENT_KIND_")}};
  if (e.hand() != democap::v1::HAND_SIDE_UNSPECIFIED)
    out["hand"] = ShortEnumName(democap::v1::HandSide_Name(e.hand()), "HAND_SIDE_");
  if (!e.part().empty()) out["part"] = e.part();
  if (!e.other_part().empty()) out["other_part"] = e.other_part();
  if (!e.mate().empty()) out["mate"] = e.mate();
  if (e.value() != 0) out["value"] = e.value();
  if (!e.detail().empty()) out["detail"] = e.detail();
  return out;
}

}  // namespace

std::string ShortEnumName(const std::string& full_name, const std::string& prefix) {
  std::string n = full_name.rfind(prefix, 0) == 0 ? full_name.substr(prefix.size()) : full_name;
  for (auto& c : n) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return n;
}

nlohmann::json FrameToJson(const democap::v1::Frame& f) {
  json parts = json::array();
  for (const auto& p : f.parts())
    parts.push_back(json{
        {"name", p.instance()},
        {"p", Vec(p.pose().position_m())},
        {"q", QuatJson(p.pose().orientation())},
        {"grasped", ShortEnumName(democap::v1::GraspHolder_Name(p.grasped_by()), "GRASP_HOLDER_")},
        {"body", p.body()}});
  json hands = json::array();
  for (const auto& h : f.hands()) hands.push_back(HandToJson(h));
  json arrows = json::array();
  for (const auto& a : f.arrows())
    arrows.push_back(json{
        {"from", a.from_instance()},
        {"to", a.to_instance()},
        {"tail", Vec(a.tail_m())},
        {"head", Vec(a.head_m())},
        {"rgba", json::array({a.color().r(), a.color().g(), a.color().b(), a.color().alpha()})}});
  json events = json::array();
  for (const auto& e : f.events()) events.push_back(EventToJson(e));
  json out{{"tick", f.tick()},
           {"time_us", f.time_us()},
           {"wall_time_us", f.wall_time_us()},
           {"lateness_us", f.lateness_us()},
           {"parts", std::move(parts)},
           {"hands", std::move(hands)},
           {"arrows", std::move(arrows)},
           {"events", std::move(events)}};
  if (f.robots_size() > 0) {
    json robots = json::array();
    for (const auto& r : f.robots())
      robots.push_back(
          json{{"robot", r.robot()},
               {"q", json(std::vector<double>(r.position().begin(), r.position().end()))},
               {"sample", r.program_sample()},
               {"gripper_m", r.gripper_width_m()}});
    out["robots"] = std::move(robots);
  }
  if (f.has_tutorial())
    out["tutorial"] = json{{"part_a", f.tutorial().part_a()},
                           {"part_b", f.tutorial().part_b()},
                           {"media", f.tutorial().media()}};
  return out;
}

nlohmann::json UpdateToJson(const democap::v1::SceneUpdate& u, int64_t bridge_dropped) {
  json out{{"type", "update"},
           {"frame", FrameToJson(u.frame())},
           {"dropped_total", u.dropped_total()},
           {"dropped_since_last", u.dropped_since_last()},
           {"status",
            ShortEnumName(democap::v1::SessionStatus_Name(u.session_status()), "SESSION_STATUS_")},
           {"bridge_dropped", bridge_dropped}};
  // The recommended view (issue 14), in a session with a hand mapping.
  if (u.has_view())
    out["view"] = json{{"target", Vec(u.view().target_m())},
                       {"distance", u.view().distance_m()},
                       {"fov", u.view().fov_deg()},
                       {"mode", ShortEnumName(democap::v1::HandControlMode_Name(u.view().mode()),
                                              "HAND_CONTROL_MODE_")}};
  return out;
}

nlohmann::json ProtoToJson(const google::protobuf::Message& m) {
  auto text = MessageToJson(m, {.print_defaults = true});
  if (!text.ok()) return json{{"error", "unprintable"}};
  return json::parse(*text);
}

}  // namespace democap::web
