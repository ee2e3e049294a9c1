hybridmap_module(server
  SOURCES offline_run.cc map_outputs.cc session.cc mapping_server.cc detector_service.cc skeleton_evaluation.cc
  DEPS hybridmap::pipeline hybridmap::eval hybridmap::mapping hybridmap::depth hybridmap::people hybridmap::net hybridmap::io hybridmap::core)

hybridmap_test(server_test
  SOURCES pooled_queue_test.cc map_outputs_test.cc skeleton_evaluation_test.cc
  DEPS hybridmap::server)

hybridmap_test(detector_service_test
  SOURCES detector_service_test.cc
  DEPS hybridmap::server hybridmap::sim
  LABELS integration)

hybridmap_test(mapping_server_test
  SOURCES mapping_server_test.cc
  DEPS hybridmap::server hybridmap::client hybridmap::sim
  LABELS integration)

# The queue's tests again under ThreadSanitizer (the queue is header-only, so the whole of it is
# instrumented).
if(HYBRIDMAP_BUILD_TESTS)
  add_executable(pooled_queue_tsan_test pooled_queue_test.cc)
  target_include_directories(pooled_queue_tsan_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_options(pooled_queue_tsan_test PRIVATE -fsanitize=thread -g -O1)
  target_link_options(pooled_queue_tsan_test PRIVATE -fsanitize=thread)
  target_link_libraries(pooled_queue_tsan_test PRIVATE GTest::gtest GTest::gtest_main Threads::Threads)
  gtest_discover_tests(pooled_queue_tsan_test TEST_PREFIX "tsan."
    PROPERTIES ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1" DISCOVERY_TIMEOUT 60)
  hybridmap_label_discovered_tests(pooled_queue_tsan_test "unit;tsan")
endif()
