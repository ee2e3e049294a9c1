#include "hybridmap/io/gltf.h"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hybridmap/io/file_io.h"
#include "hybridmap/io/json_io.h"
#include "hybridmap/io/text_util.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;
using io_internal::Quoted;

constexpr std::uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr std::uint32_t kGlbVersion = 2;
constexpr std::uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
constexpr std::uint32_t kChunkBin = 0x004E4942;   // "BIN\0"
constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;
constexpr int kUnsignedByte = 5121;
constexpr int kUnsignedShort = 5123;
constexpr int kUnsignedInt = 5125;
constexpr int kFloat = 5126;
constexpr int kModePoints = 0;
constexpr int kModeTriangles = 4;

template <typename T>
void Append(std::string* out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
  out->append(bytes, sizeof(T));
}

template <typename T>
T Load(const char* p) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, p, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
  T v;
  std::memcpy(&v, bytes, sizeof(T));
  return v;
}

void PadTo4(std::string* s, char pad) {
  while (s->size() % 4 != 0) *s += pad;
}

}  // namespace

StatusOr<std::string> EncodeGlb(const TriangleMesh& mesh) {
  const size_t n = mesh.vertices.size();
  if (n == 0 && !mesh.triangles.empty()) {
    return InvalidArgumentError(
        fmt::format("glTF: {} triangles but no vertices", mesh.triangles.size()));
  }
  if (n == 0) {
    // Nothing to draw: a valid glTF with one empty scene and no binary chunk.
    const nlohmann::json gltf = {{"asset", {{"version", "2.0"}, {"generator", "hybridmap"}}},
                                 {"scene", 0},
                                 {"scenes", {nlohmann::json::object()}}};
    std::string json_text = gltf.dump();
    PadTo4(&json_text, ' ');
    std::string out;
    Append(&out, kGlbMagic);
    Append(&out, kGlbVersion);
    Append(&out, static_cast<std::uint32_t>(12 + 8 + json_text.size()));
    Append(&out, static_cast<std::uint32_t>(json_text.size()));
    Append(&out, kChunkJson);
    out += json_text;
    return out;
  }
  if (n > std::numeric_limits<std::uint32_t>::max() / 12) {
    return InvalidArgumentError("glTF: too many vertices for glTF");
  }
  if (!mesh.colors.empty() && mesh.colors.size() != n) {
    return InvalidArgumentError("glTF: " + std::to_string(mesh.colors.size()) + " colours for " +
                                std::to_string(n) + " vertices");
  }
  if (!mesh.normals.empty() && mesh.normals.size() != n) {
    return InvalidArgumentError("glTF: " + std::to_string(mesh.normals.size()) + " normals for " +
                                std::to_string(n) + " vertices");
  }
  for (size_t f = 0; f < mesh.triangles.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.triangles[f][k];
      if (v < 0 || static_cast<size_t>(v) >= n) {
        return InvalidArgumentError("glTF: triangle " + std::to_string(f) + " has vertex index " +
                                    std::to_string(v) + " outside [0, " + std::to_string(n) + ")");
      }
    }
  }

  std::string bin;
  nlohmann::json buffer_views = nlohmann::json::array();
  nlohmann::json accessors = nlohmann::json::array();
  nlohmann::json attributes = nlohmann::json::object();
  const auto add_view = [&](size_t offset, int target, int stride) {
    nlohmann::json view = {{"buffer", 0},
                           {"byteOffset", offset},
                           {"byteLength", bin.size() - offset},
                           {"target", target}};
    if (stride > 0) view["byteStride"] = stride;
    buffer_views.push_back(view);
    return static_cast<int>(buffer_views.size()) - 1;
  };

  // POSITION.
  Eigen::Vector3f lo = mesh.vertices[0], hi = mesh.vertices[0];
  size_t offset = bin.size();
  for (const Eigen::Vector3f& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
    for (int k = 0; k < 3; ++k) Append(&bin, v[k]);
  }
  accessors.push_back({{"bufferView", add_view(offset, kArrayBuffer, 12)},
                       {"componentType", kFloat},
                       {"count", n},
                       {"type", "VEC3"},
                       {"min", {lo.x(), lo.y(), lo.z()}},
                       {"max", {hi.x(), hi.y(), hi.z()}}});
  attributes["POSITION"] = accessors.size() - 1;

  if (!mesh.normals.empty()) {
    offset = bin.size();
    for (const Eigen::Vector3f& normal : mesh.normals) {
      const float length = normal.norm();
      const Eigen::Vector3f unit = length > 0 && std::isfinite(length)
                                       ? Eigen::Vector3f(normal / length)
                                       : Eigen::Vector3f(0, 0, 1);
      for (int k = 0; k < 3; ++k) Append(&bin, unit[k]);
    }
    accessors.push_back({{"bufferView", add_view(offset, kArrayBuffer, 12)},
                         {"componentType", kFloat},
                         {"count", n},
                         {"type", "VEC3"}});
    attributes["NORMAL"] = accessors.size() - 1;
  }
  if (!mesh.colors.empty()) {
    offset = bin.size();
    for (const Rgb8& c : mesh.colors) {
      bin += static_cast<char>(c.r);
      bin += static_cast<char>(c.g);
      bin += static_cast<char>(c.b);
      bin += static_cast<char>(255);
    }
    accessors.push_back({{"bufferView", add_view(offset, kArrayBuffer, 4)},
                         {"componentType", kUnsignedByte},
                         {"normalized", true},
                         {"count", n},
                         {"type", "VEC4"}});
    attributes["COLOR_0"] = accessors.size() - 1;
  }
  nlohmann::json primitive = {{"attributes", attributes}};
  if (!mesh.triangles.empty()) {
    offset = bin.size();
    for (const Eigen::Vector3i& t : mesh.triangles) {
      for (int k = 0; k < 3; ++k) Append(&bin, static_cast<std::uint32_t>(t[k]));
    }
    accessors.push_back({{"bufferView", add_view(offset, kElementArrayBuffer, 0)},
                         {"componentType", kUnsignedInt},
                         {"count", mesh.triangles.size() * 3},
                         {"type", "SCALAR"}});
    primitive["indices"] = accessors.size() - 1;
    primitive["mode"] = kModeTriangles;
  } else {
    primitive["mode"] = kModePoints;
  }
  PadTo4(&bin, '\0');

  const nlohmann::json gltf = {
      {"asset", {{"version", "2.0"}, {"generator", "hybridmap"}}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0}}}}},
      {"nodes", {{{"mesh", 0}}}},
      {"meshes", {{{"primitives", {primitive}}}}},
      {"buffers", {{{"byteLength", bin.size()}}}},
      {"bufferViews", buffer_views},
      {"accessors", accessors},
  };
  std::string json_text = gltf.dump();
  PadTo4(&json_text, ' ');

  const size_t total = 12 + 8 + json_text.size() + 8 + bin.size();
  if (total > std::numeric_limits<std::uint32_t>::max()) {
    return InvalidArgumentError("glTF: the mesh exceeds 4 GiB");
  }
  std::string out;
  out.reserve(total);
  Append(&out, kGlbMagic);
  Append(&out, kGlbVersion);
  Append(&out, static_cast<std::uint32_t>(total));
  Append(&out, static_cast<std::uint32_t>(json_text.size()));
  Append(&out, kChunkJson);
  out += json_text;
  Append(&out, static_cast<std::uint32_t>(bin.size()));
  Append(&out, kChunkBin);
  out += bin;

  return out;
}

