# hybridmap_module(NAME SOURCES ... DEPS ...): one static library per module, named hybridmap_<NAME>.
# The dependency direction (core <- io <- {mapping, eval, ...} <- apps) is expressed by DEPS only.
function(hybridmap_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(hybridmap_${name} STATIC ${ARG_SOURCES})
  add_library(hybridmap::${name} ALIAS hybridmap_${name})
  target_include_directories(hybridmap_${name} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(hybridmap_${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(hybridmap_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# hybridmap_test(NAME SOURCES ... DEPS ... LABELS ...): a GoogleTest executable registered with CTest.
function(hybridmap_test name)
  if(NOT HYBRIDMAP_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE HYBRIDMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  hybridmap_label_discovered_tests(${name} "${ARG_LABELS}")
endfunction()

# hybridmap_label_discovered_tests(TARGET LABELS): gives every test gtest_discover_tests found
# in TARGET (its default TEST_LIST) all of LABELS (a list), by a script CTest runs after the
# discovered tests' own; gtest_discover_tests' PROPERTIES LABELS keeps only the first label.
function(hybridmap_label_discovered_tests target labels)
  set(script "${CMAKE_CURRENT_BINARY_DIR}/${target}_labels.cmake")
  file(WRITE "${script}"
       "foreach(t IN LISTS ${target}_TESTS)\n"
       "  set_tests_properties(\"\${t}\" PROPERTIES LABELS \"${labels}\")\n"
       "endforeach()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${script}")
endfunction()

# hybridmap_benchmark(NAME SOURCES ... DEPS ...): a Google Benchmark executable (not a test).
function(hybridmap_benchmark name)
  if(NOT HYBRIDMAP_BUILD_BENCHMARKS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark benchmark::benchmark_main)
  target_compile_definitions(${name} PRIVATE HYBRIDMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
endfunction()
