hybridmap_module(mapping
  SOURCES marching_cubes.cc tsdf.cc octree_map.cc depopulate.cc free_space.cc map_set.cc
  DEPS hybridmap::io octomap octomath)

hybridmap_test(mapping_test
  SOURCES marching_cubes_test.cc tsdf_test.cc octree_map_test.cc depopulate_test.cc free_space_test.cc
    map_set_test.cc
  DEPS hybridmap::mapping)

hybridmap_benchmark(mapping_benchmark
  SOURCES tsdf_benchmark.cc octree_benchmark.cc free_space_benchmark.cc
  DEPS hybridmap::mapping)
