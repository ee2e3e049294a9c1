// Checks a converted ONNX model against TF.js reference outputs on the same fixed input.
//
// usage: onnx_check MODEL.onnx INPUT.bin REF_0.bin [REF_1.bin ...] [--atol A] [--rtol R]
//        [--dump DIR]
//
// INPUT.bin holds the model's single input (its shape and element type are read from the model;
// int32 or float32, little-endian). REF_K.bin holds the float32 reference of output K. An
// element passes when |onnx - ref| <= atol + rtol * |ref|. Prints the largest error of each
// output (--dump DIR also writes every output K, as float32, to DIR/onnx_K.bin); exits 0 when all
// pass, 1 when one fails, 2 on a usage or runtime error. A set-up tool (built by setup_models.sh
// with g++), not part of the library.
#include <onnxruntime_cxx_api.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace {

std::vector<char> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "onnx_check: cannot open %s\n", path.c_str());
    std::exit(2);
  }
  return std::vector<char>(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

int main(int argc, char** argv) {
  double atol = 1e-3, rtol = 1e-3;
  std::vector<std::string> files;
  std::string dump_dir;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--atol" && i + 1 < argc) {
      atol = std::atof(argv[++i]);
    } else if (a == "--dump" && i + 1 < argc) {
      dump_dir = argv[++i];
    } else if (a == "--rtol" && i + 1 < argc) {
      rtol = std::atof(argv[++i]);
    } else {
      files.push_back(a);
    }
  }
  if (files.size() < 3) {
    std::fprintf(stderr, "usage: onnx_check MODEL.onnx INPUT.bin REF_0.bin [...] [--atol A]\n");
    return 2;
  }
  try {
    Ort::Env env(ORT_LOGGING_LEVEL_WARNING, "onnx_check");
    Ort::SessionOptions options;
    options.SetIntraOpNumThreads(2);
    options.SetInterOpNumThreads(1);
    Ort::Session session(env, files[0].c_str(), options);
    if (session.GetInputCount() != 1) {
      std::fprintf(stderr, "onnx_check: %s has %zu inputs (want 1)\n", files[0].c_str(),
                   session.GetInputCount());
      return 2;
    }
    const size_t num_outputs = session.GetOutputCount();
    if (num_outputs != files.size() - 2 && dump_dir.empty()) {
      std::fprintf(stderr, "onnx_check: %s has %zu outputs but %zu reference files\n",
                   files[0].c_str(), num_outputs, files.size() - 2);
      return 2;
    }
    Ort::AllocatorWithDefaultOptions allocator;
    const auto input_name = session.GetInputNameAllocated(0, allocator);
    const Ort::TypeInfo input_info = session.GetInputTypeInfo(0);  // owns what type_info views
    const auto type_info = input_info.GetTensorTypeAndShapeInfo();
    const std::vector<int64_t> shape = type_info.GetShape();
    const ONNXTensorElementDataType type = type_info.GetElementType();
    size_t count = 1;
    for (int64_t d : shape) count *= static_cast<size_t>(d);
    std::vector<char> input = ReadFile(files[1]);
    if (input.size() != count * 4) {
      std::fprintf(stderr, "onnx_check: %s has %zu bytes, the model wants %zu\n", files[1].c_str(),
                   input.size(), count * 4);
      return 2;
    }
    Ort::MemoryInfo memory = Ort::MemoryInfo::CreateCpu(OrtArenaAllocator, OrtMemTypeDefault);
    Ort::Value tensor{nullptr};
    if (type == ONNX_TENSOR_ELEMENT_DATA_TYPE_INT32) {
      tensor = Ort::Value::CreateTensor<int32_t>(memory, reinterpret_cast<int32_t*>(input.data()),
                                                 count, shape.data(), shape.size());
    } else if (type == ONNX_TENSOR_ELEMENT_DATA_TYPE_FLOAT) {
      tensor = Ort::Value::CreateTensor<float>(memory, reinterpret_cast<float*>(input.data()),
                                               count, shape.data(), shape.size());
    } else {
      std::fprintf(stderr, "onnx_check: input element type %d is not int32 or float\n", type);
      return 2;
    }
    std::vector<Ort::AllocatedStringPtr> output_names;
    std::vector<const char*> output_ptrs;
    for (size_t k = 0; k < num_outputs; ++k) {
      output_names.push_back(session.GetOutputNameAllocated(k, allocator));
      output_ptrs.push_back(output_names.back().get());
    }
    const char* input_ptr = input_name.get();
    std::vector<Ort::Value> outputs = session.Run(Ort::RunOptions{nullptr}, &input_ptr, &tensor, 1,
                                                  output_ptrs.data(), output_ptrs.size());
    bool all_ok = true;
    if (!dump_dir.empty()) {
      for (size_t k = 0; k < num_outputs; ++k) {
        const size_t n = outputs[k].GetTensorTypeAndShapeInfo().GetElementCount();
        std::ofstream out(dump_dir + "/onnx_" + std::to_string(k) + ".bin", std::ios::binary);
        out.write(reinterpret_cast<const char*>(outputs[k].GetTensorData<float>()),
                  static_cast<std::streamsize>(n * sizeof(float)));
      }
    }
    for (size_t k = 0; k < std::min(num_outputs, files.size() - 2); ++k) {
      const std::vector<char> ref_bytes = ReadFile(files[2 + k]);
      const size_t n = outputs[k].GetTensorTypeAndShapeInfo().GetElementCount();
      if (ref_bytes.size() != n * 4) {
        std::fprintf(stderr, "onnx_check: output %zu has %zu values, %s has %zu\n", k, n,
                     files[2 + k].c_str(), ref_bytes.size() / 4);
        return 1;
      }
      const float* ref = reinterpret_cast<const float*>(ref_bytes.data());
      const float* got = outputs[k].GetTensorData<float>();
      double max_abs = 0.0, max_ref = 0.0;
      size_t bad = 0;
      for (size_t i = 0; i < n; ++i) {
        const double err = std::abs(static_cast<double>(got[i]) - ref[i]);
        max_abs = std::max(max_abs, err);
        max_ref = std::max(max_ref, std::abs(static_cast<double>(ref[i])));
        if (!(err <= atol + rtol * std::abs(ref[i]))) ++bad;
      }
      std::printf(
          "onnx_check: %s output %zu (%s): %zu values, max |error| %.3g (max |ref| %.3g), "
          "%zu out of tolerance\n",
          files[0].c_str(), k, output_ptrs[k], n, max_abs, max_ref, bad);
      all_ok = all_ok && bad == 0;
    }
    return all_ok ? 0 : 1;
  } catch (const Ort::Exception& e) {
    std::fprintf(stderr, "onnx_check: ONNX Runtime: %s\n", e.what());
    return 2;
  }
}
