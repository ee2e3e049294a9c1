#include "hybridmap/io/image_header.h"

#include <fmt/format.h>

#include <algorithm>

namespace hybridmap {

StatusOr<std::pair<int, int>> EncodedImageSize(std::span<const std::uint8_t> bytes) {
  const auto be16 = [&](size_t at) { return (bytes[at] << 8) | bytes[at + 1]; };
  const auto be32 = [&](size_t at) {
    return (static_cast<std::uint32_t>(bytes[at]) << 24) | (bytes[at + 1] << 16) |
           (bytes[at + 2] << 8) | bytes[at + 3];
  };
  static constexpr std::uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (bytes.size() >= 24 && std::equal(kPng, kPng + 8, bytes.begin())) {
    // The first chunk is IHDR: length (4), "IHDR", width (4), height (4).
    if (!(bytes[12] == 'I' && bytes[13] == 'H' && bytes[14] == 'D' && bytes[15] == 'R'))
      return InvalidArgumentError("PNG image without an IHDR chunk first");
    const std::uint32_t w = be32(16), h = be32(20);
    if (w == 0 || h == 0 || w > 1u << 16 || h > 1u << 16)
      return InvalidArgumentError(fmt::format("PNG header says {}x{}", w, h));
    return std::pair<int, int>(static_cast<int>(w), static_cast<int>(h));
  }
  if (bytes.size() >= 4 && bytes[0] == 0xFF && bytes[1] == 0xD8) {
    // Markers after SOI: each FF xx with a 2-byte length, until a start of frame (C0-CF but
    // C4 DHT, C8 JPG, CC DAC): length, precision, height, width.
    size_t at = 2;
    while (at + 4 <= bytes.size()) {
      if (bytes[at] != 0xFF) return InvalidArgumentError("JPEG image with a broken marker");
      const std::uint8_t marker = bytes[at + 1];
      if (marker == 0xFF) {  // fill byte
        ++at;
        continue;
      }
      if (marker == 0xD8 || (marker >= 0xD0 && marker <= 0xD7) || marker == 0x01) {
        at += 2;  // no length
        continue;
      }
      const int length = be16(at + 2);
      if (length < 2) return InvalidArgumentError("JPEG image with a broken marker length");
      const bool sof =
          marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
      if (sof) {
        if (at + 9 > bytes.size()) break;
        const int h = be16(at + 5), w = be16(at + 7);
        if (w == 0 || h == 0)
          return InvalidArgumentError(fmt::format("JPEG header says {}x{}", w, h));
        return std::pair<int, int>(w, h);
      }
      if (marker == 0xD9 || marker == 0xDA) break;  // end, or scan data before any frame
      at += 2 + static_cast<size_t>(length);
    }
    return InvalidArgumentError("JPEG image without a start-of-frame header");
  }
  return InvalidArgumentError("image is neither PNG nor JPEG");
}

}  // namespace hybridmap
