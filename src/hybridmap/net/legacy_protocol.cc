#include "hybridmap/net/legacy_protocol.h"

#include <fmt/format.h>

#include <cmath>

#include "hybridmap/net/byte_io.h"

namespace hybridmap::net::legacy {

namespace {

Status CheckShape(const char* what, int h, int w, int ch, int expected_ch,
                  const ProtocolLimits& limits) {
  if (h <= 0 || w <= 0 || h > limits.max_image_side_px || w > limits.max_image_side_px) {
    return InvalidArgumentError(fmt::format("{} image shape {}x{} is outside 1..{} pixels", what, w,
                                            h, limits.max_image_side_px));
  }
  if (ch != expected_ch) {
    return InvalidArgumentError(
        fmt::format("{} image has {} channels, expected {}", what, ch, expected_ch));
  }
  return Status::Ok();
}

}  // namespace

StatusOr<SessionCalibration> DecodeCalibration(std::span<const std::uint8_t> bytes,
                                               const ProtocolLimits& limits) {
  if (bytes.size() != kCalibrationBytes) {
    return InvalidArgumentError(fmt::format("calibration message has {} bytes, expected {}",
                                            bytes.size(), kCalibrationBytes));
  }
  ByteReader r(bytes);
  std::array<std::int32_t, 6> shapes{};
  std::array<float, 8> k{};
  std::array<std::int32_t, 2> element_bytes{};
  for (auto& v : shapes) HM_RETURN_IF_ERROR(r.Get("calibration image shape", &v));
  for (auto& v : k) HM_RETURN_IF_ERROR(r.Get("calibration intrinsics", &v));
  for (auto& v : element_bytes) HM_RETURN_IF_ERROR(r.Get("calibration element size", &v));
  HM_RETURN_IF_ERROR(CheckShape("calibration colour", shapes[0], shapes[1], shapes[2], 3, limits));
  HM_RETURN_IF_ERROR(CheckShape("calibration depth", shapes[3], shapes[4], shapes[5], 1, limits));
  if (element_bytes[0] != 1 || element_bytes[1] != 2) {
    return InvalidArgumentError(
        fmt::format("calibration element sizes ({}, {}) must be (1, 2): uint8 colour, uint16 depth",
                    element_bytes[0], element_bytes[1]));
  }
  SessionCalibration c;
  c.color_camera = {shapes[1], shapes[0], k[0], k[1], k[2], k[3]};
  PinholeCamera depth{shapes[4], shapes[3], k[4], k[5], k[6], k[7]};
  HM_RETURN_IF_ERROR(c.color_camera.Validate().WithContext("calibration colour camera"));
  HM_RETURN_IF_ERROR(depth.Validate().WithContext("calibration depth camera"));
  c.depth_camera = depth;
  return c;
}

std::vector<std::uint8_t> EncodeCalibration(const SessionCalibration& c) {
  const PinholeCamera& cc = c.color_camera;
  const PinholeCamera& dc = c.depth_camera.value_or(cc);
  std::vector<std::uint8_t> out;
  ByteWriter w(&out);
  for (std::int32_t v : {cc.height, cc.width, 3, dc.height, dc.width, 1}) w.Put(v);
  for (double v : {cc.fx, cc.fy, cc.cx, cc.cy, dc.fx, dc.fy, dc.cx, dc.cy})
    w.Put(static_cast<float>(v));
  w.Put<std::int32_t>(1);
  w.Put<std::int32_t>(2);
  return out;
}

StatusOr<FrameHeader> DecodeFrameHeader(std::span<const std::uint8_t> bytes,
                                        const SessionCalibration& calibration, bool compressed,
                                        const ProtocolLimits& limits) {
  if (bytes.size() != kFrameHeaderBytes) {
    return InvalidArgumentError(
        fmt::format("frame header has {} bytes, expected {}", bytes.size(), kFrameHeaderBytes));
  }
  ByteReader r(bytes);
  FrameHeader h;
  for (auto& v : h.image_bytes) HM_RETURN_IF_ERROR(r.Get("frame header image size", &v));
  for (auto& v : h.shapes) HM_RETURN_IF_ERROR(r.Get("frame header image shape", &v));
  const PinholeCamera& cc = calibration.color_camera;
  const PinholeCamera& dc = calibration.depth_camera.value_or(cc);
  if (h.shapes[0] != cc.height || h.shapes[1] != cc.width || h.shapes[2] != 3 ||
      h.shapes[3] != dc.height || h.shapes[4] != dc.width || h.shapes[5] != 1) {
    return InvalidArgumentError(fmt::format(
        "frame header shapes ({}x{}x{}, {}x{}x{}) differ from the calibration ({}x{}x3, {}x{}x1)",
        h.shapes[0], h.shapes[1], h.shapes[2], h.shapes[3], h.shapes[4], h.shapes[5], cc.height,
        cc.width, dc.height, dc.width));
  }
  const std::int64_t raw[2] = {static_cast<std::int64_t>(cc.width) * cc.height * 3,
                               static_cast<std::int64_t>(dc.width) * dc.height * 2};
  for (int i = 0; i < 2; ++i) {
    const std::int64_t n = h.image_bytes[i];
    const char* what = i == 0 ? "colour" : "depth";
    if (n < 0)
      return InvalidArgumentError(
          fmt::format("frame header {} image size {} is negative", what, n));
    if (!compressed && n != raw[i] && !(i == 1 && n == 0)) {
      return InvalidArgumentError(fmt::format(
          "frame header {} image size {} differs from the uncompressed size {}", what, n, raw[i]));
    }
    // A compressed image is never much larger than the raw one.
    if (n > raw[i] + 65536 || n > static_cast<std::int64_t>(limits.max_message_bytes)) {
      return InvalidArgumentError(
          fmt::format("frame header {} image size {} bytes exceeds the limit", what, n));
    }
  }
  if (h.image_bytes[0] == 0) return InvalidArgumentError("frame header colour image size is 0");
  // The whole frame message, as every native message, within the message limit.
  if (h.FrameBytes() > limits.max_message_bytes) {
    return InvalidArgumentError(fmt::format(
        "frame header announces a frame of {} bytes, above the message limit of {} bytes",
        h.FrameBytes(), limits.max_message_bytes));
  }
  return h;
}

StatusOr<WireFrame> DecodeFrame(std::span<const std::uint8_t> bytes, const FrameHeader& header,
                                bool compressed) {
  if (bytes.size() != header.FrameBytes()) {
    return InvalidArgumentError(fmt::format("frame message has {} bytes, the header announced {}",
                                            bytes.size(), header.FrameBytes()));
  }
  ByteReader r(bytes);
  WireFrame f;
  std::int32_t index = 0;
  double timestamp = 0;
  HM_RETURN_IF_ERROR(r.Get("frame index", &index));
  HM_RETURN_IF_ERROR(r.Get("frame timestamp", &timestamp));
  if (!std::isfinite(timestamp)) return InvalidArgumentError("frame timestamp is not finite");
  f.index = index;
  if (timestamp != -1.0) f.timestamp_s = timestamp;
  Eigen::Matrix4d poses[2];
  for (auto& m : poses) {
    for (int row = 0; row < 4; ++row) {
      for (int col = 0; col < 4; ++col) {
        float v = 0;
        HM_RETURN_IF_ERROR(r.Get("frame pose", &v));
        m(row, col) = v;
      }
    }
  }
  HM_ASSIGN_OR_RETURN(f.world_from_camera, ValidatePose(poses[0]));
  std::span<const std::uint8_t> color, depth;
  HM_RETURN_IF_ERROR(
      r.GetBytes("colour image", static_cast<size_t>(header.image_bytes[0]), &color));
  HM_RETURN_IF_ERROR(r.GetBytes("depth image", static_cast<size_t>(header.image_bytes[1]), &depth));
  f.color_encoding = compressed ? ImageEncoding::kJpeg : ImageEncoding::kRawBgr;
  f.color_bytes.assign(color.begin(), color.end());
  f.depth_encoding = compressed ? ImageEncoding::kPng : ImageEncoding::kRawU16;
  f.depth_bytes.assign(depth.begin(), depth.end());
  return f;
}

StatusOr<std::vector<std::uint8_t>> EncodeFrame(const WireFrame& wire,
                                                const SessionCalibration& calibration,
                                                std::vector<std::uint8_t>* header) {
  if (wire.color_encoding != ImageEncoding::kJpeg && wire.color_encoding != ImageEncoding::kPng) {
    return InvalidArgumentError("the original protocol carries compressed colour only");
  }
  const PinholeCamera& cc = calibration.color_camera;
  const PinholeCamera& dc = calibration.depth_camera.value_or(cc);
  header->clear();
  ByteWriter hw(header);
  hw.Put(static_cast<std::int32_t>(wire.color_bytes.size()));
  hw.Put(static_cast<std::int32_t>(wire.depth_bytes.size()));
  for (std::int32_t v : {cc.height, cc.width, 3, dc.height, dc.width, 1}) hw.Put(v);
  std::vector<std::uint8_t> out;
  out.reserve(kFrameFixedBytes + wire.color_bytes.size() + wire.depth_bytes.size());
  ByteWriter w(&out);
  w.Put(static_cast<std::int32_t>(wire.index));
  w.Put(wire.timestamp_s.value_or(-1.0));
  const Eigen::Matrix4d m = wire.world_from_camera.Matrix();
  for (int copy = 0; copy < 2; ++copy) {
    for (int row = 0; row < 4; ++row) {
      for (int col = 0; col < 4; ++col) w.Put(static_cast<float>(m(row, col)));
    }
  }
  w.PutBytes(wire.color_bytes);
  w.PutBytes(wire.depth_bytes);
  return out;
}

std::array<std::uint8_t, kAckBytes> EncodeAck() { return {0, 0, 0, 0}; }

Status DecodeAck(std::span<const std::uint8_t> bytes) {
  if (bytes.size() != kAckBytes)
    return InvalidArgumentError(fmt::format("ack has {} bytes, expected 4", bytes.size()));
  if (bytes[0] != 0 || bytes[1] != 0 || bytes[2] != 0 || bytes[3] != 0) {
    return InvalidArgumentError("ack value is not 0");
  }
  return Status::Ok();
}

}  // namespace hybridmap::net::legacy
