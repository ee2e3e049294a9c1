#pragma once
/// Reading an encoded image's size from its header, without OpenCV (so that the fuzz target of
/// this parser needs nothing else).

#include <cstdint>
#include <span>
#include <utility>

#include "hybridmap/core/status.h"

namespace hybridmap {

/// An encoded image's size (width, height) read from its header alone, decoding no pixel: a PNG's
/// IHDR, or a JPEG's start-of-frame marker. So that a decoder is never asked to allocate what a
/// small, hostile file claims (a decompression bomb). InvalidArgument for anything else.
StatusOr<std::pair<int, int>> EncodedImageSize(std::span<const std::uint8_t> bytes);

/// The most pixels any image is decoded to (8192 x 8192): a larger header is refused before the
/// decoder allocates anything.
inline constexpr std::uint64_t kMaxDecodedPixels = std::uint64_t{1} << 26;

}  // namespace hybridmap
