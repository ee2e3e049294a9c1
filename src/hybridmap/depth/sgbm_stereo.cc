#include "hybridmap/depth/sgbm_stereo.h"

#include <fmt/format.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

namespace hybridmap {

Status SgbmOptions::Validate() const {
  if (!(min_depth_m > 0) || !(max_depth_m > min_depth_m)) {
    return InvalidArgumentError(fmt::format(
        "sgbm depth range [{}, {}] m must satisfy 0 < min < max", min_depth_m, max_depth_m));
  }
  if (block_size_px < 1 || block_size_px % 2 == 0 || block_size_px > 21) {
    return InvalidArgumentError(
        fmt::format("sgbm.block_size_px = {} must be odd and in [1, 21]", block_size_px));
  }
  if (uniqueness_ratio < 0 || uniqueness_ratio > 100) {
    return InvalidArgumentError(
        fmt::format("sgbm.uniqueness_ratio = {} must be in [0, 100]", uniqueness_ratio));
  }
  if (!(max_baseline_angle_deg > 0 && max_baseline_angle_deg < 90)) {
    return InvalidArgumentError(
        fmt::format("sgbm.max_baseline_angle_deg = {} must be in (0, 90)", max_baseline_angle_deg));
  }
  if (max_disparities < 16) {
    return InvalidArgumentError(
        fmt::format("sgbm.max_disparities = {} must be >= 16", max_disparities));
  }
  return Status::Ok();
}

StatusOr<std::optional<DepthImage>> SgbmStereo::Compute(const StereoView& reference,
                                                        const StereoView& source) {
  if (reference.grey == nullptr || source.grey == nullptr || reference.grey->empty()) {
    return InvalidArgumentError("sgbm: empty image");
  }
  const int w = reference.grey->width(), h = reference.grey->height();
  const Rigid3d source_from_ref = source.world_from_camera.Inverse() * reference.world_from_camera;
  // The baseline in the reference frame: the source camera's centre.
  const Eigen::Vector3d baseline =
      reference.world_from_camera.Inverse() * source.world_from_camera.translation();
  const double b = baseline.norm();
  if (b < 1e-4) return std::optional<DepthImage>();
  const double angle_deg = std::asin(std::min(1.0, std::abs(baseline.z()) / b)) * 180.0 / M_PI;
  if (angle_deg > options_.max_baseline_angle_deg) return std::optional<DepthImage>();
  try {
    cv::Mat k1, k2, r, t;
    cv::eigen2cv(reference.camera.K(), k1);
    cv::eigen2cv(source.camera.K(), k2);
    cv::eigen2cv(source_from_ref.RotationMatrix(), r);
    cv::eigen2cv(Eigen::Vector3d(source_from_ref.translation()), t);
    cv::Mat r1, r2, p1, p2, q;
    const cv::Size size(w, h);
    cv::stereoRectify(k1, cv::noArray(), k2, cv::noArray(), size, r, t, r1, r2, p1, p2, q,
                      cv::CALIB_ZERO_DISPARITY, 0.0, size);
    const bool vertical = std::abs(p2.at<double>(1, 3)) > std::abs(p2.at<double>(0, 3));
    const double f = p1.at<double>(0, 0);
    const double shift = vertical ? p2.at<double>(1, 3) : p2.at<double>(0, 3);  // -f * B (signed)
    const double fb = std::abs(shift);
    const int min_disp = static_cast<int>(std::floor(fb / options_.max_depth_m));
    int num_disp = static_cast<int>(std::ceil(fb / options_.min_depth_m)) - min_disp;
    num_disp = (num_disp + 15) / 16 * 16;
    if (num_disp > options_.max_disparities || f <= 0) return std::optional<DepthImage>();

    cv::Mat ref8, src8;
    cv::Mat(h, w, CV_32FC1, const_cast<float*>(reference.grey->data())).convertTo(ref8, CV_8U);
    cv::Mat(h, w, CV_32FC1, const_cast<float*>(source.grey->data())).convertTo(src8, CV_8U);
    cv::Mat map1x, map1y, map2x, map2y, ref_rect, src_rect;
    cv::initUndistortRectifyMap(k1, cv::noArray(), r1, p1, size, CV_32FC1, map1x, map1y);
    cv::initUndistortRectifyMap(k2, cv::noArray(), r2, p2, size, CV_32FC1, map2x, map2y);
    cv::remap(ref8, ref_rect, map1x, map1y, cv::INTER_LINEAR);
    cv::remap(src8, src_rect, map2x, map2y, cv::INTER_LINEAR);
    // Make the reference the left image of a horizontal pair: transpose a vertical pair, and
    // mirror when the source lies on the reference's left (shift > 0).
    if (vertical) {
      cv::transpose(ref_rect, ref_rect);
      cv::transpose(src_rect, src_rect);
    }
    const bool mirror = shift > 0;
    if (mirror) {
      cv::flip(ref_rect, ref_rect, 1);
      cv::flip(src_rect, src_rect, 1);
    }
    const int bs = options_.block_size_px;
    cv::Ptr<cv::StereoSGBM> sgbm =
        cv::StereoSGBM::create(min_disp, num_disp, bs, 8 * bs * bs, 32 * bs * bs, 1, 0,
                               options_.uniqueness_ratio, 100, 2, cv::StereoSGBM::MODE_SGBM);
    cv::Mat disp16;
    sgbm->compute(ref_rect, src_rect, disp16);
    if (mirror) cv::flip(disp16, disp16, 1);
    if (vertical) cv::transpose(disp16, disp16);

    // Pull: for each original reference pixel, its rectified pixel, disparity and depth.
    Eigen::Matrix3d r1e, p1k;
    cv::cv2eigen(r1, r1e);
    cv::cv2eigen(p1(cv::Rect(0, 0, 3, 3)), p1k);
    const Eigen::Matrix3d k_inv = reference.camera.K().inverse();
    DepthImage depth(w, h);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const Eigen::Vector3d ray_rect = r1e * (k_inv * Eigen::Vector3d(x, y, 1.0));
        if (ray_rect.z() <= 0) continue;
        const Eigen::Vector3d pix = p1k * ray_rect;
        const int u = static_cast<int>(std::lround(pix.x() / pix.z()));
        const int v = static_cast<int>(std::lround(pix.y() / pix.z()));
        if (u < 0 || v < 0 || u >= disp16.cols || v >= disp16.rows) continue;
        const int d16 = disp16.at<std::int16_t>(v, u);
        if (d16 <= min_disp * 16) continue;
        const double z_rect = fb / (d16 / 16.0);
        const Eigen::Vector3d p_ref = r1e.transpose() * (ray_rect * (z_rect / ray_rect.z()));
        if (p_ref.z() > 0) depth(x, y) = static_cast<float>(p_ref.z());
      }
    }
    return std::optional<DepthImage>(std::move(depth));
  } catch (const cv::Exception& e) {
    return InternalError(std::string("sgbm: OpenCV failed: ") + e.what());
  }
}

}  // namespace hybridmap
