#include "server/core/scene_simulator.h"

#include "server/core/hand_mapping.h"

namespace democap::core {
namespace {

// Hands only: nothing to simulate besides the hands already in the frame,
// mapped when there is a mapping (no parts, so no switching rule: the mode
// changes by override only).
class HandsOnlyScene final : public SceneSimulator {
 public:
  void Step(const TickHands& hands, democap::v1::Frame* frame) override {
    if (!mapping_) return;
    TickHands mapped = hands;
    MapHands([](int) { return std::optional<double>(); }, &*mapping_, &mapped, frame);
  }
  void SetHandMapping(const democap::v1::HandMapping& resolved) override {
    if (!mapping_) mapping_.emplace();
    SetOptions(resolved, &*mapping_);
  }

 private:
  std::optional<HandMappingState> mapping_;
};

}  // namespace

std::unique_ptr<SceneSimulator> AssemblyModel::NewScene(const SceneOverrides&) const {
  return std::make_unique<HandsOnlyScene>();
}

bool IsSceneEvent(democap::v1::EventKind kind) {
  switch (kind) {
    case democap::v1::EVENT_KIND_GRASP:
    case democap::v1::EVENT_KIND_RELEASE:
    case democap::v1::EVENT_KIND_ASSEMBLED:
    case democap::v1::EVENT_KIND_SCREW_PROGRESS:
    case democap::v1::EVENT_KIND_SCREW_DONE:
    case democap::v1::EVENT_KIND_GUIDANCE:
    case democap::v1::EVENT_KIND_TUTORIAL:
    case democap::v1::EVENT_KIND_REFUSED:
    case democap::v1::EVENT_KIND_ERROR:
      return true;
    default:
      return false;
  }
}

}  // namespace democap::core
