# Included from server/robot/CMakeLists.txt: the collision world (FCL) and
# the C-space gross-motion planner (OMPL), issue 13 items 1-2, are built
# into democap_robot (the compile uses them); this name stays for the
# targets that link only them.
add_library(democap_robot_gross INTERFACE)
target_link_libraries(democap_robot_gross INTERFACE democap_robot)
