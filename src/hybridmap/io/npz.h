#pragma once
/// Reading NumPy arrays: .npy (format versions 1-3; little-endian f4, f8, i4, i8, u4, u8 and
/// u1 / b1; C order) and .npz archives of them (zip files whose entries are stored or deflated,
/// zip64 records included). Errors name the file and key; a pickled object array (dtype 'O',
/// e.g. a scipy sparse matrix) is refused with a message that says so.

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "hybridmap/core/status.h"

namespace hybridmap {

/// One array, its values converted to double (exact for the integers of model files).
struct NpyArray {
  std::string dtype;  // as in the header, e.g. "<f8"
  std::vector<int64_t> shape;
  std::vector<double> data;  // row-major (C order)
  int64_t size() const { return static_cast<int64_t>(data.size()); }
};

/// Parses one .npy file image; `name` (e.g. "model.npz: v_template") prefixes every error.
StatusOr<NpyArray> ParseNpy(std::string_view bytes, const std::string& name);

/// The entries of a .npz file, by key (the entry name without ".npy"), still encoded.
class NpzFile {
 public:
  static StatusOr<NpzFile> Open(const std::filesystem::path& path);
  bool Has(const std::string& key) const { return entries_.count(key) != 0; }
  std::vector<std::string> Keys() const;
  /// Decompresses (checking the CRC) and parses the array `key`.
  StatusOr<NpyArray> Read(const std::string& key) const;
  const std::string& path() const { return path_; }

 private:
  struct Entry {
    uint16_t method = 0;
    uint32_t crc = 0;
    uint64_t compressed_size = 0, size = 0, local_header_offset = 0;
  };
  std::string path_;
  std::string bytes_;
  std::map<std::string, Entry> entries_;
};

}  // namespace hybridmap
