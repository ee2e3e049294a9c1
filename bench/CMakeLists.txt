# Whole-pipeline benches (each prints its own table). Google Benchmark micro-benchmarks sit
# beside the code they measure (src/hybridmap/*/*_benchmark.cc).
if(TARGET Open3D::Open3D)
  add_executable(fusion_bench fusion_bench.cc)
  target_link_libraries(fusion_bench PRIVATE hybridmap::mapping hybridmap::io Open3D::Open3D)
  target_compile_definitions(fusion_bench PRIVATE HYBRIDMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(fusion_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endif()

add_executable(server_bench server_bench.cc)
target_link_libraries(server_bench PRIVATE hybridmap::server hybridmap::client)
target_compile_definitions(server_bench PRIVATE HYBRIDMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(server_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)

# The server over hours: clients looping sessions, memory and threads (docs/benchmarks.md).
add_executable(soak_bench soak_bench.cc)
target_link_libraries(soak_bench PRIVATE hybridmap::server hybridmap::client)
target_compile_definitions(soak_bench PRIVATE HYBRIDMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(soak_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
