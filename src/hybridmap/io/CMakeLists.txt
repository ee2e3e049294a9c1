hybridmap_module(io
  SOURCES text_util.cc file_io.cc image_header.cc image_io.cc json_io.cc sequence.cc hybridmap_sequence.cc tum_sequence.cc
          scannet_sequence.cc dvmvs_sequence.cc trajectory_io.cc altitude_io.cc camera_calibration.cc image_folder_sequence.cc video_source.cc ply.cc gltf.cc octree_io.cc
          body_model.cc smpl_npz.cc npz.cc
  DEPS hybridmap::core ${OpenCV_LIBS} octomap octomath nlohmann_json::nlohmann_json
  PRIVATE_DEPS ZLIB::ZLIB PkgConfig::FFMPEG)

# The camera calibrations (config/cameras/*.yaml), compiled in: `--calib NAME` works wherever
# the binary is.
hybridmap_embed_texts(TARGET hybridmap_io FILES_GLOB ${PROJECT_SOURCE_DIR}/config/cameras/*.yaml
  OUTPUT camera_presets_data.cc INCLUDE "<string>\n#include <utility>\n#include <vector>"
  TYPE "std::vector<std::pair<std::string, std::string>>"
  FUNCTION "const std::vector<std::pair<std::string, std::string>>& CameraPresetTexts()")

hybridmap_test(io_test
  SOURCES file_io_test.cc trajectory_io_test.cc altitude_io_test.cc camera_calibration_test.cc unposed_sequence_test.cc
          image_io_test.cc json_io_test.cc sequence_test.cc ply_test.cc gltf_test.cc
          octree_io_test.cc body_model_test.cc
  DEPS hybridmap::io)

# The glTF writer and the zip reader against TinyGLTF and libzip (test-only dependencies).
if(TARGET TinyGLTF::TinyGLTF AND TARGET PkgConfig::LIBZIP)
  hybridmap_test(library_crosscheck_test
    SOURCES library_crosscheck_test.cc
    DEPS hybridmap::io TinyGLTF::TinyGLTF PkgConfig::LIBZIP)
  hybridmap_benchmark(gltf_benchmark
    SOURCES gltf_benchmark.cc
    DEPS hybridmap::io TinyGLTF::TinyGLTF)
endif()
