add_executable(hybridmap main.cc run_command.cc eval_command.cc eval_depth_command.cc
  eval_skeletons_command.cc eval_trajectory_command.cc track_command.cc tracking_cli.cc sim_command.cc serve_command.cc config_command.cc config_reference.cc detect_command.cc drone_command.cc)
target_link_libraries(hybridmap PRIVATE hybridmap::drone hybridmap::server hybridmap::eval hybridmap::depth hybridmap::sim hybridmap::client hybridmap::tracking CLI11::CLI11)
target_compile_definitions(hybridmap PRIVATE
  HYBRIDMAP_DEFAULT_INPUT="${PROJECT_SOURCE_DIR}/data/hololens-000-subset")
set_target_properties(hybridmap PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
set_source_files_properties(sim_command.cc drone_command.cc PROPERTIES COMPILE_DEFINITIONS HYBRIDMAP_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

# docs/config.md is made from the declarations: the test fails when it is stale.
hybridmap_test(config_reference_test
  SOURCES config_reference_test.cc config_reference.cc
  DEPS hybridmap::server hybridmap::sim hybridmap::tracking)