Status WriteGlb(const fs::path& path, const TriangleMesh& mesh) {
  StatusOr<std::string> encoded = EncodeGlb(mesh);
  if (!encoded.ok()) return encoded.status().WithContext("cannot write " + Quoted(path));
  const std::string& out = *encoded;
  return WriteFileBytes(path, out);
}

namespace {

// One accessor's elements as doubles (normalised integers mapped to [0, 1]).
class GlbReader {
 public:
  GlbReader(const fs::path& path, const nlohmann::json& gltf, std::string_view bin)
      : path_(path), gltf_(gltf), bin_(bin) {}

  Status ReadAccessor(int index, std::vector<double>* values, int* components,
                      bool* normalized_int) const {
    const std::string where = Quoted(path_) + ": accessor " + std::to_string(index);
    try {
      const nlohmann::json& accessors = gltf_.at("accessors");
      if (index < 0 || index >= static_cast<int>(accessors.size())) {
        return DataLossError(where + " does not exist");
      }
      const nlohmann::json& a = accessors.at(static_cast<size_t>(index));
      if (a.contains("sparse")) return UnimplementedError(where + ": sparse accessors");
      if (!a.contains("bufferView")) return UnimplementedError(where + ": no bufferView");
      const int component_type = a.at("componentType").get<int>();
      const size_t count = a.at("count").get<size_t>();
      const std::string type = a.at("type").get<std::string>();
      const bool normalized = a.value("normalized", false);
      int n_comp = 0;
      if (type == "SCALAR")
        n_comp = 1;
      else if (type == "VEC2")
        n_comp = 2;
      else if (type == "VEC3")
        n_comp = 3;
      else if (type == "VEC4")
        n_comp = 4;
      else
        return UnimplementedError(where + ": type '" + type + "'");
      size_t comp_size = 0;
      switch (component_type) {
        case kUnsignedByte:
          comp_size = 1;
          break;
        case kUnsignedShort:
          comp_size = 2;
          break;
        case kUnsignedInt:
        case kFloat:
          comp_size = 4;
          break;
        default:
          return UnimplementedError(where + ": componentType " + std::to_string(component_type));
      }
      const nlohmann::json& views = gltf_.at("bufferViews");
      const size_t view_index = a.at("bufferView").get<size_t>();
      if (view_index >= views.size()) {
        return DataLossError(where + ": bufferView " + std::to_string(view_index) +
                             " does not exist");
      }
      const nlohmann::json& view = views.at(view_index);
      if (view.value("buffer", 0) != 0) {
        return UnimplementedError(where + ": only buffer 0 (the GLB BIN chunk) is supported");
      }
      const size_t view_offset = view.value("byteOffset", size_t{0});
      const size_t view_length = view.at("byteLength").get<size_t>();
      const size_t element_size = comp_size * static_cast<size_t>(n_comp);
      const size_t stride = view.value("byteStride", element_size);
      const size_t offset = a.value("byteOffset", size_t{0});
      if (view_offset + view_length > bin_.size() || view_offset + view_length < view_offset) {
        return DataLossError(where + ": bufferView " + std::to_string(view_index) +
                             " lies outside the " + std::to_string(bin_.size()) +
                             "-byte BIN chunk");
      }
      if (count > 0 &&
          (stride < element_size || offset + (count - 1) * stride + element_size > view_length)) {
        return DataLossError(where + ": " + std::to_string(count) +
                             " elements do not fit in bufferView " + std::to_string(view_index));
      }
      values->resize(count * static_cast<size_t>(n_comp));
      const char* base = bin_.data() + view_offset + offset;
      for (size_t i = 0; i < count; ++i) {
        for (int c = 0; c < n_comp; ++c) {
          const char* p = base + i * stride + static_cast<size_t>(c) * comp_size;
          double v = 0;
          switch (component_type) {
            case kUnsignedByte:
              v = static_cast<unsigned char>(*p) / (normalized ? 255.0 : 1.0);
              break;
            case kUnsignedShort:
              v = Load<std::uint16_t>(p) / (normalized ? 65535.0 : 1.0);
              break;
            case kUnsignedInt:
              v = Load<std::uint32_t>(p);
              break;
            case kFloat:
              v = Load<float>(p);
              break;
            default:
              break;
          }
          (*values)[i * static_cast<size_t>(n_comp) + static_cast<size_t>(c)] = v;
        }
      }
      *components = n_comp;
      if (normalized_int != nullptr) {
        *normalized_int = normalized || component_type == kFloat;
      }
      return Status::Ok();
    } catch (const nlohmann::json::exception& e) {
      return DataLossError(where + ": bad JSON field: " + e.what());
    }
  }

