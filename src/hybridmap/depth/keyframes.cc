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
                             const PinholeCamera& camera, GreyImage&& grey, DepthImage&& depth) {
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
  keyframes_.push_back(
      Keyframe{frame_index, world_from_camera, camera, std::move(grey), std::move(depth)});
  return true;
}

size_t FilterByKeyframeDepths(const PinholeCamera& camera, const Rigid3d& world_from_camera,
                              const std::vector<const Keyframe*>& keyframes,
                              double max_relative_difference, int min_consistent,
                              bool keep_unchecked, DepthImage* depth, Image<float>* confidence) {
  struct View {
    Eigen::Matrix3d rotation;  // keyframe_from_camera
    Eigen::Vector3d translation;
    const Keyframe* keyframe;
  };
  std::vector<View> views;
  for (const Keyframe* kf : keyframes) {
    if (kf->depth.width() != depth->width() || kf->depth.height() != depth->height()) continue;
    const Rigid3d keyframe_from_camera = kf->world_from_camera.Inverse() * world_from_camera;
    views.push_back(
        {keyframe_from_camera.RotationMatrix(), keyframe_from_camera.translation(), kf});
  }
  if (views.empty() && keep_unchecked) return 0;
  const int w = depth->width(), h = depth->height();
  size_t removed = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const float z = (*depth)(x, y);
      if (!(z > 0)) continue;
      const Eigen::Vector3d p = camera.Unproject(x, y, z);
      int checked = 0, consistent = 0;
      for (const View& v : views) {
        const Eigen::Vector3d q = v.rotation * p + v.translation;
        if (!(q.z() > 1e-6)) continue;
        const PinholeCamera& kc = v.keyframe->camera;
        const int u = static_cast<int>(std::lround(kc.fx * q.x() / q.z() + kc.cx));
        const int t = static_cast<int>(std::lround(kc.fy * q.y() / q.z() + kc.cy));
        if (u < 0 || t < 0 || u >= w || t >= h) continue;
        const float dk = v.keyframe->depth(u, t);
        if (!(dk > 0)) continue;
        ++checked;
        consistent += std::abs(dk - q.z()) <= max_relative_difference * q.z();
      }
      const bool keep =
          checked == 0 ? keep_unchecked : consistent >= std::min(min_consistent, checked);
      if (!keep) {
        (*depth)(x, y) = 0.0f;
        if (confidence != nullptr && !confidence->empty()) (*confidence)(x, y) = 0.0f;
        ++removed;
      }
    }
  }
  return removed;
}

}  // namespace hybridmap
