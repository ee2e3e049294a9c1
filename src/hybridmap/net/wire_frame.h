#pragma once
/// What both wire protocols carry: a session's calibration and frames with still-encoded
/// images. Parsing (here and in the protocol codecs) only checks structure and sizes, so it can
/// be fuzzed cheaply; DecodeWireFrame then decodes the images (JPEG/PNG) with the io codecs.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/frame.h"
#include "hybridmap/core/status.h"
#include "hybridmap/core/transform.h"

namespace hybridmap::net {

/// Limits checked before anything is allocated.
struct ProtocolLimits {
  int max_image_side_px = 8192;
  /// Largest message (payload) accepted.
  std::uint32_t max_message_bytes = 64u << 20;
  std::uint32_t max_string_bytes = 4096;
};

struct SessionCalibration {
  PinholeCamera color_camera;
  /// Absent when the client sends no depth (a monocular camera).
  std::optional<PinholeCamera> depth_camera;
};

enum class ImageEncoding : std::uint8_t {
  kJpeg = 0,    // colour
  kPng = 1,     // colour (8-bit) or depth (16-bit, millimetres)
  kRawBgr = 2,  // colour, h*w*3 bytes (the original protocol without compression)
  kRawU16 = 3,  // depth, h*w little-endian uint16 millimetres (idem)
};

struct WireFrame {
  int index = 0;
  std::optional<double> timestamp_s;
  Rigid3d world_from_camera;
  ImageEncoding color_encoding = ImageEncoding::kJpeg;
  std::vector<std::uint8_t> color_bytes;
  ImageEncoding depth_encoding = ImageEncoding::kPng;
  std::vector<std::uint8_t> depth_bytes;  // empty: no depth
};

/// Checks that a pose matrix is finite and rigid (a float32 pose from a client may be off by
/// 1e-3).
inline StatusOr<Rigid3d> ValidatePose(const Eigen::Matrix4d& world_from_camera) {
  StatusOr<Rigid3d> pose = Rigid3d::FromMatrix(world_from_camera, 2e-3);
  if (!pose.ok()) return pose.status().WithContext("frame pose (world_from_camera)");
  return pose;
}

/// Decodes the images and checks their sizes against the calibration. An all-zero depth image
/// (what monocular clients of the original system send) becomes "no depth".
StatusOr<Frame> DecodeWireFrame(const WireFrame& wire, const SessionCalibration& calibration);

/// Encodes a frame's images (JPEG colour of `jpeg_quality`, or raw BGR when it is 0: lossless;
/// 16-bit PNG depth) into a WireFrame.
StatusOr<WireFrame> EncodeWireFrame(const Frame& frame, int jpeg_quality = 90);

/// The bytes of ImageEncoding::kRawBgr for `image`.
std::vector<std::uint8_t> EncodeRawBgr(const ColorImage& image);

}  // namespace hybridmap::net
