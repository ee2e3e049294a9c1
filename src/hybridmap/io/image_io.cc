#include "hybridmap/io/image_io.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <system_error>

#include "hybridmap/io/file_io.h"
#include "hybridmap/io/text_util.h"

namespace hybridmap {
namespace {

using io_internal::Quoted;

Status CheckReadable(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    return NotFoundError("image file " + Quoted(path) + " does not exist");
  }
  if (std::filesystem::is_directory(path, ec)) {
    return InvalidArgumentError(Quoted(path) + " is a directory, expected an image file");
  }
  return Status::Ok();
}

std::string MatTypeName(const cv::Mat& m) {
  std::string depth;
  switch (m.depth()) {
    case CV_8U:
      depth = "8-bit unsigned";
      break;
    case CV_8S:
      depth = "8-bit signed";
      break;
    case CV_16U:
      depth = "16-bit unsigned";
      break;
    case CV_16S:
      depth = "16-bit signed";
      break;
    case CV_32S:
      depth = "32-bit integer";
      break;
    case CV_32F:
      depth = "32-bit float";
      break;
    case CV_64F:
      depth = "64-bit float";
      break;
    default:
      depth = "unknown-depth";
      break;
  }
  return depth + ", " + std::to_string(m.channels()) + " channel(s)";
}

// `what` names the source in errors ("'x.png'" or "JPEG bytes").
StatusOr<ColorImage> ColorFromMat(const cv::Mat& mat, const std::string& what) {
  if (mat.depth() != CV_8U) {
    return InvalidArgumentError(what + " has " + MatTypeName(mat) +
                                ", expected 8-bit samples for a colour image");
  }
  cv::Mat rgb;
  switch (mat.channels()) {
    case 1:
      cv::cvtColor(mat, rgb, cv::COLOR_GRAY2RGB);
      break;
    case 3:
      cv::cvtColor(mat, rgb, cv::COLOR_BGR2RGB);
      break;
    case 4:
      cv::cvtColor(mat, rgb, cv::COLOR_BGRA2RGB);
      break;
    default:
      return InvalidArgumentError(what + " has " + std::to_string(mat.channels()) +
                                  " channels, expected 1, 3 or 4");
  }
  ColorImage image(rgb.cols, rgb.rows);
  for (int y = 0; y < rgb.rows; ++y) {
    const std::uint8_t* src = rgb.ptr<std::uint8_t>(y);
    Rgb8* dst = image.Row(y);
    for (int x = 0; x < rgb.cols; ++x) {
      dst[x] = Rgb8{src[3 * x], src[3 * x + 1], src[3 * x + 2]};
    }
  }
  return image;
}

cv::Mat BgrFromColor(const ColorImage& image) {
  cv::Mat bgr(image.height(), image.width(), CV_8UC3);
  for (int y = 0; y < image.height(); ++y) {
    const Rgb8* src = image.Row(y);
    std::uint8_t* dst = bgr.ptr<std::uint8_t>(y);
    for (int x = 0; x < image.width(); ++x) {
      dst[3 * x] = src[x].b;
      dst[3 * x + 1] = src[x].g;
      dst[3 * x + 2] = src[x].r;
    }
  }
  return bgr;
}

Status CheckDepthScale(double depth_scale) {
  if (!(depth_scale > 0) || !std::isfinite(depth_scale)) {
    return InvalidArgumentError("depth_scale must be positive and finite, got " +
                                std::to_string(depth_scale));
  }
  return Status::Ok();
}

StatusOr<DepthImage> DepthFromMat(const cv::Mat& mat, double depth_scale, const std::string& what) {
  if (mat.depth() != CV_16U || mat.channels() != 1) {
    return InvalidArgumentError(what + " has " + MatTypeName(mat) +
                                ", expected a 16-bit unsigned single-channel depth PNG");
  }
  DepthImage depth(mat.cols, mat.rows);
  for (int y = 0; y < mat.rows; ++y) {
    const std::uint16_t* src = mat.ptr<std::uint16_t>(y);
    float* dst = depth.Row(y);
    for (int x = 0; x < mat.cols; ++x) dst[x] = static_cast<float>(src[x] / depth_scale);
  }
  return depth;
}

cv::Mat Mat16FromDepth(const DepthImage& depth, double depth_scale) {
  cv::Mat mat(depth.height(), depth.width(), CV_16UC1);
  for (int y = 0; y < depth.height(); ++y) {
    const float* src = depth.Row(y);
    std::uint16_t* dst = mat.ptr<std::uint16_t>(y);
    for (int x = 0; x < depth.width(); ++x) dst[x] = DepthToUint16(src[x], depth_scale);
  }
  return mat;
}

Status WriteMat(const std::filesystem::path& path, const cv::Mat& mat,
                const std::vector<int>& params) {
  if (mat.empty()) return InvalidArgumentError("cannot write an empty image to " + Quoted(path));
  // Encoded in memory and written with the project's checked writer: cv::imwrite does not
  // report a disk that fills up halfway.
  std::vector<std::uint8_t> encoded;
  try {
    if (!cv::imencode(path.extension().string(), mat, encoded, params)) {
      return IoError("cannot encode image " + Quoted(path) + " (is the extension supported?)");
    }
  } catch (const cv::Exception& e) {
    return IoError("cannot write image " + Quoted(path) + ": " + e.what());
  }
  return WriteFileBytes(
      path, std::string_view(reinterpret_cast<const char*>(encoded.data()), encoded.size()));
}

StatusOr<cv::Mat> ReadMat(const std::filesystem::path& path) {
  HM_RETURN_IF_ERROR(CheckReadable(path));
  cv::Mat mat;
  try {
    mat = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return DataLossError("cannot decode image " + Quoted(path) + ": " + e.what());
  }
  if (mat.empty()) {
    return DataLossError("cannot decode image " + Quoted(path) +
                         " (corrupt, truncated or not an image)");
  }
  return mat;
}

StatusOr<cv::Mat> DecodeMat(std::span<const std::uint8_t> bytes, const std::string& what) {
  if (bytes.empty()) return DataLossError("cannot decode " + what + ": no bytes");
  // The decode's memory budget: what the header claims, before the decoder allocates it.
  if (StatusOr<std::pair<int, int>> size = EncodedImageSize(bytes); size.ok()) {
    const std::uint64_t pixels = static_cast<std::uint64_t>(size->first) * size->second;
    if (pixels > kMaxDecodedPixels) {
      return InvalidArgumentError(fmt::format(
          "cannot decode {}: its header says {}x{}, above the decode budget of {} pixels", what,
          size->first, size->second, kMaxDecodedPixels));
    }
  }
  cv::Mat mat;
  try {
    const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1,
                         const_cast<std::uint8_t*>(bytes.data()));
    mat = cv::imdecode(buffer, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return DataLossError("cannot decode " + what + ": " + e.what());
  }
  if (mat.empty()) {
    return DataLossError("cannot decode " + what + " (" + std::to_string(bytes.size()) +
                         " bytes): corrupt or truncated");
  }
  return mat;
}

StatusOr<std::vector<std::uint8_t>> EncodeMat(const cv::Mat& mat, const std::string& ext,
                                              const std::vector<int>& params) {
  if (mat.empty()) return InvalidArgumentError("cannot encode an empty image as " + ext);
  std::vector<std::uint8_t> bytes;
  try {
    if (!cv::imencode(ext, mat, bytes, params)) {
      return InternalError("OpenCV failed to encode an image as " + ext);
    }
  } catch (const cv::Exception& e) {
    return InternalError("OpenCV failed to encode an image as " + ext + ": " + e.what());
  }
  return bytes;
}

Status CheckQuality(int quality) {
  if (quality < 0 || quality > 100) {
    return InvalidArgumentError("JPEG quality must be in [0, 100], got " + std::to_string(quality));
  }
  return Status::Ok();
}

}  // namespace

