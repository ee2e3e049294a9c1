#pragma once
/// Reading and writing images (OpenCV imgcodecs underneath; no OpenCV types in this API).
/// Colour images are RGB in memory; files hold whatever the codec stores (PNG/JPEG files written
/// here look normal in any viewer). Depth images are float metres in memory (0 = invalid) and
/// 16-bit single-channel PNGs on disk, `stored value = metres * depth_scale` (depth_scale 1000:
/// millimetres; TUM RGB-D uses 5000).
/// All functions return an error naming the file instead of throwing.

#include <cstdint>
#include <filesystem>
#include <span>
#include <utility>
#include <vector>

#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"
#include "hybridmap/io/image_header.h"

namespace hybridmap {

inline constexpr double kMillimetreDepthScale = 1000.0;
inline constexpr int kDefaultJpegQuality = 90;

/// Reads a PNG or JPEG (or anything imgcodecs decodes) with 8-bit samples and 1 (grey), 3 (BGR on
/// disk) or 4 (BGRA, alpha dropped) channels, converted to RGB. 16-bit images are rejected.
StatusOr<ColorImage> ReadColorImage(const std::filesystem::path& path);

/// Writes an 8-bit RGB PNG (lossless).
Status WriteColorPng(const std::filesystem::path& path, const ColorImage& image);
/// Writes a JPEG; `quality` in [0, 100].
Status WriteColorJpeg(const std::filesystem::path& path, const ColorImage& image,
                      int quality = kDefaultJpegQuality);

/// Reads a 16-bit single-channel PNG; metres = stored value / depth_scale (0 stays 0 = invalid).
/// Rejects 8-bit or multi-channel images with an error naming the file and its actual type.
StatusOr<DepthImage> ReadDepthPng(const std::filesystem::path& path,
                                  double depth_scale = kMillimetreDepthScale);
/// Writes a 16-bit PNG: stored = round(metres * depth_scale) clamped to [0, 65535]; invalid (0,
/// negative or non-finite) depths are stored as 0.
Status WriteDepthPng(const std::filesystem::path& path, const DepthImage& depth,
                     double depth_scale = kMillimetreDepthScale);

/// Writes an 8-bit single-channel PNG (mask values unchanged, normally 0 or 255).
Status WriteMaskPng(const std::filesystem::path& path, const Mask& mask);
/// Reads an 8-bit single-channel PNG as a mask (values unchanged; colour input is rejected).
StatusOr<Mask> ReadMaskPng(const std::filesystem::path& path);

/// In-memory variants (for network protocols). Encode* fail only on empty images or a bad
/// quality/scale; Decode* fail on corrupt bytes.
StatusOr<std::vector<std::uint8_t>> EncodeJpeg(const ColorImage& image,
                                               int quality = kDefaultJpegQuality);
/// Decodes JPEG (or PNG) bytes with the same channel rules as ReadColorImage.
StatusOr<ColorImage> DecodeJpeg(std::span<const std::uint8_t> bytes);

/// Encodes depth as a 16-bit PNG with the rules of WriteDepthPng.
StatusOr<std::vector<std::uint8_t>> EncodePng16(const DepthImage& depth,
                                                double depth_scale = kMillimetreDepthScale);
/// Decodes 16-bit single-channel PNG bytes with the rules of ReadDepthPng.
StatusOr<DepthImage> DecodePng16(std::span<const std::uint8_t> bytes,
                                 double depth_scale = kMillimetreDepthScale);

/// Converts one depth in metres to its 16-bit stored value (the rule of WriteDepthPng).
std::uint16_t DepthToUint16(float metres, double depth_scale = kMillimetreDepthScale);

}  // namespace hybridmap
