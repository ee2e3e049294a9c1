#include "hybridmap/depth/keyframes.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <opencv2/imgproc.hpp>

namespace hybridmap {

GreyImage ToGrey(const ColorImage& color, int width, int height) {
  GreyImage full(color.width(), color.height());
  for (size_t i = 0; i < color.size(); ++i) {
    const Rgb8 c = color.data()[i];
    full.data()[i] = 0.299f * c.r + 0.587f * c.g + 0.114f * c.b;
  }
  if (width == color.width() && height == color.height()) return full;
  GreyImage out(width, height);
  const cv::Mat src(full.height(), full.width(), CV_32FC1, full.data());
  cv::Mat dst(height, width, CV_32FC1, out.data());
  cv::resize(src, dst, dst.size(), 0, 0, cv::INTER_AREA);
  return out;
}

Status KeyframeOptions::Validate() const {
  if (!(new_keyframe_translation_m >= 0) || !(new_keyframe_angle_deg >= 0)) {
    return InvalidArgumentError(fmt::format(
        "keyframes.new_keyframe_translation_m = {} and new_keyframe_angle_deg = {} must be >= 0",
        new_keyframe_translation_m, new_keyframe_angle_deg));
  }
  if (!(score_sigma_t_m > 0)) {
    return InvalidArgumentError(
        fmt::format("keyframes.score_sigma_t_m = {} must be > 0", score_sigma_t_m));
  }
  if (!(score_tau_t_m >= 0) || !(score_tau_theta_deg > 0)) {
    return InvalidArgumentError(
        fmt::format("keyframes.score_tau_t_m = {} must be >= 0 and score_tau_theta_deg = {} > 0",
                    score_tau_t_m, score_tau_theta_deg));
  }
  if (angle != "look" && angle != "rotation") {
    return InvalidArgumentError("keyframes.angle = '" + angle + "' must be look or rotation");
  }
  if (max_keyframes < 1) {
    return InvalidArgumentError(
        fmt::format("keyframes.max_keyframes = {} must be >= 1", max_keyframes));
  }
  return Status::Ok();
}

PoseDistance ComputePoseDistance(const Rigid3d& a, const Rigid3d& b, const KeyframeOptions& o) {
  PoseDistance d;
  d.translation_m = TranslationBetweenM(a, b);
  double rad;
  if (o.angle == "look") {
    const Eigen::Vector3d za = a.RotationMatrix().col(2), zb = b.RotationMatrix().col(2);
    rad = std::acos(std::clamp(za.dot(zb), -1.0, 1.0));
  } else {
    rad = RotationAngleBetweenRad(a, b);
  }
  d.angle_deg = rad * 180.0 / M_PI;
  return d;
}

double KeyframeScore(const PoseDistance& d, const KeyframeOptions& o) {
  if (d.translation_m < o.score_tau_t_m || d.angle_deg > o.score_tau_theta_deg) return 0.0;
  const double x = (d.translation_m - o.score_delta_t_m) / o.score_sigma_t_m;
  return std::exp(-x * x);
}

std::vector<int> KeyframeStore::SelectBest(const Rigid3d& world_from_camera, int k) const {
  std::vector<std::pair<double, int>> scored;
  for (int i = 0; i < static_cast<int>(keyframes_.size()); ++i) {
    const double s = KeyframeScore(
        ComputePoseDistance(world_from_camera, keyframes_[i].world_from_camera, options_),
        options_);
    if (s > 0) scored.emplace_back(s, i);
  }
  // Best score first; equal scores: the newer keyframe first.
  std::sort(scored.begin(), scored.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second > b.second;
  });
  std::vector<int> out;
  for (int i = 0; i < std::min<int>(k, scored.size()); ++i) out.push_back(scored[i].second);
  return out;
}

bool KeyframeStore::IsNewKeyframe(const Rigid3d& world_from_camera) const {
  if (keyframes_.empty()) return true;
  // The closest keyframe is the one with the smallest translation; its own angle decides.
  PoseDistance closest{std::numeric_limits<double>::infinity(), 0.0};
  for (const Keyframe& kf : keyframes_) {
    const PoseDistance d = ComputePoseDistance(world_from_camera, kf.world_from_camera, options_);
    if (d.translation_m < closest.translation_m) closest = d;
  }
  return closest.translation_m > options_.new_keyframe_translation_m ||
         closest.angle_deg > options_.new_keyframe_angle_deg;
}

bool KeyframeStore::MaybeAdd(int frame_index, const Rigid3d& world_from_camera,
                             const PinholeCamera& camera, GreyImage&& grey) {
  if (!IsNewKeyframe(world_from_camera)) return false;
  if (static_cast<int>(keyframes_.size()) >= options_.max_keyframes) {
    size_t worst = 0;
    double worst_t = -1;
    for (size_t i = 0; i < keyframes_.size(); ++i) {
      const double t = TranslationBetweenM(world_from_camera, keyframes_[i].world_from_camera);
      if (t > worst_t) {  // strict: the oldest wins ties
        worst_t = t;
        worst = i;
      }
    }
    keyframes_.erase(keyframes_.begin() + static_cast<long>(worst));
  }
  keyframes_.push_back(Keyframe{frame_index, world_from_camera, camera, std::move(grey)});
  return true;
}

}  // namespace hybridmap