std::uint16_t DepthToUint16(float metres, double depth_scale) {
  if (!(metres > 0.0f) || !std::isfinite(metres)) return 0;
  const double v = std::round(static_cast<double>(metres) * depth_scale);
  if (v >= 65535.0) return 65535;
  return static_cast<std::uint16_t>(v);
}

StatusOr<ColorImage> ReadColorImage(const std::filesystem::path& path) {
  HM_ASSIGN_OR_RETURN(const cv::Mat mat, ReadMat(path));
  return ColorFromMat(mat, "image " + Quoted(path));
}

Status WriteColorPng(const std::filesystem::path& path, const ColorImage& image) {
  return WriteMat(path, BgrFromColor(image), {});
}

Status WriteColorJpeg(const std::filesystem::path& path, const ColorImage& image, int quality) {
  HM_RETURN_IF_ERROR(CheckQuality(quality));
  return WriteMat(path, BgrFromColor(image), {cv::IMWRITE_JPEG_QUALITY, quality});
}

StatusOr<DepthImage> ReadDepthPng(const std::filesystem::path& path, double depth_scale) {
  HM_RETURN_IF_ERROR(CheckDepthScale(depth_scale));
  HM_ASSIGN_OR_RETURN(const cv::Mat mat, ReadMat(path));
  return DepthFromMat(mat, depth_scale, "depth image " + Quoted(path));
}

