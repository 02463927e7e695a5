# The workcell spec's checks and loader and the robot program's emitters
# (issue 12, items 1 and 8), included from server/CMakeLists.txt after the
# modules: the loader links the kinematics (democap_robot,
# server/robot/CMakeLists.txt).
democap_library(democap_robot_emit
  SOURCES robot/program_emitters.cc robot/emit_krl.cc robot/emit_urscript.cc
  DEPS democap_common democap_proto)
democap_library(democap_workcell_spec
  SOURCES robot/workcell_spec.cc
  DEPS democap_common democap_geometry democap_proto)
democap_library(democap_workcells
  SOURCES robot/workcell_loader.cc
  DEPS democap_workcell_spec democap_robot democap_robot_emit spdlog::spdlog Eigen3::Eigen)

# Installed as <prefix>/share/democap/workcells, where an installed
# democap-server looks by default: every workcell folder and the robot
# models they name (models/, with their licences).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/server/workcells/ DESTINATION share/democap/workcells)