  int ComponentType(int index) const {
    try {
      return gltf_.at("accessors").at(static_cast<size_t>(index)).at("componentType").get<int>();
    } catch (const nlohmann::json::exception&) {
      return -1;
    }
  }

 private:
  const fs::path& path_;
  const nlohmann::json& gltf_;
  std::string_view bin_;
};

}  // namespace

StatusOr<TriangleMesh> ReadGlb(const fs::path& path) {
  HM_ASSIGN_OR_RETURN(const std::string data, io_internal::ReadTextFile(path));
  if (data.size() < 20) {
    return DataLossError(Quoted(path) + ": " + std::to_string(data.size()) +
                         " bytes is too short for a GLB file");
  }
  if (Load<std::uint32_t>(data.data()) != kGlbMagic) {
    return DataLossError(Quoted(path) + ": not a GLB file (bad magic)");
  }
  const std::uint32_t version = Load<std::uint32_t>(data.data() + 4);
  if (version != kGlbVersion) {
    return UnimplementedError(Quoted(path) + ": GLB version " + std::to_string(version) +
                              ", only 2 is supported");
  }
  const std::uint32_t length = Load<std::uint32_t>(data.data() + 8);
  if (length != data.size()) {
    return DataLossError(Quoted(path) + ": header says " + std::to_string(length) +
                         " bytes, the file has " + std::to_string(data.size()) +
                         " (truncated or corrupt)");
  }
  std::string_view json_chunk, bin_chunk;
  size_t pos = 12;
  int chunk_index = 0;
  while (pos < data.size()) {
    if (pos + 8 > data.size()) {
      return DataLossError(Quoted(path) + ": chunk " + std::to_string(chunk_index) +
                           " header is truncated");
    }
    const std::uint32_t chunk_length = Load<std::uint32_t>(data.data() + pos);
    const std::uint32_t chunk_type = Load<std::uint32_t>(data.data() + pos + 4);
    if (pos + 8 + static_cast<size_t>(chunk_length) > data.size()) {
      return DataLossError(Quoted(path) + ": chunk " + std::to_string(chunk_index) + " claims " +
                           std::to_string(chunk_length) + " bytes beyond the end of the file");
    }
    const std::string_view chunk(data.data() + pos + 8, chunk_length);
    if (chunk_index == 0 && chunk_type != kChunkJson) {
      return DataLossError(Quoted(path) + ": the first chunk is not JSON");
    }
    if (chunk_type == kChunkJson && chunk_index == 0) json_chunk = chunk;
    if (chunk_type == kChunkBin && chunk_index == 1) bin_chunk = chunk;
    pos += 8 + static_cast<size_t>(chunk_length);
    ++chunk_index;
  }
  HM_ASSIGN_OR_RETURN(const nlohmann::json gltf,
                      ParseJson(json_chunk, path.string() + " (JSON chunk)"));
  TriangleMesh mesh;
  try {
    const std::string version_string = gltf.at("asset").at("version").get<std::string>();
    if (version_string.rfind("2.", 0) != 0) {
      return UnimplementedError(Quoted(path) + ": asset.version '" + version_string +
                                "', only 2.x is supported");
    }
    const GlbReader reader(path, gltf, bin_chunk);
    if (!gltf.contains("meshes")) return mesh;
    bool all_have_normals = true, all_have_colors = true;
    for (const nlohmann::json& m : gltf.at("meshes")) {
      for (const nlohmann::json& p : m.at("primitives")) {
        const nlohmann::json& attributes = p.at("attributes");
        all_have_normals = all_have_normals && attributes.contains("NORMAL");
        all_have_colors = all_have_colors && attributes.contains("COLOR_0");
      }
    }
    for (size_t mi = 0; mi < gltf.at("meshes").size(); ++mi) {
      const nlohmann::json& primitives = gltf.at("meshes").at(mi).at("primitives");
      for (size_t pi = 0; pi < primitives.size(); ++pi) {
        const nlohmann::json& p = primitives.at(pi);
        const std::string where =
            Quoted(path) + ": mesh " + std::to_string(mi) + " primitive " + std::to_string(pi);
        const int mode = p.value("mode", kModeTriangles);
        if (mode != kModeTriangles && mode != kModePoints) continue;
        const nlohmann::json& attributes = p.at("attributes");
        if (!attributes.contains("POSITION")) return DataLossError(where + ": no POSITION");
        const int position_accessor = attributes.at("POSITION").get<int>();
        if (reader.ComponentType(position_accessor) != kFloat) {
          return UnimplementedError(where + ": POSITION must be float");
        }
        std::vector<double> v;
        int comps = 0;
        HM_RETURN_IF_ERROR(reader.ReadAccessor(position_accessor, &v, &comps, nullptr));
        if (comps != 3) return DataLossError(where + ": POSITION must be VEC3");
        const size_t base = mesh.vertices.size();
        const size_t count = v.size() / 3;
        for (size_t i = 0; i < count; ++i) {
          mesh.vertices.emplace_back(static_cast<float>(v[3 * i]), static_cast<float>(v[3 * i + 1]),
                                     static_cast<float>(v[3 * i + 2]));
        }
        if (all_have_normals) {
          HM_RETURN_IF_ERROR(
              reader.ReadAccessor(attributes.at("NORMAL").get<int>(), &v, &comps, nullptr));
          if (comps != 3 || v.size() != count * 3) {
            return DataLossError(where + ": NORMAL must be VEC3 with one per vertex");
          }
          for (size_t i = 0; i < count; ++i) {
            mesh.normals.emplace_back(static_cast<float>(v[3 * i]),
                                      static_cast<float>(v[3 * i + 1]),
                                      static_cast<float>(v[3 * i + 2]));
          }
        }
        if (all_have_colors) {
          bool normalized = false;
          HM_RETURN_IF_ERROR(
              reader.ReadAccessor(attributes.at("COLOR_0").get<int>(), &v, &comps, &normalized));
          if ((comps != 3 && comps != 4) || v.size() != count * static_cast<size_t>(comps) ||
              !normalized) {
            return DataLossError(where +
                                 ": COLOR_0 must be float or normalised VEC3/VEC4, one per vertex");
          }
          const auto byte = [](double c) {
            return static_cast<std::uint8_t>(std::lround(std::clamp(c, 0.0, 1.0) * 255.0));
          };
          for (size_t i = 0; i < count; ++i) {
            const size_t k = i * static_cast<size_t>(comps);
            mesh.colors.push_back(Rgb8{byte(v[k]), byte(v[k + 1]), byte(v[k + 2])});
          }
        }
        if (mode == kModePoints) continue;
        std::vector<double> indices;
        if (p.contains("indices")) {
          const int accessor = p.at("indices").get<int>();
          const int type = reader.ComponentType(accessor);
          if (type != kUnsignedByte && type != kUnsignedShort && type != kUnsignedInt) {
            return DataLossError(where + ": indices must be unsigned byte, short or int");
          }
          HM_RETURN_IF_ERROR(reader.ReadAccessor(accessor, &indices, &comps, nullptr));
          if (comps != 1) return DataLossError(where + ": indices must be SCALAR");
        } else {
          indices.resize(count);
          for (size_t i = 0; i < count; ++i) indices[i] = static_cast<double>(i);
        }
        if (indices.size() % 3 != 0) {
          return DataLossError(where + ": " + std::to_string(indices.size()) +
                               " indices is not a multiple of 3");
        }
        for (size_t i = 0; i < indices.size(); ++i) {
          if (indices[i] >= static_cast<double>(count)) {
            return DataLossError(where + ": index " + std::to_string(i) + " (" +
                                 std::to_string(static_cast<long long>(indices[i])) +
                                 ") is out of range for " + std::to_string(count) + " vertices");
          }
        }
        for (size_t i = 0; i < indices.size(); i += 3) {
          mesh.triangles.emplace_back(static_cast<int>(base + static_cast<size_t>(indices[i])),
                                      static_cast<int>(base + static_cast<size_t>(indices[i + 1])),
                                      static_cast<int>(base + static_cast<size_t>(indices[i + 2])));
        }
      }
    }
  } catch (const nlohmann::json::exception& e) {
    return DataLossError(Quoted(path) + ": bad glTF JSON: " + e.what());
  }
  return mesh;
}

}  // namespace hybridmap
