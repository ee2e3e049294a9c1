#pragma once
/// A thin wrapper over ONNX Runtime's C++ API for the people models: load a model file with an
/// explicit thread budget, run it on float or int32 inputs, get float outputs. ORT errors are
/// caught here and returned as Status; nothing throws out of this module.
///
/// When the project is built without ONNX Runtime (cmake/FindOnnxRuntime.cmake found none),
/// Load returns FailedPrecondition saying so; everything else in the module still works.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "hybridmap/core/status.h"

namespace hybridmap::people {

/// True when ONNX Runtime was found at build time.
bool HaveOnnxRuntime();

/// The model cache: $HYBRIDMAP_MODEL_DIR when set and non-empty, else the folder CMake was
/// configured with (cmake/FindOnnxRuntime.cmake; by default ~/.cache/hybridmap/models).
std::filesystem::path DefaultModelDir();

struct OnnxModelOptions {
  /// Intra-op threads of the session (ONNX Runtime's own pool); never all cores by default.
  int intra_op_threads = 1;
  /// Let idle pool threads spin between parallel sections: faster with 2 threads (about 20 %)
  /// but burns the cores that other workers need, so off by default.
  bool allow_spinning = false;

  template <typename V>
  void Visit(V& v) {
    v("intra_op_threads", intra_op_threads, "ONNX Runtime intra-op threads (1-16)");
    v("allow_spinning", allow_spinning, "idle ONNX Runtime threads spin (faster, costs CPU)");
  }
  Status Validate() const;
};

enum class TensorType { kFloat32, kInt32 };

/// Shape and element type of a model input or output (-1 = a dynamic dimension).
struct TensorInfo {
  std::string name;
  TensorType type = TensorType::kFloat32;
  std::vector<std::int64_t> shape;
};

/// A read-only view of an input: `data` holds product(shape) elements of `type`.
struct InputView {
  TensorType type = TensorType::kFloat32;
  const void* data = nullptr;
  std::vector<std::int64_t> shape;
};

/// An output, copied out of ONNX Runtime (float32, row-major).
struct FloatTensor {
  std::vector<std::int64_t> shape;
  std::vector<float> values;
};

/// One loaded model (an ONNX Runtime session). Run is thread-safe (ONNX Runtime sessions are);
/// concurrent calls share the session's intra-op thread pool.
class OnnxModel {
 public:
  /// Loads `path`; NotFound when the file is missing (naming it and how to make it),
  /// FailedPrecondition without ONNX Runtime, InvalidArgument when ORT rejects the file.
  static StatusOr<std::unique_ptr<OnnxModel>> Load(const std::filesystem::path& path,
                                                   const OnnxModelOptions& options = {});
  ~OnnxModel();
  OnnxModel(const OnnxModel&) = delete;
  OnnxModel& operator=(const OnnxModel&) = delete;

  const std::filesystem::path& path() const { return path_; }
  const std::vector<TensorInfo>& inputs() const { return inputs_; }
  const std::vector<TensorInfo>& outputs() const { return outputs_; }

  /// Runs the model on one view per input (in inputs() order; shapes and types must match,
  /// dynamic dimensions excepted) and returns every output (in outputs() order, all float32).
  StatusOr<std::vector<FloatTensor>> Run(std::span<const InputView> inputs) const;

 private:
  struct Impl;
  explicit OnnxModel(std::filesystem::path path);
  std::filesystem::path path_;
  std::vector<TensorInfo> inputs_;
  std::vector<TensorInfo> outputs_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hybridmap::people
