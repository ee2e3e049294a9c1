#include "hybridmap/net/wire_frame.h"

#include <fmt/format.h>

#include "hybridmap/io/image_io.h"

namespace hybridmap::net {

namespace {

Status CheckSize(const char* what, int w, int h, const PinholeCamera& camera) {
  if (w != camera.width || h != camera.height) {
    return InvalidArgumentError(
        fmt::format("{} image is {}x{} but the session's calibration says {}x{}", what, w, h,
                    camera.width, camera.height));
  }
  return Status::Ok();
}

// The encoded image's header must give the calibration's size: nothing larger is decoded.
Status CheckHeader(const char* what, std::span<const std::uint8_t> bytes,
                   const PinholeCamera& camera) {
  StatusOr<std::pair<int, int>> size = EncodedImageSize(bytes);
  if (!size.ok()) return size.status().WithContext(std::string(what) + " image");
  if (size->first != camera.width || size->second != camera.height) {
    return InvalidArgumentError(fmt::format(
        "{} image header says {}x{} but the session's calibration says {}x{} (not decoded)", what,
        size->first, size->second, camera.width, camera.height));
  }
  return Status::Ok();
}

}  // namespace

StatusOr<Frame> DecodeWireFrame(const WireFrame& wire, const SessionCalibration& calibration) {
  Frame frame;
  frame.index = wire.index;
  frame.timestamp_s = wire.timestamp_s.value_or(0.0);
  frame.world_from_camera = wire.world_from_camera;
  frame.color_camera = calibration.color_camera;
  const PinholeCamera& cc = calibration.color_camera;
  switch (wire.color_encoding) {
    case ImageEncoding::kJpeg:
    case ImageEncoding::kPng: {
      // The size from the header, before any pixel is decoded (no decompression bombs).
      HM_RETURN_IF_ERROR(CheckHeader("colour", wire.color_bytes, cc));
      HM_ASSIGN_OR_RETURN(frame.color, DecodeJpeg(wire.color_bytes));
      break;
    }
    case ImageEncoding::kRawBgr: {
      const size_t need = static_cast<size_t>(cc.width) * cc.height * 3;
      if (wire.color_bytes.size() != need) {
        return InvalidArgumentError(
            fmt::format("raw colour image has {} bytes, expected {} for {}x{}x3",
                        wire.color_bytes.size(), need, cc.width, cc.height));
      }
      frame.color = ColorImage(cc.width, cc.height);
      for (size_t i = 0; i < frame.color.size(); ++i) {
        frame.color.data()[i] = {wire.color_bytes[3 * i + 2], wire.color_bytes[3 * i + 1],
                                 wire.color_bytes[3 * i]};
      }
      break;
    }
    default:
      return InvalidArgumentError("colour image has a depth encoding");
  }
  HM_RETURN_IF_ERROR(CheckSize("colour", frame.color.width(), frame.color.height(), cc));
  if (wire.depth_bytes.empty()) return frame;
  if (!calibration.depth_camera) {
    return InvalidArgumentError(
        "frame carries depth but the session was opened without a depth camera");
  }
  const PinholeCamera& dc = *calibration.depth_camera;
  DepthImage depth;
  switch (wire.depth_encoding) {
    case ImageEncoding::kPng: {
      HM_RETURN_IF_ERROR(CheckHeader("depth", wire.depth_bytes, dc));
      HM_ASSIGN_OR_RETURN(depth, DecodePng16(wire.depth_bytes));
      break;
    }
    case ImageEncoding::kRawU16: {
      const size_t need = static_cast<size_t>(dc.width) * dc.height * 2;
      if (wire.depth_bytes.size() != need) {
        return InvalidArgumentError(
            fmt::format("raw depth image has {} bytes, expected {} for {}x{}",
                        wire.depth_bytes.size(), need, dc.width, dc.height));
      }
      depth = DepthImage(dc.width, dc.height);
      for (size_t i = 0; i < depth.size(); ++i) {
        const std::uint16_t mm = static_cast<std::uint16_t>(wire.depth_bytes[2 * i] |
                                                            (wire.depth_bytes[2 * i + 1] << 8));
        depth.data()[i] = mm * 1e-3f;
      }
      break;
    }
    default:
      return InvalidArgumentError("depth image has a colour encoding");
  }
  HM_RETURN_IF_ERROR(CheckSize("depth", depth.width(), depth.height(), dc));
  if (CountValid(depth) == 0) return frame;  // all zero: a monocular client
  frame.depth = std::move(depth);
  frame.depth_camera = dc;
  return frame;
}

std::vector<std::uint8_t> EncodeRawBgr(const ColorImage& image) {
  std::vector<std::uint8_t> bytes(image.size() * 3);
  for (size_t i = 0; i < image.size(); ++i) {
    bytes[3 * i] = image.data()[i].b;
    bytes[3 * i + 1] = image.data()[i].g;
    bytes[3 * i + 2] = image.data()[i].r;
  }
  return bytes;
}

StatusOr<WireFrame> EncodeWireFrame(const Frame& frame, int jpeg_quality) {
  WireFrame wire;
  wire.index = frame.index;
  wire.timestamp_s = frame.timestamp_s;
  wire.world_from_camera = frame.world_from_camera;
  if (jpeg_quality == 0) {
    wire.color_encoding = ImageEncoding::kRawBgr;
    wire.color_bytes = EncodeRawBgr(frame.color);
  } else {
    wire.color_encoding = ImageEncoding::kJpeg;
    HM_ASSIGN_OR_RETURN(wire.color_bytes, EncodeJpeg(frame.color, jpeg_quality));
  }
  if (frame.depth) {
    wire.depth_encoding = ImageEncoding::kPng;
    HM_ASSIGN_OR_RETURN(wire.depth_bytes, EncodePng16(*frame.depth));
  }
  return wire;
}

}  // namespace hybridmap::net
