# ONNX Runtime (C/C++ API) and the people-model cache, both installed by
# tools/models/setup_models.sh (called by scripts/setup).
#
# Inputs (cache variables or environment variables of the same name):
#   HYBRIDMAP_MODEL_DIR         the model cache (default $HOME/.cache/hybridmap/models)
#   HYBRIDMAP_ONNXRUNTIME_ROOT  an ONNX Runtime install with include/ and lib/ (default: the
#                               cache's onnxruntime/, then the usual system places)
# Outputs:
#   OnnxRuntime_FOUND, target onnxruntime::onnxruntime (headers as SYSTEM includes; the library
#   that the programs run with is the one they link: the rpath points at it)
#   HYBRIDMAP_MODEL_DIR (the compiled-in default model folder; HYBRIDMAP_MODEL_DIR in the
#   environment overrides it at run time)

if(DEFINED ENV{HYBRIDMAP_MODEL_DIR} AND NOT "$ENV{HYBRIDMAP_MODEL_DIR}" STREQUAL "")
  set(_hm_model_dir_default "$ENV{HYBRIDMAP_MODEL_DIR}")
else()
  set(_hm_model_dir_default "$ENV{HOME}/.cache/hybridmap/models")
endif()
set(HYBRIDMAP_MODEL_DIR "${_hm_model_dir_default}" CACHE PATH
    "people-model cache made by tools/models/setup_models.sh")

if(NOT HYBRIDMAP_ONNXRUNTIME_ROOT AND DEFINED ENV{HYBRIDMAP_ONNXRUNTIME_ROOT})
  set(HYBRIDMAP_ONNXRUNTIME_ROOT "$ENV{HYBRIDMAP_ONNXRUNTIME_ROOT}")
endif()
set(HYBRIDMAP_ONNXRUNTIME_ROOT "${HYBRIDMAP_ONNXRUNTIME_ROOT}" CACHE PATH
    "ONNX Runtime install (include/, lib/); empty = the model cache's, then the system's")

set(_hm_ort_hints ${HYBRIDMAP_ONNXRUNTIME_ROOT} ${HYBRIDMAP_MODEL_DIR}/onnxruntime)
find_path(OnnxRuntime_INCLUDE_DIR onnxruntime_cxx_api.h
          HINTS ${_hm_ort_hints}
          PATH_SUFFIXES include include/onnxruntime include/onnxruntime/core/session)
find_library(OnnxRuntime_LIBRARY onnxruntime HINTS ${_hm_ort_hints} PATH_SUFFIXES lib lib64)

if(OnnxRuntime_INCLUDE_DIR AND OnnxRuntime_LIBRARY)
  set(OnnxRuntime_FOUND TRUE)
  if(NOT TARGET onnxruntime::onnxruntime)
    add_library(onnxruntime::onnxruntime SHARED IMPORTED)
    set_target_properties(onnxruntime::onnxruntime PROPERTIES
      IMPORTED_LOCATION "${OnnxRuntime_LIBRARY}"
      IMPORTED_NO_SONAME FALSE
      INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${OnnxRuntime_INCLUDE_DIR}"
      INTERFACE_INCLUDE_DIRECTORIES "${OnnxRuntime_INCLUDE_DIR}")
  endif()
  message(STATUS "ONNX Runtime: ${OnnxRuntime_LIBRARY} (headers ${OnnxRuntime_INCLUDE_DIR})")
else()
  set(OnnxRuntime_FOUND FALSE)
  set(_hm_missing "")
  if(NOT OnnxRuntime_INCLUDE_DIR)
    list(APPEND _hm_missing "onnxruntime_cxx_api.h")
  endif()
  if(NOT OnnxRuntime_LIBRARY)
    list(APPEND _hm_missing "libonnxruntime.so")
  endif()
  string(REPLACE ";" ", " _hm_missing "${_hm_missing}")
  message(STATUS "ONNX Runtime not found (missing ${_hm_missing} under "
                 "'${HYBRIDMAP_ONNXRUNTIME_ROOT}' '${HYBRIDMAP_MODEL_DIR}/onnxruntime' or the "
                 "system): the people module builds without its model backends and the model "
                 "tests skip. Run tools/models/setup_models.sh (scripts/setup does) or set "
                 "HYBRIDMAP_ONNXRUNTIME_ROOT, then re-run CMake.")
endif()

set(_hm_models_missing "")
foreach(_hm_model movenet-multipose-256x256 movenet-multipose-192x256 blazepose-full-landmarks)
  if(NOT EXISTS "${HYBRIDMAP_MODEL_DIR}/${_hm_model}.onnx")
    list(APPEND _hm_models_missing "${_hm_model}.onnx")
  endif()
endforeach()
if(_hm_models_missing)
  string(REPLACE ";" ", " _hm_models_missing "${_hm_models_missing}")
  message(STATUS "People models: ${HYBRIDMAP_MODEL_DIR} lacks ${_hm_models_missing} (run "
                 "tools/models/setup_models.sh); the model tests will skip")
else()
  message(STATUS "People models: ${HYBRIDMAP_MODEL_DIR}")
endif()
