#include "hybridmap/io/ply.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "hybridmap/io/file_io.h"
#include "hybridmap/io/text_util.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;
using io_internal::Quoted;

// ---------------------------------------------------------------------------------------------
// Writing.

Status CheckAttributes(size_t n, size_t colors, size_t normals, const fs::path& path) {
  if (colors != 0 && colors != n) {
    return InvalidArgumentError("cannot write " + Quoted(path) + ": " + std::to_string(colors) +
                                " colours for " + std::to_string(n) + " vertices");
  }
  if (normals != 0 && normals != n) {
    return InvalidArgumentError("cannot write " + Quoted(path) + ": " + std::to_string(normals) +
                                " normals for " + std::to_string(n) + " vertices");
  }
  return Status::Ok();
}

template <typename T>
void AppendLittleEndian(std::string* out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
  out->append(bytes, sizeof(T));
}

void AppendFloatText(std::string* out, float v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.9g", static_cast<double>(v));
  *out += buffer;
}

Status WritePlyImpl(const fs::path& path, const std::vector<Eigen::Vector3f>& points,
                    const std::vector<Rgb8>& colors, const std::vector<Eigen::Vector3f>& normals,
                    const std::vector<Eigen::Vector3i>* triangles, PlyFormat format) {
  HM_RETURN_IF_ERROR(CheckAttributes(points.size(), colors.size(), normals.size(), path));
  const bool ascii = format == PlyFormat::kAscii;
  if (triangles != nullptr) {
    for (size_t f = 0; f < triangles->size(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const int v = (*triangles)[f][k];
        if (v < 0 || static_cast<size_t>(v) >= points.size()) {
          return InvalidArgumentError("cannot write " + Quoted(path) + ": triangle " +
                                      std::to_string(f) + " has vertex index " + std::to_string(v) +
                                      " outside [0, " + std::to_string(points.size()) + ")");
        }
      }
    }
  }
  std::string out;
  out += "ply\n";
  out += ascii ? "format ascii 1.0\n" : "format binary_little_endian 1.0\n";
  out += "comment written by hybridmap\n";
  out += "element vertex " + std::to_string(points.size()) + "\n";
  out += "property float x\nproperty float y\nproperty float z\n";
  if (!normals.empty()) out += "property float nx\nproperty float ny\nproperty float nz\n";
  if (!colors.empty()) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (triangles != nullptr) {
    out += "element face " + std::to_string(triangles->size()) + "\n";
    out += "property list uchar int vertex_indices\n";
  }
  out += "end_header\n";

  for (size_t i = 0; i < points.size(); ++i) {
    if (ascii) {
      for (int k = 0; k < 3; ++k) {
        if (k > 0) out += ' ';
        AppendFloatText(&out, points[i][k]);
      }
      if (!normals.empty()) {
        for (int k = 0; k < 3; ++k) {
          out += ' ';
          AppendFloatText(&out, normals[i][k]);
        }
      }
      if (!colors.empty()) {
        out += ' ' + std::to_string(colors[i].r) + ' ' + std::to_string(colors[i].g) + ' ' +
               std::to_string(colors[i].b);
      }
      out += '\n';
    } else {
      for (int k = 0; k < 3; ++k) AppendLittleEndian(&out, points[i][k]);
      if (!normals.empty()) {
        for (int k = 0; k < 3; ++k) AppendLittleEndian(&out, normals[i][k]);
      }
      if (!colors.empty()) {
        out += static_cast<char>(colors[i].r);
        out += static_cast<char>(colors[i].g);
        out += static_cast<char>(colors[i].b);
      }
    }
  }
  if (triangles != nullptr) {
    for (const Eigen::Vector3i& t : *triangles) {
      if (ascii) {
        out += "3 " + std::to_string(t[0]) + ' ' + std::to_string(t[1]) + ' ' +
               std::to_string(t[2]) + '\n';
      } else {
        out += static_cast<char>(3);
        for (int k = 0; k < 3; ++k) AppendLittleEndian(&out, static_cast<std::int32_t>(t[k]));
      }
    }
  }
  return WriteFileBytes(path, out);
}

// ---------------------------------------------------------------------------------------------
// Reading.

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

