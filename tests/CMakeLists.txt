hybridmap_test(hololens_fusion_test
  SOURCES hololens_fusion_test.cc
  DEPS hybridmap::mapping hybridmap::eval hybridmap::io
  LABELS integration)

hybridmap_test(run_app_test
  SOURCES run_app_test.cc
  DEPS hybridmap::io nlohmann_json::nlohmann_json
  LABELS integration)
target_compile_definitions(run_app_test PRIVATE HYBRIDMAP_BINARY="$<TARGET_FILE:hybridmap>")
add_dependencies(run_app_test hybridmap)

hybridmap_test(depopulation_test
  SOURCES depopulation_test.cc
  DEPS hybridmap::server hybridmap::sim hybridmap::eval
  LABELS integration)

hybridmap_test(people_masker_test
  SOURCES people_masker_test.cc
  DEPS hybridmap::people hybridmap::sim hybridmap::eval
  LABELS integration)

hybridmap_test(run_people_test
  SOURCES run_people_test.cc
  DEPS hybridmap::server hybridmap::sim hybridmap::eval
  LABELS "integration;model")

hybridmap_test(skeleton_accuracy_test
  SOURCES skeleton_accuracy_test.cc
  DEPS hybridmap::server hybridmap::sim hybridmap::eval
  LABELS "integration;model")

hybridmap_test(people_masks_test
  SOURCES people_masks_test.cc
  DEPS hybridmap::server hybridmap::people hybridmap::sim hybridmap::eval hybridmap::io
       nlohmann_json::nlohmann_json
  LABELS model)

hybridmap_test(body_fitting_sim_test
  SOURCES body_fitting_test.cc
  DEPS hybridmap::people hybridmap::sim hybridmap::eval
  LABELS integration)

hybridmap_test(people_recall_test
  SOURCES people_recall_test.cc
  DEPS hybridmap::people hybridmap::sim hybridmap::io nlohmann_json::nlohmann_json
  LABELS model)

hybridmap_test(body_plausibility_sim_test
  SOURCES body_plausibility_test.cc
  DEPS hybridmap::server hybridmap::people hybridmap::sim hybridmap::io
       nlohmann_json::nlohmann_json
  LABELS integration)

hybridmap_test(track_app_test
  SOURCES track_app_test.cc
  DEPS hybridmap::io nlohmann_json::nlohmann_json
  LABELS integration)
target_compile_definitions(track_app_test PRIVATE HYBRIDMAP_BINARY="$<TARGET_FILE:hybridmap>")
add_dependencies(track_app_test hybridmap)

hybridmap_test(drone_closed_loop_test
  SOURCES drone_closed_loop_test.cc
  DEPS hybridmap::drone hybridmap::server hybridmap::eval
  LABELS "integration;model")
