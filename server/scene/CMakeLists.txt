democap_library(democap_scene
  SOURCES assembly_loader.cc grasp_classifier.cc physics_scene.cc scene_contacts.cc scene_events.cc scene_grasps.cc
          scene_guidance.cc scene_hand_mapping.cc scene_hands.cc scene_mates.cc scene_robots.cc scene_robots_contact.cc scene_robots_insertion.cc scene_screws.cc scene_state.cc
          scene_world.cc
  DEPS democap_core democap_geometry democap_assembly democap_robot democap_proto PkgConfig::BULLET
    Eigen3::Eigen spdlog::spdlog)