Status WriteDepthPng(const std::filesystem::path& path, const DepthImage& depth,
                     double depth_scale) {
  HM_RETURN_IF_ERROR(CheckDepthScale(depth_scale));
  return WriteMat(path, Mat16FromDepth(depth, depth_scale), {});
}

Status WriteMaskPng(const std::filesystem::path& path, const Mask& mask) {
  cv::Mat mat(mask.height(), mask.width(), CV_8UC1);
  for (int y = 0; y < mask.height(); ++y) {
    std::copy(mask.Row(y), mask.Row(y) + mask.width(), mat.ptr<std::uint8_t>(y));
  }
  return WriteMat(path, mat, {});
}

StatusOr<Mask> ReadMaskPng(const std::filesystem::path& path) {
  HM_ASSIGN_OR_RETURN(const cv::Mat mat, ReadMat(path));
  if (mat.depth() != CV_8U || mat.channels() != 1) {
    return InvalidArgumentError("mask image " + Quoted(path) + " has " + MatTypeName(mat) +
                                ", expected 8-bit single-channel");
  }
  Mask mask(mat.cols, mat.rows);
  for (int y = 0; y < mat.rows; ++y) {
    const std::uint8_t* src = mat.ptr<std::uint8_t>(y);
    std::copy(src, src + mat.cols, mask.Row(y));
  }
  return mask;
}

StatusOr<std::vector<std::uint8_t>> EncodeJpeg(const ColorImage& image, int quality) {
  HM_RETURN_IF_ERROR(CheckQuality(quality));
  return EncodeMat(BgrFromColor(image), ".jpg", {cv::IMWRITE_JPEG_QUALITY, quality});
}

StatusOr<ColorImage> DecodeJpeg(std::span<const std::uint8_t> bytes) {
  HM_ASSIGN_OR_RETURN(const cv::Mat mat, DecodeMat(bytes, "colour image bytes"));
  return ColorFromMat(mat, "decoded colour image");
}

StatusOr<std::vector<std::uint8_t>> EncodePng16(const DepthImage& depth, double depth_scale) {
  HM_RETURN_IF_ERROR(CheckDepthScale(depth_scale));
  return EncodeMat(Mat16FromDepth(depth, depth_scale), ".png", {});
}

StatusOr<DepthImage> DecodePng16(std::span<const std::uint8_t> bytes, double depth_scale) {
  HM_RETURN_IF_ERROR(CheckDepthScale(depth_scale));
  HM_ASSIGN_OR_RETURN(const cv::Mat mat, DecodeMat(bytes, "depth PNG bytes"));
  return DepthFromMat(mat, depth_scale, "decoded depth image");
}

}  // namespace hybridmap
