#include "server/core/scene.h"

namespace democap::core {
namespace {

// Hands only: nothing to simulate besides the hands already in the frame.
class HandsOnlyScene final : public SceneSimulator {
 public:
  void Step(const TickHands&, democap::v1::Frame*) override {}
};

}  // namespace

std::unique_ptr<SceneSimulator> AssemblyModel::NewScene() const {
  return std::make_unique<HandsOnlyScene>();
}

}  // namespace democap::core
