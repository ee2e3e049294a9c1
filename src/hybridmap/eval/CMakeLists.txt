hybridmap_module(eval
  SOURCES reconstruction.cc
  DEPS hybridmap::core nanoflann::nanoflann nlohmann_json::nlohmann_json)

hybridmap_test(eval_test
  SOURCES reconstruction_test.cc
  DEPS hybridmap::eval)
