// Loading workcells (workcell paper §5): one folder (workcell.textproto and
// the URDFs and meshes it names) into a WorkcellModel, and a folder of such
// folders into the server's WorkcellCatalog (--workcells DIR).
// docs/robot.md describes the spec, docs/robot-program.md the controller table.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "democap/v1/workcell.pb.h"
#include "server/common/status.h"
#include "server/robot/workcell_model.h"

namespace democap::robot {

// Reads and checks `folder`/workcell.textproto (workcell_spec.h), loads each
// robot's kinematics (RobotKinematics::Load, which also checks home_rad
// against the joints) and checks that the controller table has 0 or one
// value per joint. Errors name the file, the field and the cause
// ("kr5-cell/workcell.textproto: robots[0].controller_sign: 5 values for 6
// joints"; a kinematics error behind "robots[0].urdf: "), with the
// kinematics' code (NOT_FOUND for a missing mesh).
Result<std::shared_ptr<const WorkcellModel>> LoadWorkcellFolder(const std::string& folder);

// From a spec in memory; files are looked up relative to `folder`, `file`
// names the spec in errors.
Result<std::shared_ptr<const WorkcellModel>> BuildWorkcellModel(
    const democap::v1::WorkcellSpec& spec, const std::string& folder, const std::string& file);

// The workcells a server offers. Filled before serving, then only read
// (any thread).
class WorkcellCatalog {
 public:
  // ALREADY_EXISTS naming the workcell when its name is taken.
  Status Add(std::shared_ptr<const WorkcellModel> cell);
  // NOT_FOUND naming `name` and the workcells there are.
  Result<std::shared_ptr<const WorkcellModel>> Find(const std::string& name) const;
  std::vector<std::shared_ptr<const WorkcellModel>> All() const;  // by name
  std::string Names() const;                                      // "kr5-cell, ur5-cell" or "none"

 private:
  std::map<std::string, std::shared_ptr<const WorkcellModel>> cells_;
};

// Every sub-folder of `dir` holding a workcell.textproto. An empty `dir`: an
// empty catalog. NOT_FOUND when `dir` is not a folder; the first workcell's
// error otherwise.
Result<std::unique_ptr<WorkcellCatalog>> LoadWorkcells(const std::string& dir);

}  // namespace democap::robot
