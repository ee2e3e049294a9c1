hybridmap_module(tracking
  SOURCES bundle_adjustment.cc scale_estimator.cc scale_drift.cc monocular_tracker.cc
          sequence_tracking.cc
  DEPS hybridmap::io hybridmap::core
  PRIVATE_DEPS Ceres::ceres ${OpenCV_LIBS})

hybridmap_test(tracking_test
  SOURCES bundle_adjustment_test.cc scale_estimator_test.cc scale_drift_test.cc
          monocular_tracker_test.cc
          sequence_tracking_test.cc
  DEPS hybridmap::tracking hybridmap::sim hybridmap::eval ${OpenCV_LIBS})

hybridmap_benchmark(tracking_benchmark
  SOURCES tracking_benchmark.cc
  DEPS hybridmap::tracking hybridmap::sim ${OpenCV_LIBS})
