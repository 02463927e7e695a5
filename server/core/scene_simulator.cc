#include "server/core/scene_simulator.h"

namespace democap::core {
namespace {

// Hands only: nothing to simulate besides the hands already in the frame.
class HandsOnlyScene final : public SceneSimulator {
 public:
  void Step(const TickHands&, democap::v1::Frame*) override {}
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
