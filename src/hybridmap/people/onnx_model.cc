#include "hybridmap/people/onnx_model.h"

#include <cstdlib>
#include <numeric>
#include <sstream>
#include <utility>

#if HYBRIDMAP_HAVE_ONNXRUNTIME
#include <onnxruntime_cxx_api.h>
#endif

namespace hybridmap::people {
namespace {

std::string ShapeString(const std::vector<std::int64_t>& shape) {
  std::ostringstream s;
  s << "[";
  for (size_t i = 0; i < shape.size(); ++i) s << (i ? "," : "") << shape[i];
  s << "]";
  return s.str();
}

}  // namespace

Status OnnxModelOptions::Validate() const {
  if (intra_op_threads < 1 || intra_op_threads > 16) {
    return InvalidArgumentError("intra_op_threads must be in [1, 16], got " +
                                std::to_string(intra_op_threads));
  }
  return Status::Ok();
}

std::filesystem::path DefaultModelDir() {
  const char* env = std::getenv("HYBRIDMAP_MODEL_DIR");
  if (env != nullptr && *env != '\0') return env;
  return HYBRIDMAP_DEFAULT_MODEL_DIR;
}

OnnxModel::OnnxModel(std::filesystem::path path) : path_(std::move(path)) {}

#if HYBRIDMAP_HAVE_ONNXRUNTIME

bool HaveOnnxRuntime() { return true; }

struct OnnxModel::Impl {
  Ort::Env env{ORT_LOGGING_LEVEL_WARNING, "hybridmap"};
  Ort::Session session{nullptr};
  Ort::MemoryInfo memory = Ort::MemoryInfo::CreateCpu(OrtArenaAllocator, OrtMemTypeDefault);
  std::vector<const char*> input_names;
  std::vector<const char*> output_names;
};

OnnxModel::~OnnxModel() = default;

namespace {

StatusOr<TensorInfo> Info(const std::string& name, const Ort::TypeInfo& type_info,
                          const std::filesystem::path& path) {
  if (type_info.GetONNXType() != ONNX_TYPE_TENSOR) {
    return InvalidArgumentError(path.string() + ": '" + name + "' is not a tensor");
  }
  const auto tensor = type_info.GetTensorTypeAndShapeInfo();
  TensorInfo info;
  info.name = name;
  info.shape = tensor.GetShape();
  switch (tensor.GetElementType()) {
    case ONNX_TENSOR_ELEMENT_DATA_TYPE_FLOAT:
      info.type = TensorType::kFloat32;
      break;
    case ONNX_TENSOR_ELEMENT_DATA_TYPE_INT32:
      info.type = TensorType::kInt32;
      break;
    default:
      return InvalidArgumentError(path.string() + ": tensor '" + name +
                                  "' is neither float32 nor int32");
  }
  return info;
}

}  // namespace

StatusOr<std::unique_ptr<OnnxModel>> OnnxModel::Load(const std::filesystem::path& path,
                                                     const OnnxModelOptions& options) {
  HM_RETURN_IF_ERROR(options.Validate().WithContext("OnnxModelOptions"));
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return NotFoundError("model file '" + path.string() +
                         "' is missing (tools/models/setup_models.sh makes it; scripts/setup "
                         "runs that; HYBRIDMAP_MODEL_DIR chooses the folder)");
  }
  std::unique_ptr<OnnxModel> model(new OnnxModel(path));
  model->impl_ = std::make_unique<Impl>();
  Impl& impl = *model->impl_;
  try {
    Ort::SessionOptions session_options;
    session_options.SetIntraOpNumThreads(options.intra_op_threads);
    session_options.SetInterOpNumThreads(1);
    session_options.SetExecutionMode(ExecutionMode::ORT_SEQUENTIAL);
    session_options.SetGraphOptimizationLevel(GraphOptimizationLevel::ORT_ENABLE_ALL);
    // By default pool threads do not spin waiting for work (the 2 cores are shared).
    session_options.AddConfigEntry("session.intra_op.allow_spinning",
                                   options.allow_spinning ? "1" : "0");
    impl.session = Ort::Session(impl.env, path.c_str(), session_options);
    Ort::AllocatorWithDefaultOptions allocator;
    for (size_t i = 0; i < impl.session.GetInputCount(); ++i) {
      const std::string name = impl.session.GetInputNameAllocated(i, allocator).get();
      HM_ASSIGN_OR_RETURN(TensorInfo info, Info(name, impl.session.GetInputTypeInfo(i), path));
      model->inputs_.push_back(std::move(info));
    }
    for (size_t i = 0; i < impl.session.GetOutputCount(); ++i) {
      const std::string name = impl.session.GetOutputNameAllocated(i, allocator).get();
      HM_ASSIGN_OR_RETURN(TensorInfo info, Info(name, impl.session.GetOutputTypeInfo(i), path));
      if (info.type != TensorType::kFloat32) {
        return InvalidArgumentError(path.string() + ": output '" + name + "' is not float32");
      }
      model->outputs_.push_back(std::move(info));
    }
  } catch (const Ort::Exception& e) {
    return InvalidArgumentError("ONNX Runtime cannot load '" + path.string() + "': " + e.what());
  }
  for (const TensorInfo& t : model->inputs_) impl.input_names.push_back(t.name.c_str());
  for (const TensorInfo& t : model->outputs_) impl.output_names.push_back(t.name.c_str());
  return model;
}

