#include "hybridmap/io/npz.h"

#include <fmt/format.h>
#include <zlib.h>

#include <cstring>
#include <fstream>
#include <sstream>

namespace hybridmap {
namespace {

uint64_t ReadLe(std::string_view b, size_t at, int n) {
  uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[at + i]);
  return v;
}

// The value of `key` in a Python dict literal such as
// "{'descr': '<f8', 'fortran_order': False, 'shape': (3, 4), }": the text after "'key':" up to
// the next ',' at depth 0 (or the closing brace), trimmed.
bool DictValue(std::string_view header, std::string_view key, std::string* value) {
  const std::string quoted = fmt::format("'{}'", key);
  size_t at = header.find(quoted);
  if (at == std::string_view::npos) return false;
  at = header.find(':', at + quoted.size());
  if (at == std::string_view::npos) return false;
  ++at;
  int depth = 0;
  size_t end = at;
  for (; end < header.size(); ++end) {
    const char c = header[end];
    if (c == '(' || c == '[') ++depth;
    if (c == ')' || c == ']') --depth;
    if (depth == 0 && (c == ',' || c == '}')) break;
  }
  std::string v(header.substr(at, end - at));
  const size_t first = v.find_first_not_of(" \t");
  const size_t last = v.find_last_not_of(" \t");
  *value = first == std::string::npos ? "" : v.substr(first, last - first + 1);
  return true;
}

}  // namespace

StatusOr<NpyArray> ParseNpy(std::string_view b, const std::string& name) {
  auto error = [&](const std::string& what) { return DataLossError(name + ": " + what); };
  if (b.size() < 10 || b.substr(0, 6) != std::string_view("\x93NUMPY", 6))
    return error("not a .npy array (no \\x93NUMPY magic)");
  const int major = static_cast<unsigned char>(b[6]);
  size_t header_len = 0, header_at = 0;
  if (major == 1) {
    header_len = ReadLe(b, 8, 2);
    header_at = 10;
  } else if (major == 2 || major == 3) {
    if (b.size() < 12) return error("truncated .npy header");
    header_len = ReadLe(b, 8, 4);
    header_at = 12;
  } else {
    return error(fmt::format(".npy format version {} is not supported (1, 2, 3 are)", major));
  }
  if (header_at + header_len > b.size()) return error("truncated .npy header");
  const std::string_view header = b.substr(header_at, header_len);
  std::string descr, fortran, shape_text;
  if (!DictValue(header, "descr", &descr) || !DictValue(header, "fortran_order", &fortran) ||
      !DictValue(header, "shape", &shape_text)) {
    return error("bad .npy header '" + std::string(header) + "'");
  }
  if (descr.size() >= 2 && (descr.front() == '\'' || descr.front() == '"')) {
    descr = descr.substr(1, descr.size() - 2);
  } else {
    return error("dtype " + descr + " is a structured type (not supported)");
  }
  NpyArray a;
  a.dtype = descr;
  if (descr.find('O') != std::string::npos) {
    return error("is a pickled Python object (dtype '" + descr +
                 "'), for example a scipy sparse matrix; save it as a dense array");
  }
  if (descr.size() < 3) return error("unknown dtype '" + descr + "'");
  const char order = descr[0], kind = descr[1];
  int item = 0;
  try {
    item = std::stoi(descr.substr(2));
  } catch (const std::exception&) {
    return error("unknown dtype '" + descr + "'");
  }
  if (order == '>' && item > 1) {
    return error("dtype '" + descr + "' is big-endian (only little-endian arrays are read)");
  }
  const bool known = (kind == 'f' && (item == 4 || item == 8)) ||
                     ((kind == 'i' || kind == 'u') && (item == 1 || item == 4 || item == 8)) ||
                     (kind == 'b' && item == 1);
  if (!known || (order != '<' && order != '|' && !(order == '>' && item == 1))) {
    return error("unknown dtype '" + descr + "' (f4, f8, i1, i4, i8, u1, u4, u8, b1 are read)");
  }
  if (fortran == "True") return error("is in Fortran order (save it C-contiguous)");
  if (fortran != "False") return error("bad fortran_order '" + fortran + "'");
  // Shape: "(a, b, ...)" with an optional trailing comma.
  if (shape_text.size() < 2 || shape_text.front() != '(' || shape_text.back() != ')')
    return error("bad shape '" + shape_text + "'");
  int64_t count = 1;
  {
    std::string inner = shape_text.substr(1, shape_text.size() - 2);
    std::stringstream s(inner);
    std::string part;
    while (std::getline(s, part, ',')) {
      if (part.find_first_not_of(" \t") == std::string::npos) continue;
      try {
        size_t used = 0;
        const long long d = std::stoll(part, &used);
        if (d < 0) throw std::invalid_argument("negative");
        a.shape.push_back(d);
        if (d > 0 && count > (int64_t{1} << 40) / d) return error("shape too large");
        count *= d;
      } catch (const std::exception&) {
        return error("bad shape '" + shape_text + "'");
      }
    }
  }
  const size_t data_at = header_at + header_len;
  const uint64_t need = static_cast<uint64_t>(count) * static_cast<uint64_t>(item);
  if (b.size() - data_at < need) {
    return error(fmt::format("truncated: shape {} of {} needs {} bytes of data, has {}", shape_text,
                             descr, need, b.size() - data_at));
  }
  a.data.resize(static_cast<size_t>(count));
  const char* p = b.data() + data_at;
  for (int64_t i = 0; i < count; ++i, p += item) {
    double v = 0;
    if (kind == 'f' && item == 4) {
      float f;
      std::memcpy(&f, p, 4);
      v = f;
    } else if (kind == 'f') {
      std::memcpy(&v, p, 8);
    } else {
      const uint64_t u = ReadLe(std::string_view(p, static_cast<size_t>(item)), 0, item);
      if (kind == 'i') {
        const int shift = 64 - 8 * item;
        v = static_cast<double>(static_cast<int64_t>(u << shift) >> shift);
      } else {
        v = static_cast<double>(u);
      }
    }
    a.data[static_cast<size_t>(i)] = v;
  }
  return a;
}