bool ParsePlyType(std::string_view name, PlyType* type) {
  struct Entry {
    std::string_view name;
    PlyType type;
  };
  static constexpr Entry kTypes[] = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},    {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},  {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},    {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  for (const Entry& e : kTypes) {
    if (e.name == name) {
      *type = e.type;
      return true;
    }
  }
  return false;
}

size_t TypeSize(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 1;
}

bool IsFloatType(PlyType t) { return t == PlyType::kFloat32 || t == PlyType::kFloat64; }

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // the item type for lists
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
  int header_line = 0;
};

struct PlyElement {
  std::string name;
  long long count = 0;
  std::vector<PlyProperty> properties;
  int header_line = 0;
};

enum class PlyEncoding { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

struct PlyHeader {
  PlyEncoding encoding = PlyEncoding::kAscii;
  std::vector<PlyElement> elements;
  size_t data_offset = 0;
};

StatusOr<PlyHeader> ParseHeader(std::string_view data, const fs::path& path) {
  PlyHeader header;
  size_t pos = 0;
  int line_number = 0;
  bool have_format = false;
  bool ended = false;
  const auto error = [&](const std::string& what) {
    return DataLossError(path.string() + ":" + std::to_string(line_number) +
                         ": bad PLY header: " + what);
  };
  while (pos < data.size() && !ended) {
    const size_t newline = data.find('\n', pos);
    if (newline == std::string_view::npos) {
      ++line_number;
      return error("no 'end_header' line before the end of the file");
    }
    std::string_view line = data.substr(pos, newline - pos);
    pos = newline + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::vector<std::string_view> tokens = io_internal::SplitWhitespace(line);
    if (line_number == 1) {
      if (tokens.size() != 1 || tokens[0] != "ply") {
        return error("the first line must be 'ply' (not a PLY file)");
      }
      continue;
    }
    if (tokens.empty()) continue;
    const std::string_view keyword = tokens[0];
    if (keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "format") {
      if (tokens.size() != 3) return error("expected 'format <encoding> 1.0'");
      if (tokens[1] == "ascii") {
        header.encoding = PlyEncoding::kAscii;
      } else if (tokens[1] == "binary_little_endian") {
        header.encoding = PlyEncoding::kBinaryLittleEndian;
      } else if (tokens[1] == "binary_big_endian") {
        header.encoding = PlyEncoding::kBinaryBigEndian;
      } else {
        return error("unknown format '" + std::string(tokens[1]) + "'");
      }
      if (tokens[2] != "1.0" && tokens[2] != "1") {
        return error("unsupported version '" + std::string(tokens[2]) + "'");
      }
      have_format = true;
    } else if (keyword == "element") {
      long long count = 0;
      if (tokens.size() != 3 || !io_internal::ParseInt(tokens[2], &count) || count < 0) {
        return error("expected 'element <name> <count>' with a non-negative count");
      }
      for (const PlyElement& e : header.elements) {
        if (e.name == tokens[1]) return error("duplicate element '" + e.name + "'");
      }
      header.elements.push_back({std::string(tokens[1]), count, {}, line_number});
    } else if (keyword == "property") {
      if (header.elements.empty()) return error("'property' before any 'element'");
      PlyProperty prop;
      prop.header_line = line_number;
      if (tokens.size() == 5 && tokens[1] == "list") {
        prop.is_list = true;
        if (!ParsePlyType(tokens[2], &prop.count_type) || IsFloatType(prop.count_type)) {
          return error("bad list count type '" + std::string(tokens[2]) + "'");
        }
        if (!ParsePlyType(tokens[3], &prop.type)) {
          return error("bad list item type '" + std::string(tokens[3]) + "'");
        }
        prop.name = std::string(tokens[4]);
      } else if (tokens.size() == 3) {
        if (!ParsePlyType(tokens[1], &prop.type)) {
          return error("unknown property type '" + std::string(tokens[1]) + "'");
        }
        prop.name = std::string(tokens[2]);
      } else {
        return error(
            "expected 'property <type> <name>' or 'property list <count type> <item "
            "type> <name>'");
      }
      header.elements.back().properties.push_back(std::move(prop));
    } else if (keyword == "end_header") {
      ended = true;
    } else {
      return error("unknown keyword '" + std::string(keyword) + "'");
    }
  }
  if (!ended) return error("no 'end_header' line before the end of the file");
  if (!have_format) return error("no 'format' line");
  header.data_offset = pos;
  return header;
}

// Reads values from binary data (either byte order).
class BinaryCursor {
 public:
  BinaryCursor(std::string_view data, size_t pos, bool swap)
      : data_(data), pos_(pos), swap_(swap) {}

