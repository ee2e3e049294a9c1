hybridmap_module(depth
  SOURCES keyframes.cc plane_sweep.cc sgbm_stereo.cc postprocess.cc depth_metrics.cc
          depth_estimator.cc
  DEPS hybridmap::io hybridmap::core ${OpenCV_LIBS})
# sqrt without errno and comparisons without floating-point traps let the sweep's loops (the
# warp, ZNCC, SGM) vectorise; nothing here reads errno or floating-point exception flags.
target_compile_options(hybridmap_depth PRIVATE -fno-math-errno -fno-trapping-math)

hybridmap_test(depth_test
  SOURCES keyframes_test.cc plane_sweep_test.cc postprocess_test.cc depth_metrics_test.cc
  DEPS hybridmap::depth)

hybridmap_test(depth_integration_test
  SOURCES depth_estimator_test.cc
  DEPS hybridmap::depth hybridmap::mapping hybridmap::eval
  LABELS integration)

hybridmap_benchmark(depth_benchmark
  SOURCES plane_sweep_benchmark.cc
  DEPS hybridmap::depth)
