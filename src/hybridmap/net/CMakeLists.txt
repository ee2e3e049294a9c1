hybridmap_module(net
  SOURCES wire_frame.cc legacy_protocol.cc native_protocol.cc tcp.cc message_channel.cc
          detector_protocol.cc remote_detector.cc udp.cc
  DEPS hybridmap::people hybridmap::io hybridmap::core)

hybridmap_test(net_test
  SOURCES legacy_protocol_test.cc native_protocol_test.cc detector_protocol_test.cc wire_frame_test.cc
  DEPS hybridmap::net)

# Fuzz targets for every decoder, built with Debian's clang and libFuzzer (libclang-rt-14-dev)
# and run for a bounded time by CTest (label "fuzz"). The protocol parsers need only core.
find_program(HYBRIDMAP_CLANGXX NAMES clang++-14 clang++)
if(HYBRIDMAP_BUILD_TESTS AND HYBRIDMAP_CLANGXX)
  set(fuzz_sources
    ${CMAKE_CURRENT_SOURCE_DIR}/legacy_protocol.cc
    ${CMAKE_CURRENT_SOURCE_DIR}/native_protocol.cc
    ${PROJECT_SOURCE_DIR}/src/hybridmap/core/status.cc
    ${PROJECT_SOURCE_DIR}/src/hybridmap/core/transform.cc
    ${PROJECT_SOURCE_DIR}/src/hybridmap/core/camera.cc)
  set(image_header_fuzz_extra ${PROJECT_SOURCE_DIR}/src/hybridmap/io/image_header.cc)
  set(detector_protocol_fuzz_extra
    ${CMAKE_CURRENT_SOURCE_DIR}/detector_protocol.cc
    ${PROJECT_SOURCE_DIR}/src/hybridmap/core/keypoint_set.cc)
  # The Tello SDK's text parsers (drone/tello_protocol.cc need only core and fmt).
  set(tello_protocol_fuzz_extra ${PROJECT_SOURCE_DIR}/src/hybridmap/drone/tello_protocol.cc)
  foreach(fuzzer native_protocol_fuzz legacy_protocol_fuzz detector_protocol_fuzz image_header_fuzz
                 tello_protocol_fuzz)
    set(extra ${${fuzzer}_extra})
    set(out ${PROJECT_BINARY_DIR}/fuzz/${fuzzer})
    add_custom_command(
      OUTPUT ${out}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${PROJECT_BINARY_DIR}/fuzz
      COMMAND ${HYBRIDMAP_CLANGXX} -std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined
              -fno-sanitize-recover=undefined -I${PROJECT_SOURCE_DIR}/src -isystem ${EIGEN3_INCLUDE_DIR}
              ${fuzz_sources} ${extra} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/${fuzzer}.cc -lfmt -o ${out}
      DEPENDS ${fuzz_sources} ${extra} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/${fuzzer}.cc
              ${CMAKE_CURRENT_SOURCE_DIR}/byte_io.h ${CMAKE_CURRENT_SOURCE_DIR}/wire_frame.h
              ${CMAKE_CURRENT_SOURCE_DIR}/legacy_protocol.h ${CMAKE_CURRENT_SOURCE_DIR}/native_protocol.h
              ${CMAKE_CURRENT_SOURCE_DIR}/detector_protocol.h
              ${PROJECT_SOURCE_DIR}/src/hybridmap/io/image_header.h
              ${PROJECT_SOURCE_DIR}/src/hybridmap/drone/tello_protocol.h
      COMMENT "Building fuzz target ${fuzzer} with clang"
      VERBATIM)
    add_custom_target(${fuzzer} ALL DEPENDS ${out})
    # New inputs go to the build tree; the committed seeds are only read.
    set(corpus ${PROJECT_BINARY_DIR}/fuzz/${fuzzer}_corpus)
    add_test(NAME fuzz.${fuzzer}
             COMMAND sh -c "mkdir -p '${corpus}' && exec '${out}' -max_total_time=10 -rss_limit_mb=1024 -seed=1 '${corpus}' '${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${fuzzer}'")
    set_tests_properties(fuzz.${fuzzer} PROPERTIES LABELS "fuzz" TIMEOUT 120)
  endforeach()
else()
  message(STATUS "clang++ not found: the protocol fuzz targets are not built")
endif()

hybridmap_benchmark(wire_frame_benchmark
  SOURCES wire_frame_benchmark.cc
  DEPS hybridmap::net)