  // False at the end of the data.
  bool Read(PlyType type, double* value) {
    const size_t n = TypeSize(type);
    if (pos_ + n > data_.size()) return false;
    unsigned char b[8];
    std::memcpy(b, data_.data() + pos_, n);
    pos_ += n;
    if (swap_) std::reverse(b, b + n);
    switch (type) {
      case PlyType::kInt8:
        *value = static_cast<std::int8_t>(b[0]);
        break;
      case PlyType::kUint8:
        *value = b[0];
        break;
      case PlyType::kInt16:
        *value = Load<std::int16_t>(b);
        break;
      case PlyType::kUint16:
        *value = Load<std::uint16_t>(b);
        break;
      case PlyType::kInt32:
        *value = Load<std::int32_t>(b);
        break;
      case PlyType::kUint32:
        *value = Load<std::uint32_t>(b);
        break;
      case PlyType::kFloat32:
        *value = Load<float>(b);
        break;
      case PlyType::kFloat64:
        *value = Load<double>(b);
        break;
    }
    return true;
  }
  // Empty: binary data has no tokens to complain about.
  std::string BadToken() const { return {}; }
  std::string Where() const { return "byte " + std::to_string(pos_); }
  size_t remaining() const { return data_.size() - pos_; }

 private:
  template <typename T>
  static T Load(const unsigned char* b) {
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
  }

  std::string_view data_;
  size_t pos_;
  bool swap_;
};

// Reads whitespace-separated numbers from ascii data, tracking the line.
class AsciiCursor {
 public:
  AsciiCursor(std::string_view data, size_t pos, int first_line)
      : data_(data), pos_(pos), line_(first_line) {}

  bool Read(PlyType type, double* value) {
    bad_token_.clear();
    while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_]))) {
      if (data_[pos_] == '\n') ++line_;
      ++pos_;
    }
    if (pos_ >= data_.size()) return false;
    const size_t start = pos_;
    while (pos_ < data_.size() && !std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
    const std::string_view token = data_.substr(start, pos_ - start);
    if (!io_internal::ParseDouble(token, value) || (!IsFloatType(type) && !std::isfinite(*value))) {
      bad_token_ = std::string(token);
      return false;
    }
    return true;
  }
  std::string BadToken() const { return bad_token_; }
  std::string Where() const { return "line " + std::to_string(line_); }
  size_t remaining() const { return data_.size() - pos_; }

 private:
  std::string_view data_;
  size_t pos_;
  int line_;
  std::string bad_token_;
};

struct PlyData {
  std::vector<Eigen::Vector3f> points;
  std::vector<Rgb8> colors;
  std::vector<Eigen::Vector3f> normals;
  std::vector<Eigen::Vector3i> triangles;
};

std::uint8_t ToColorByte(double v, PlyType type) {
  if (IsFloatType(type)) v *= 255.0;
  if (!(v > 0)) return 0;
  if (v >= 255) return 255;
  return static_cast<std::uint8_t>(std::lround(v));
}

// Index of the property named `name` (or `alias` when not empty), -1 when absent.
int FindProperty(const PlyElement& e, std::string_view name, std::string_view alias = {}) {
  for (size_t i = 0; i < e.properties.size(); ++i) {
    const std::string& n = e.properties[i].name;
    if (n == name || (!alias.empty() && n == alias)) return static_cast<int>(i);
  }
  return -1;
}

std::string FormatNumber(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.10g", v);
  return buffer;
}