StatusOr<std::vector<FloatTensor>> OnnxModel::Run(std::span<const InputView> inputs) const {
  if (inputs.size() != inputs_.size()) {
    return InvalidArgumentError(path_.string() + ": " + std::to_string(inputs.size()) +
                                " inputs given, the model has " + std::to_string(inputs_.size()));
  }
  std::vector<Ort::Value> values;
  values.reserve(inputs.size());
  try {
    for (size_t i = 0; i < inputs.size(); ++i) {
      const InputView& in = inputs[i];
      const TensorInfo& want = inputs_[i];
      bool shape_ok = in.shape.size() == want.shape.size();
      for (size_t d = 0; shape_ok && d < in.shape.size(); ++d) {
        shape_ok = want.shape[d] < 0 || want.shape[d] == in.shape[d];
      }
      if (!shape_ok || in.type != want.type || in.data == nullptr) {
        return InvalidArgumentError(path_.string() + ": input '" + want.name + "' wants " +
                                    (want.type == TensorType::kInt32 ? "int32 " : "float32 ") +
                                    ShapeString(want.shape) + ", got " +
                                    (in.type == TensorType::kInt32 ? "int32 " : "float32 ") +
                                    ShapeString(in.shape));
      }
      const size_t count = std::accumulate(in.shape.begin(), in.shape.end(), size_t{1},
                                           [](size_t a, std::int64_t b) { return a * b; });
      // ORT does not write to inputs; its API takes non-const pointers.
      if (in.type == TensorType::kFloat32) {
        values.push_back(Ort::Value::CreateTensor<float>(
            impl_->memory, static_cast<float*>(const_cast<void*>(in.data)), count, in.shape.data(),
            in.shape.size()));
      } else {
        values.push_back(Ort::Value::CreateTensor<std::int32_t>(
            impl_->memory, static_cast<std::int32_t*>(const_cast<void*>(in.data)), count,
            in.shape.data(), in.shape.size()));
      }
    }
    std::vector<Ort::Value> outs =
        impl_->session.Run(Ort::RunOptions{nullptr}, impl_->input_names.data(), values.data(),
                           values.size(), impl_->output_names.data(), impl_->output_names.size());
    std::vector<FloatTensor> result(outs.size());
    for (size_t k = 0; k < outs.size(); ++k) {
      const auto info = outs[k].GetTensorTypeAndShapeInfo();
      result[k].shape = info.GetShape();
      const float* data = outs[k].GetTensorData<float>();
      result[k].values.assign(data, data + info.GetElementCount());
    }
    return result;
  } catch (const Ort::Exception& e) {
    return InternalError("ONNX Runtime failed running '" + path_.string() + "': " + e.what());
  }
}

#else  // !HYBRIDMAP_HAVE_ONNXRUNTIME

bool HaveOnnxRuntime() { return false; }

struct OnnxModel::Impl {};

OnnxModel::~OnnxModel() = default;

StatusOr<std::unique_ptr<OnnxModel>> OnnxModel::Load(const std::filesystem::path& path,
                                                     const OnnxModelOptions& options) {
  HM_RETURN_IF_ERROR(options.Validate().WithContext("OnnxModelOptions"));
  return FailedPreconditionError(
      "cannot load '" + path.string() +
      "': hybridmap was built without ONNX Runtime (run tools/models/setup_models.sh or set "
      "HYBRIDMAP_ONNXRUNTIME_ROOT, then re-run CMake)");
}

StatusOr<std::vector<FloatTensor>> OnnxModel::Run(std::span<const InputView>) const {
  return FailedPreconditionError("hybridmap was built without ONNX Runtime");
}

#endif

}  // namespace hybridmap::people
