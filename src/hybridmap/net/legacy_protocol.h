#pragma once
/// The original system's mapping protocol (smg-comms, port 7851), byte-compatible: raw TCP with
/// no framing; the conversation fixes the layout. Client: a 64-byte calibration message, then
/// for each frame a 32-byte header and the frame message; the server answers each with a 4-byte
/// ack (int32 0). All little-endian. Layouts (sizes in bytes):
///   calibration (64): int32 shapes (h0, w0, ch0, h1, w1, ch1) | float32 (fx0, fy0, cx0, cy0,
///                     fx1, fy1, cx1, cy1) | int32 element sizes (1, 2)
///   frame header (32): int32 stored byte sizes of image 0 and 1 | int32 shapes (h, w, ch) x 2
///   frame: int32 index | float64 timestamp (-1 = none) | 2 x 16 float32 row-major
///          camera-to-world poses | image 0 bytes | image 1 bytes
/// Image 0 is BGR colour (JPEG quality 90 when compressed), image 1 uint16 millimetre depth
/// (16-bit PNG when compressed; all zero from monocular clients). Nothing on the wire says
/// whether frames are compressed: the server is told (`compressed`).
/// Every decoder checks sizes against the limits and the calibration before allocating.

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "hybridmap/net/wire_frame.h"

namespace hybridmap::net::legacy {

inline constexpr int kDefaultPort = 7851;
inline constexpr size_t kCalibrationBytes = 64;
inline constexpr size_t kFrameHeaderBytes = 32;
inline constexpr size_t kAckBytes = 4;
inline constexpr size_t kFrameFixedBytes = 4 + 8 + 2 * 64;

struct FrameHeader {
  std::array<std::int32_t, 2> image_bytes{};
  std::array<std::int32_t, 6> shapes{};  // (h, w, ch) of colour, then depth
  /// Length of the frame message that follows.
  size_t FrameBytes() const {
    return kFrameFixedBytes + static_cast<size_t>(image_bytes[0]) +
           static_cast<size_t>(image_bytes[1]);
  }
};

StatusOr<SessionCalibration> DecodeCalibration(std::span<const std::uint8_t> bytes,
                                               const ProtocolLimits& limits);
/// The original clients send the colour camera in both slots when they have no depth camera;
/// pass no depth camera to do the same.
std::vector<std::uint8_t> EncodeCalibration(const SessionCalibration& calibration);

/// Checks the header against the calibration (shapes) and the limits (sizes).
StatusOr<FrameHeader> DecodeFrameHeader(std::span<const std::uint8_t> bytes,
                                        const SessionCalibration& calibration, bool compressed,
                                        const ProtocolLimits& limits);

/// Parses a frame message of header.FrameBytes() bytes.
StatusOr<WireFrame> DecodeFrame(std::span<const std::uint8_t> bytes, const FrameHeader& header,
                                bool compressed);

/// Header (into `header`) and frame message for an encoded frame. A frame without depth gets a
/// zero-length depth image, which this server reads as "no depth"; an original server needs a
/// real (all-zero) depth PNG instead.
StatusOr<std::vector<std::uint8_t>> EncodeFrame(const WireFrame& wire,
                                                const SessionCalibration& calibration,
                                                std::vector<std::uint8_t>* header);

std::array<std::uint8_t, kAckBytes> EncodeAck();
Status DecodeAck(std::span<const std::uint8_t> bytes);

}  // namespace hybridmap::net::legacy
