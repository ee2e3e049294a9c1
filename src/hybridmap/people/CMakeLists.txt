# People: keypoint sets, skeletons, ONNX Runtime models, skeleton detectors. Builds without
# ONNX Runtime too (then the model backends return FailedPrecondition and the model tests skip).
set(_people_private_deps ${OpenCV_LIBS})
if(OnnxRuntime_FOUND)
  list(APPEND _people_private_deps onnxruntime::onnxruntime)
endif()

hybridmap_module(people
  SOURCES onnx_model.cc movenet.cc blazepose.cc blazepose_detector.cc
          skeleton_detector.cc tracker.cc posture.cc placement.cc appearance.cc
          people_masker.cc segmentation_masker.cc body_fitting.cc body_plausibility.cc
          body_silhouette_masker.cc
          ground_truth_detector.cc remote_detector_options.cc
  DEPS hybridmap::io hybridmap::core
  PRIVATE_DEPS ${_people_private_deps})
target_compile_definitions(hybridmap_people PRIVATE
  HYBRIDMAP_HAVE_ONNXRUNTIME=$<BOOL:${OnnxRuntime_FOUND}>
  HYBRIDMAP_DEFAULT_MODEL_DIR="${HYBRIDMAP_MODEL_DIR}"
  HYBRIDMAP_DEFAULT_BODY_MODEL="${PROJECT_SOURCE_DIR}/data/body-model")

hybridmap_test(people_test
  SOURCES skeleton_detector_test.cc tracker_test.cc people_masker_test.cc
          ground_truth_detector_test.cc blazepose_detector_test.cc placement_test.cc
          appearance_test.cc
  DEPS hybridmap::people)

hybridmap_test(body_fitting_test
  SOURCES body_fitting_test.cc body_plausibility_test.cc
  DEPS hybridmap::people)

# Model tests: need the converted models of tools/models/setup_models.sh (they skip, naming
# the missing file, without them).
hybridmap_test(people_model_test
  SOURCES onnx_model_test.cc movenet_test.cc skeleton_detector_conformance_test.cc
          segmentation_masker_test.cc blazepose_detector_model_test.cc
  DEPS hybridmap::people
  LABELS model)

hybridmap_benchmark(people_benchmark
  SOURCES people_benchmark.cc
  DEPS hybridmap::people)

hybridmap_benchmark(masker_benchmark
  SOURCES masker_benchmark.cc
  DEPS hybridmap::people nlohmann_json::nlohmann_json)

hybridmap_benchmark(body_fitting_benchmark
  SOURCES body_fitting_benchmark.cc
  DEPS hybridmap::people)
