#include "server/robot/workcell_loader.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <filesystem>

#include "server/common/input_text.h"
#include "server/core/transforms.h"
#include "server/robot/workcell_spec.h"

namespace democap::robot {
namespace {

namespace fs = std::filesystem;
namespace v1 = democap::v1;

Status CountMatches(const std::string& where, int values, int joints) {
  if (values == 0 || values == joints) return Status::Ok();
  return InvalidArgument(where + ": " + std::to_string(values) + " values for " +
                         std::to_string(joints) + " joints");
}

// The one place a robot's kinematics are loaded; its errors go behind the
// spec's field.
Result<RobotKinematics> LoadRobot(const std::string& where, const std::string& folder,
                                  const v1::RobotSpec& r) {
  auto kin = RobotKinematics::Load((fs::path(folder) / r.urdf()).string(), r);
  if (!kin.ok()) return Status(kin.status().code(), where + ".urdf: " + kin.status().message());
  const int n = kin->dof();
  // home_rad's count and limits are checked by Load.
  DEMOCAP_RETURN_IF_ERROR(
      CountMatches(where + ".controller_offset_rad", r.controller_offset_rad_size(), n));
  DEMOCAP_RETURN_IF_ERROR(CountMatches(where + ".controller_sign", r.controller_sign_size(), n));
  return kin;
}

}  // namespace

Result<std::shared_ptr<const WorkcellModel>> BuildWorkcellModel(const v1::WorkcellSpec& in,
                                                                const std::string& folder,
                                                                const std::string& file) {
  auto spec = CheckWorkcellSpec(in, folder, file);
  if (!spec.ok()) return spec.status();
  auto cell = std::make_shared<WorkcellModel>();
  cell->spec = std::move(spec).value();
  cell->folder = folder;
  cell->T_cell_fixture = core::ToEigen(cell->spec.fixture_pose());
  for (int i = 0; i < cell->spec.robots_size(); ++i) {
    auto kin =
        LoadRobot(file + ": robots[" + std::to_string(i) + "]", folder, cell->spec.robots(i));
    if (!kin.ok()) return kin.status();
    cell->robots.push_back(std::move(kin).value());
  }
  return std::shared_ptr<const WorkcellModel>(std::move(cell));
}

Result<std::shared_ptr<const WorkcellModel>> LoadWorkcellFolder(const std::string& folder) {
  auto spec = ReadWorkcellSpec(folder);
  if (!spec.ok()) return spec.status();
  return BuildWorkcellModel(*spec, folder, (fs::path(folder).filename() / kWorkcellFile).string());
}

Status WorkcellCatalog::Add(std::shared_ptr<const WorkcellModel> cell) {
  const std::string name = cell->spec.name();
  if (cells_.count(name))
    return AlreadyExists("workcell '" + name + "' is defined twice (in " + cells_[name]->folder +
                         " and " + cell->folder + ")");
  cells_[name] = std::move(cell);
  return Status::Ok();
}

Result<std::shared_ptr<const WorkcellModel>> WorkcellCatalog::Find(const std::string& name) const {
  auto it = cells_.find(name);
  if (it == cells_.end())
    return NotFound("workcell " + QuoteInput(name, kMaxNameBytes) +
                    " not found (workcells: " + Names() + ")");
  return it->second;
}

std::vector<std::shared_ptr<const WorkcellModel>> WorkcellCatalog::All() const {
  std::vector<std::shared_ptr<const WorkcellModel>> out;
  for (const auto& [name, cell] : cells_) out.push_back(cell);
  return out;
}

std::string WorkcellCatalog::Names() const {
  std::string s;
  for (const auto& [name, cell] : cells_) s += (s.empty() ? "" : ", ") + name;
  return s.empty() ? "none" : s;
}

Result<std::unique_ptr<WorkcellCatalog>> LoadWorkcells(const std::string& dir) {
  auto catalog = std::make_unique<WorkcellCatalog>();
  if (dir.empty()) return catalog;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return NotFound("--workcells " + dir + ": not a folder");
  std::vector<fs::path> folders;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_directory() && fs::exists(e.path() / kWorkcellFile)) folders.push_back(e.path());
  std::sort(folders.begin(), folders.end());
  for (const auto& f : folders) {
    auto cell = LoadWorkcellFolder(f.string());
    if (!cell.ok()) return cell.status();
    DEMOCAP_RETURN_IF_ERROR(catalog->Add(*cell));
    SPDLOG_INFO("workcell '{}' ({} robots, {} obstacles)", (*cell)->spec.name(),
                (*cell)->robots.size(), (*cell)->spec.obstacles_size());
  }
  return catalog;
}

}  // namespace democap::robot
