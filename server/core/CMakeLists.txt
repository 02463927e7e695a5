democap_library(democap_core
  SOURCES catalog.cc hand_mapping.cc hand_validation.cc recommended_view.cc queues.cc scene_simulator.cc session.cc session_manager.cc
          tick_scheduler.cc tick_stats.cc transforms.cc csv_export.cc resimulate.cc stored_tick.cc
  DEPS democap_proto democap_storage democap_common Eigen3::Eigen spdlog::spdlog Threads::Threads)
# Stored with every session (Session.server_version).
target_compile_definitions(democap_core PRIVATE DEMOCAP_VERSION="${PROJECT_VERSION}")
