// libFuzzer target: arbitrary bytes as an encoded image whose size the server reads from its
// header before it decodes any pixel (io/image_header.h). A size it returns must be one the
// parser promised: both sides positive, neither above 65536.

#include <cstddef>
#include <cstdint>
#include <span>

#include "hybridmap/io/image_header.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto result = hybridmap::EncodedImageSize(std::span<const std::uint8_t>(data, size));
  if (result.ok()) {
    const auto [w, h] = *result;
    if (w <= 0 || h <= 0 || w > 65536 || h > 65536) __builtin_trap();
  }
  return 0;
}
