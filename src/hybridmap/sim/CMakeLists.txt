hybridmap_module(sim
  SOURCES texture.cc room.cc bvh.cc body.cc activity_plan.cc camera_path.cc scene_renderer.cc
    simulator.cc
  DEPS hybridmap::io hybridmap::core)

hybridmap_test(sim_test
  SOURCES sim_test.cc
  DEPS hybridmap::sim)

hybridmap_test(sim_people_test
  SOURCES body_test.cc
  DEPS hybridmap::sim
  LABELS integration)

hybridmap_benchmark(sim_benchmark
  SOURCES sim_benchmark.cc
  DEPS hybridmap::sim)
