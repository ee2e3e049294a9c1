#pragma once
/// Little-endian byte writing and bounds-checked reading for the wire protocols. Every read
/// checks the remaining length first; a short or malformed buffer gives an error naming the
/// field, never an out-of-bounds access.

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "hybridmap/core/status.h"

namespace hybridmap::net {

class ByteWriter {
 public:
  explicit ByteWriter(std::vector<std::uint8_t>* out) : out_(out) {}
  template <typename T>
  void Put(T value) {
    static_assert(std::is_arithmetic_v<T>);
    // resize + memcpy (not insert from a local array, which trips a GCC 12 false positive of
    // -Wstringop-overflow); the machines we target are little-endian.
    const size_t at = out_->size();
    out_->resize(at + sizeof(T));
    std::memcpy(out_->data() + at, &value, sizeof(T));
  }
  void PutBytes(std::span<const std::uint8_t> bytes) {
    if (bytes.empty()) return;
    const size_t at = out_->size();
    out_->resize(at + bytes.size());
    std::memcpy(out_->data() + at, bytes.data(), bytes.size());
  }
  /// u32 length, then the bytes.
  void PutString(std::string_view s) {
    Put<std::uint32_t>(static_cast<std::uint32_t>(s.size()));
    PutBytes(std::span(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()));
  }

 private:
  std::vector<std::uint8_t>* out_;
};

class ByteReader {
 public:
  explicit ByteReader(std::span<const std::uint8_t> data) : data_(data) {}

  size_t remaining() const { return data_.size() - offset_; }
  size_t offset() const { return offset_; }

  template <typename T>
  Status Get(std::string_view field, T* value) {
    static_assert(std::is_arithmetic_v<T>);
    if (remaining() < sizeof(T)) return Truncated(field, sizeof(T));
    std::memcpy(value, data_.data() + offset_, sizeof(T));
    offset_ += sizeof(T);
    return Status::Ok();
  }
  /// A view of the next n bytes (valid while the buffer lives).
  Status GetBytes(std::string_view field, size_t n, std::span<const std::uint8_t>* bytes) {
    if (remaining() < n) return Truncated(field, n);
    *bytes = data_.subspan(offset_, n);
    offset_ += n;
    return Status::Ok();
  }
  /// u32 length (at most max_length), then the bytes.
  Status GetString(std::string_view field, size_t max_length, std::string* s) {
    std::uint32_t n = 0;
    HM_RETURN_IF_ERROR(Get(field, &n));
    if (n > max_length) {
      return InvalidArgumentError(std::string(field) + " is " + std::to_string(n) +
                                  " bytes long, more than the limit of " +
                                  std::to_string(max_length));
    }
    std::span<const std::uint8_t> bytes;
    HM_RETURN_IF_ERROR(GetBytes(field, n, &bytes));
    s->assign(bytes.begin(), bytes.end());
    return Status::Ok();
  }
  /// Fails unless every byte was consumed.
  Status ExpectEnd(std::string_view message) const {
    if (remaining() == 0) return Status::Ok();
    return InvalidArgumentError(std::string(message) + " has " + std::to_string(remaining()) +
                                " unexpected trailing bytes");
  }

 private:
  Status Truncated(std::string_view field, size_t need) const {
    return DataLossError("truncated message: " + std::string(field) + " needs " +
                         std::to_string(need) + " bytes at offset " + std::to_string(offset_) +
                         ", only " + std::to_string(remaining()) + " left");
  }

  std::span<const std::uint8_t> data_;
  size_t offset_ = 0;
};

}  // namespace hybridmap::net
