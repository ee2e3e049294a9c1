hybridmap_module(tracking
  SOURCES bundle_adjustment.cc scale_estimator.cc
  DEPS hybridmap::core
  PRIVATE_DEPS Ceres::ceres)

hybridmap_test(tracking_test
  SOURCES bundle_adjustment_test.cc scale_estimator_test.cc
  DEPS hybridmap::tracking)
