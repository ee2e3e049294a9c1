#pragma once
/// Helpers for the people model tests: where the converted models and their TF.js references
/// are, and a skip message naming what is missing.

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "hybridmap/people/onnx_model.h"

namespace hybridmap::people::testing {

/// Empty when `path` exists; else the reason to skip, naming the file and how to make it.
inline std::string MissingModel(const std::filesystem::path& path) {
  if (!HaveOnnxRuntime()) {
    return "built without ONNX Runtime (run tools/models/setup_models.sh, then re-run CMake)";
  }
  if (std::filesystem::exists(path)) return "";
  return "missing " + path.string() +
         " (run tools/models/setup_models.sh or set HYBRIDMAP_MODEL_DIR)";
}

template <typename T>
std::vector<T> ReadRaw(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), {});
  std::vector<T> values(bytes.size() / sizeof(T));
  std::copy(bytes.begin(), bytes.begin() + values.size() * sizeof(T),
            reinterpret_cast<char*>(values.data()));
  return values;
}

}  // namespace hybridmap::people::testing