template <typename Cursor>
Status ReadBody(const PlyHeader& header, Cursor cursor, const fs::path& path, bool want_faces,
                PlyData* out) {
  const auto entry_error = [&](const PlyElement& e, long long entry, const std::string& what) {
    return DataLossError(path.string() + ": element '" + e.name + "' entry " +
                         std::to_string(entry) + " of " + std::to_string(e.count) + " (" +
                         cursor.Where() + "): " + what);
  };
  const auto read_error = [&](const PlyElement& e, long long entry, const PlyProperty& p) {
    const std::string token = cursor.BadToken();
    if (!token.empty()) {
      return entry_error(e, entry, "cannot parse '" + token + "' as property '" + p.name + "'");
    }
    return entry_error(e, entry, "file truncated while reading property '" + p.name + "'");
  };

  long long vertex_count = -1;
  for (const PlyElement& e : header.elements) {
    if (e.name == "vertex") vertex_count = e.count;
  }
  if (vertex_count < 0) return DataLossError(path.string() + ": PLY file has no 'vertex' element");

  for (const PlyElement& e : header.elements) {
    const bool is_vertex = e.name == "vertex";
    const bool is_face = want_faces && e.name == "face";
    int slot_of[9] = {-1, -1, -1, -1, -1, -1, -1, -1, -1};  // x y z nx ny nz r g b -> property
    std::vector<int> property_slot(e.properties.size(), -1);
    int face_list = -1;
    bool has_normals = false, has_colors = false;
    if (is_vertex) {
      static constexpr std::string_view kNames[9][2] = {{"x", ""},
                                                        {"y", ""},
                                                        {"z", ""},
                                                        {"nx", ""},
                                                        {"ny", ""},
                                                        {"nz", ""},
                                                        {"red", "diffuse_red"},
                                                        {"green", "diffuse_green"},
                                                        {"blue", "diffuse_blue"}};
      for (int s = 0; s < 9; ++s) {
        slot_of[s] = FindProperty(e, kNames[s][0], kNames[s][1]);
        if (slot_of[s] >= 0 && e.properties[static_cast<size_t>(slot_of[s])].is_list) {
          return DataLossError(
              path.string() + ":" +
              std::to_string(e.properties[static_cast<size_t>(slot_of[s])].header_line) +
              ": vertex property '" + e.properties[static_cast<size_t>(slot_of[s])].name +
              "' must not be a list");
        }
      }
      if (slot_of[0] < 0 || slot_of[1] < 0 || slot_of[2] < 0) {
        return DataLossError(path.string() + ":" + std::to_string(e.header_line) +
                             ": element 'vertex' lacks property x, y or z");
      }
      has_normals = slot_of[3] >= 0 && slot_of[4] >= 0 && slot_of[5] >= 0;
      has_colors = slot_of[6] >= 0 && slot_of[7] >= 0 && slot_of[8] >= 0;
      for (int s = 0; s < 9; ++s) {
        if (s >= 3 && s < 6 && !has_normals) continue;
        if (s >= 6 && !has_colors) continue;
        property_slot[static_cast<size_t>(slot_of[s])] = s;
      }
      // Never reserve more than the data could hold (a corrupt count must not exhaust memory).
      const size_t cap = std::min<size_t>(static_cast<size_t>(e.count), cursor.remaining());
      out->points.reserve(cap);
      if (has_colors) out->colors.reserve(cap);
      if (has_normals) out->normals.reserve(cap);
    }
    if (is_face) {
      face_list = FindProperty(e, "vertex_indices", "vertex_index");
      if (face_list < 0) {
        return DataLossError(path.string() + ":" + std::to_string(e.header_line) +
                             ": element 'face' has no list property vertex_indices or "
                             "vertex_index");
      }
      const PlyProperty& p = e.properties[static_cast<size_t>(face_list)];
      if (!p.is_list || IsFloatType(p.type)) {
        return DataLossError(path.string() + ":" + std::to_string(p.header_line) +
                             ": face property '" + p.name +
                             "' must be a list of integers (e.g. 'list uchar int')");
      }
      out->triangles.reserve(std::min<size_t>(static_cast<size_t>(e.count), cursor.remaining()));
    }

    double values[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    std::vector<int> polygon;
    for (long long entry = 0; entry < e.count; ++entry) {
      for (size_t pi = 0; pi < e.properties.size(); ++pi) {
        const PlyProperty& p = e.properties[pi];
        if (!p.is_list) {
          double v = 0;
          if (!cursor.Read(p.type, &v)) return read_error(e, entry, p);
          if (property_slot[pi] >= 0) values[property_slot[pi]] = v;
          continue;
        }
        double count_value = 0;
        if (!cursor.Read(p.count_type, &count_value)) return read_error(e, entry, p);
        if (count_value < 0 || count_value > 1e9) {
          return entry_error(e, entry, "bad list length " + FormatNumber(count_value));
        }
        const long long count = static_cast<long long>(count_value);
        const bool keep = is_face && static_cast<int>(pi) == face_list;
        polygon.clear();
        for (long long k = 0; k < count; ++k) {
          double v = 0;
          if (!cursor.Read(p.type, &v)) return read_error(e, entry, p);
          if (!keep) continue;
          if (v < 0 || v >= static_cast<double>(vertex_count) || v != std::floor(v)) {
            return entry_error(e, entry,
                               "vertex index " + FormatNumber(v) + " out of range [0, " +
                                   std::to_string(vertex_count) + ")");
          }
          polygon.push_back(static_cast<int>(v));
        }
        for (size_t k = 2; k < polygon.size(); ++k) {
          out->triangles.emplace_back(polygon[0], polygon[k - 1], polygon[k]);
        }
      }
      if (is_vertex) {
        out->points.emplace_back(static_cast<float>(values[0]), static_cast<float>(values[1]),
                                 static_cast<float>(values[2]));
        if (has_normals) {
          out->normals.emplace_back(static_cast<float>(values[3]), static_cast<float>(values[4]),
                                    static_cast<float>(values[5]));
        }
        if (has_colors) {
          const auto type = [&](int s) {
            return e.properties[static_cast<size_t>(slot_of[s])].type;
          };
          out->colors.push_back(Rgb8{ToColorByte(values[6], type(6)),
                                     ToColorByte(values[7], type(7)),
                                     ToColorByte(values[8], type(8))});
        }
      }
    }
  }
  return Status::Ok();
}

StatusOr<PlyData> ReadPly(const fs::path& path, bool want_faces) {
  HM_ASSIGN_OR_RETURN(const std::string data, io_internal::ReadTextFile(path));
  HM_ASSIGN_OR_RETURN(const PlyHeader header, ParseHeader(data, path));
  PlyData out;
  if (header.encoding == PlyEncoding::kAscii) {
    int header_lines = 0;
    for (size_t i = 0; i < header.data_offset; ++i) header_lines += data[i] == '\n';
    HM_RETURN_IF_ERROR(ReadBody(header, AsciiCursor(data, header.data_offset, header_lines + 1),
                                path, want_faces, &out));
  } else {
    const bool file_big = header.encoding == PlyEncoding::kBinaryBigEndian;
    const bool swap = file_big != (std::endian::native == std::endian::big);
    HM_RETURN_IF_ERROR(
        ReadBody(header, BinaryCursor(data, header.data_offset, swap), path, want_faces, &out));
  }
  return out;
}

}  // namespace

Status WritePly(const fs::path& path, const TriangleMesh& mesh, PlyFormat format) {
  return WritePlyImpl(path, mesh.vertices, mesh.colors, mesh.normals, &mesh.triangles, format);
}

Status WritePly(const fs::path& path, const PointCloud& cloud, PlyFormat format) {
  return WritePlyImpl(path, cloud.points, cloud.colors, cloud.normals, nullptr, format);
}

StatusOr<TriangleMesh> ReadPlyMesh(const fs::path& path) {
  HM_ASSIGN_OR_RETURN(PlyData data, ReadPly(path, true));
  TriangleMesh mesh;
  mesh.vertices = std::move(data.points);
  mesh.colors = std::move(data.colors);
  mesh.normals = std::move(data.normals);
  mesh.triangles = std::move(data.triangles);
  return mesh;
}

StatusOr<PointCloud> ReadPlyPointCloud(const fs::path& path) {
  HM_ASSIGN_OR_RETURN(PlyData data, ReadPly(path, false));
  PointCloud cloud;
  cloud.points = std::move(data.points);
  cloud.colors = std::move(data.colors);
  cloud.normals = std::move(data.normals);
  return cloud;
}

}  // namespace hybridmap
