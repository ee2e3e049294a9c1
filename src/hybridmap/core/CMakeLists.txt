hybridmap_module(core
  SOURCES status.cc transform.cc camera.cc mesh.cc log.cc timing.cc thread_pool.cc
          rasterizer.cc render.cc assignment.cc keypoint_set.cc
  DEPS Eigen3::Eigen fmt::fmt spdlog::spdlog yaml-cpp Threads::Threads)

hybridmap_test(core_test
  SOURCES status_test.cc transform_test.cc camera_test.cc config_test.cc thread_pool_test.cc
          timing_test.cc mesh_test.cc rasterizer_test.cc render_test.cc
          assignment_test.cc keypoint_set_test.cc pooled_queue_test.cc latest_slot_test.cc
  DEPS hybridmap::core)

# The queue's and the latest slot's tests again under ThreadSanitizer (both are header-only, so
# the whole of them is instrumented).
if(HYBRIDMAP_BUILD_TESTS)
  add_executable(pooled_queue_tsan_test pooled_queue_test.cc latest_slot_test.cc)
  target_include_directories(pooled_queue_tsan_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_options(pooled_queue_tsan_test PRIVATE -fsanitize=thread -g -O1)
  target_link_options(pooled_queue_tsan_test PRIVATE -fsanitize=thread)
  target_link_libraries(pooled_queue_tsan_test PRIVATE GTest::gtest GTest::gtest_main Threads::Threads)
  gtest_discover_tests(pooled_queue_tsan_test TEST_PREFIX "tsan."
    PROPERTIES ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1" DISCOVERY_TIMEOUT 60)
  hybridmap_label_discovered_tests(pooled_queue_tsan_test "unit;tsan")
endif()