StatusOr<NpzFile> NpzFile::Open(const std::filesystem::path& path) {
  NpzFile z;
  z.path_ = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError("cannot open '" + z.path_ + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  z.bytes_ = ss.str();
  const std::string_view b = z.bytes_;
  auto error = [&](const std::string& what) {
    return DataLossError(fmt::format("'{}': {}", z.path_, what));
  };
  // End of central directory: the last signature in the final 64 KiB + 22 bytes.
  if (b.size() < 22) return error("not a zip (.npz) file: too short");
  size_t eocd = std::string_view::npos;
  const size_t lowest = b.size() > 65557 ? b.size() - 65557 : 0;
  for (size_t i = b.size() - 22 + 1; i-- > lowest;) {
    if (ReadLe(b, i, 4) == 0x06054b50u) {
      eocd = i;
      break;
    }
  }
  if (eocd == std::string_view::npos)
    return error("not a zip (.npz) file: no end of central directory (truncated?)");
  uint64_t entries = ReadLe(b, eocd + 10, 2);
  uint64_t cd_size = ReadLe(b, eocd + 12, 4);
  uint64_t cd_offset = ReadLe(b, eocd + 16, 4);
  if (entries == 0xFFFF || cd_size == 0xFFFFFFFFu || cd_offset == 0xFFFFFFFFu) {
    // Zip64: the locator sits just before the end record.
    if (eocd < 20 || ReadLe(b, eocd - 20, 4) != 0x07064b50u) return error("bad zip64 locator");
    const uint64_t rec = ReadLe(b, eocd - 20 + 8, 8);
    if (rec + 56 > b.size() || ReadLe(b, rec, 4) != 0x06064b50u)
      return error("bad zip64 end of central directory");
    entries = ReadLe(b, rec + 32, 8);
    cd_size = ReadLe(b, rec + 40, 8);
    cd_offset = ReadLe(b, rec + 48, 8);
  }
  if (cd_offset + cd_size > b.size()) return error("central directory beyond the end (truncated?)");
  size_t at = cd_offset;
  for (uint64_t e = 0; e < entries; ++e) {
    if (at + 46 > b.size() || ReadLe(b, at, 4) != 0x02014b50u)
      return error(fmt::format("bad central directory entry {}", e));
    Entry entry;
    const uint16_t flags = static_cast<uint16_t>(ReadLe(b, at + 8, 2));
    entry.method = static_cast<uint16_t>(ReadLe(b, at + 10, 2));
    entry.crc = static_cast<uint32_t>(ReadLe(b, at + 16, 4));
    entry.compressed_size = ReadLe(b, at + 20, 4);
    entry.size = ReadLe(b, at + 24, 4);
    const size_t name_len = ReadLe(b, at + 28, 2), extra_len = ReadLe(b, at + 30, 2),
                 comment_len = ReadLe(b, at + 32, 2);
    entry.local_header_offset = ReadLe(b, at + 42, 4);
    if (at + 46 + name_len + extra_len + comment_len > b.size())
      return error("central directory truncated");
    std::string name(b.substr(at + 46, name_len));
    // Zip64 extra field: the 8-byte values of the fields saturated above, in this order.
    size_t x = at + 46 + name_len;
    const size_t x_end = x + extra_len;
    while (x + 4 <= x_end) {
      const uint64_t id = ReadLe(b, x, 2), len = ReadLe(b, x + 2, 2);
      if (x + 4 + len > x_end) break;
      if (id == 0x0001) {
        size_t f = x + 4;
        auto next = [&](uint64_t* v) {
          if (*v == 0xFFFFFFFFu && f + 8 <= x + 4 + len) {
            *v = ReadLe(b, f, 8);
            f += 8;
          }
        };
        next(&entry.size);
        next(&entry.compressed_size);
        next(&entry.local_header_offset);
      }
      x += 4 + len;
    }
    at += 46 + name_len + extra_len + comment_len;
    if (flags & 1) return error("entry '" + name + "' is encrypted");
    if (name.size() > 4 && name.substr(name.size() - 4) == ".npy") name.resize(name.size() - 4);
    z.entries_[name] = entry;
  }
  return z;
}

std::vector<std::string> NpzFile::Keys() const {
  std::vector<std::string> keys;
  for (const auto& [k, e] : entries_) keys.push_back(k);
  return keys;
}

StatusOr<NpyArray> NpzFile::Read(const std::string& key) const {
  const std::string name = fmt::format("'{}' key '{}'", path_, key);
  auto it = entries_.find(key);
  if (it == entries_.end()) {
    std::string keys;
    for (const auto& [k, e] : entries_) keys += (keys.empty() ? "" : ", ") + k;
    return NotFoundError(name + ": no such array (the file has: " + keys + ")");
  }
  const Entry& e = it->second;
  const std::string_view b = bytes_;
  const uint64_t h = e.local_header_offset;
  if (h + 30 > b.size() || ReadLe(b, h, 4) != 0x04034b50u)
    return DataLossError(name + ": bad local zip header (truncated?)");
  const uint64_t data_at = h + 30 + ReadLe(b, h + 26, 2) + ReadLe(b, h + 28, 2);
  if (data_at + e.compressed_size > b.size()) return DataLossError(name + ": zip entry truncated");
  const std::string_view packed = b.substr(data_at, e.compressed_size);
  std::string raw;
  if (e.method == 0) {
    raw.assign(packed);
  } else if (e.method == 8) {
    if (e.size > (uint64_t{1} << 34)) return DataLossError(name + ": entry too large");
    raw.resize(e.size);
    z_stream s{};
    if (inflateInit2(&s, -MAX_WBITS) != Z_OK) return InternalError(name + ": inflateInit failed");
    s.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(packed.data()));
    s.avail_in = static_cast<uInt>(packed.size());
    s.next_out = reinterpret_cast<Bytef*>(raw.data());
    s.avail_out = static_cast<uInt>(raw.size());
    const int rc = inflate(&s, Z_FINISH);
    const uint64_t out = s.total_out;
    inflateEnd(&s);
    if (rc != Z_STREAM_END || out != e.size) {
      return DataLossError(fmt::format("{}: deflate data is corrupt or truncated ({} of {} bytes)",
                                       name, out, e.size));
    }
  } else {
    return DataLossError(
        fmt::format("{}: zip compression method {} is not supported (stored and "
                    "deflate are)",
                    name, e.method));
  }
  const uint32_t crc = static_cast<uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(raw.data()), static_cast<uInt>(raw.size())));
  if (crc != e.crc) return DataLossError(name + ": CRC mismatch (corrupt file)");
  return ParseNpy(raw, name);
}

}  // namespace hybridmap
