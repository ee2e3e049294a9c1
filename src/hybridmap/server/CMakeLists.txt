hybridmap_module(server
  SOURCES offline_run.cc map_outputs.cc session.cc mapping_server.cc native_connection.cc
          legacy_connection.cc publisher.cc detector_service.cc image_detection.cc
  DEPS hybridmap::pipeline hybridmap::eval hybridmap::mapping hybridmap::depth hybridmap::people hybridmap::net hybridmap::io hybridmap::core)

hybridmap_test(server_test
  SOURCES map_outputs_test.cc
  DEPS hybridmap::server)

hybridmap_test(detector_service_test
  SOURCES detector_service_test.cc
  DEPS hybridmap::server hybridmap::sim
  LABELS integration)

hybridmap_test(mapping_server_test
  SOURCES mapping_server_test.cc
  DEPS hybridmap::server hybridmap::client hybridmap::sim
  LABELS integration)

hybridmap_test(server_reliability_test
  SOURCES server_reliability_test.cc
  DEPS hybridmap::server hybridmap::client
  LABELS integration)


# The presets (config/presets/*.yaml), compiled into the program: `--preset NAME` works wherever
# the binary is.
hybridmap_embed_texts(TARGET hybridmap_server FILES_GLOB ${PROJECT_SOURCE_DIR}/config/presets/*.yaml
  OUTPUT presets_data.cc INCLUDE "\"hybridmap/server/presets.h\""
  TYPE "std::vector<Preset>" FUNCTION "const std::vector<Preset>& Presets()")
target_sources(hybridmap_server PRIVATE presets.cc)

hybridmap_test(run_equals_serve_test
  SOURCES run_equals_serve_test.cc
  DEPS hybridmap::server hybridmap::client hybridmap::sim
  LABELS integration)

hybridmap_test(image_detection_test
  SOURCES image_detection_test.cc
  DEPS hybridmap::server
  LABELS model)
