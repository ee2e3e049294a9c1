#include "hybridmap/depth/depth_estimator.h"

#include <fmt/format.h>

#include <cmath>

#include "hybridmap/core/log.h"

namespace hybridmap {

std::optional<Eigen::Vector3d> FloorAxis(const std::string& name) {
  const bool negative = !name.empty() && name[0] == '-';
  const std::string axis = negative ? name.substr(1) : name;
  Eigen::Vector3d v;
  if (axis == "x") {
    v = Eigen::Vector3d::UnitX();
  } else if (axis == "y") {
    v = Eigen::Vector3d::UnitY();
  } else if (axis == "z") {
    v = Eigen::Vector3d::UnitZ();
  } else {
    return std::nullopt;
  }
  return negative ? Eigen::Vector3d(-v) : v;
}

Status DepthEstimatorOptions::Validate() const {
  HM_RETURN_IF_ERROR(config::CheckDeclared(*this, "mvs."));
  if (width_px < 16 || width_px > 4096 || height_px < 0 || height_px > 4096 ||
      (height_px > 0 && height_px < 16)) {
    return InvalidArgumentError(
        fmt::format("mvs working size {}x{} must be within 16..4096 pixels (height 0 = auto)",
                    width_px, height_px));
  }
  if (num_sources < 1 || num_sources > 8 || min_sources < 1 || min_sources > num_sources) {
    return InvalidArgumentError(
        fmt::format("mvs.num_sources = {} must be in [1, 8] and min_sources = {} in [1, "
                    "num_sources]",
                    num_sources, min_sources));
  }
  if (geometric_views < 0 || geometric_views > 32 || geometric_min_consistent < 1 ||
      !(geometric_max_relative_difference > 0 && geometric_max_relative_difference < 1)) {
    return InvalidArgumentError(fmt::format(
        "mvs.geometric_views = {} must be in [0, 32], geometric_min_consistent = {} >= 1 and "
        "geometric_max_relative_difference = {} in (0, 1)",
        geometric_views, geometric_min_consistent, geometric_max_relative_difference));
  }
  if (floor_planes != 0 && (floor_planes < 3 || floor_planes > 1024)) {
    return InvalidArgumentError(
        fmt::format("mvs.floor_planes = {} must be 0 (off) or in [3, 1024]", floor_planes));
  }
  if (!(floor_max_height_m > floor_min_height_m)) {
    return InvalidArgumentError(
        fmt::format("mvs.floor_min_height_m = {} must be below floor_max_height_m = {}",
                    floor_min_height_m, floor_max_height_m));
  }
  HM_RETURN_IF_ERROR(keyframes.Validate());
  HM_RETURN_IF_ERROR(plane_sweep.Validate());
  return sgbm.Validate();
}

Eigen::Vector3d SnapToAxis(const Eigen::Vector3d& v, double max_angle_deg) {
  const Eigen::Vector3d u = v.normalized();
  int best = 0;
  for (int i = 1; i < 3; ++i)
    if (std::abs(u[i]) > std::abs(u[best])) best = i;
  if (std::abs(u[best]) < std::cos(max_angle_deg * M_PI / 180.0)) return u;
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  axis[best] = u[best] > 0 ? 1.0 : -1.0;
  return axis;
}

void FloorFinder::Reset() {
  std::fill(bins_.begin(), bins_.end(), 0);
  points_ = 0;
  up_.reset();
}

void FloorFinder::Add(const DepthImage& depth, const Image<float>& confidence,
                      const PinholeCamera& camera, const Rigid3d& world_from_camera,
                      const Eigen::Vector3d& up) {
  if (!up_.has_value() || up_->dot(up) < std::cos(2.0 * M_PI / 180.0)) {
    Reset();
    up_ = up;
  }
  if (bins_.empty()) bins_.assign(kBins, 0);
  const Eigen::Matrix3d r = world_from_camera.RotationMatrix();
  // Height along up of the point at depth d along pixel (x, y): up . (c + d R K^-1 (x, y, 1)).
  const Eigen::Vector3d rt_up = r.transpose() * up;
  const double c_up = up.dot(world_from_camera.translation());
  for (int y = 0; y < depth.height(); y += kStride) {
    for (int x = 0; x < depth.width(); x += kStride) {
      const float d = depth(x, y);
      if (!(d > 0.0f) || confidence(x, y) < kMinConfidence) continue;
      const Eigen::Vector3d ray((x - camera.cx) / camera.fx, (y - camera.cy) / camera.fy, 1.0);
      const double h = c_up + d * rt_up.dot(ray);
      const int bin = static_cast<int>(std::floor((h + kRangeM) / kBinM));
      if (bin < 0 || bin >= kBins) continue;
      ++bins_[bin];
      ++points_;
    }
  }
}

std::optional<double> FloorFinder::Floor() const {
  if (points_ < kMinPoints) return std::nullopt;
  // Three-bin sums (6 cm) against noise; the lowest that reaches a fifth of the strongest.
  auto sum = [this](int i) { return bins_[i - 1] + bins_[i] + bins_[i + 1]; };
  int best = 0;
  for (int i = 1; i + 1 < kBins; ++i) best = std::max(best, sum(i));
  for (int i = 1; i + 1 < kBins; ++i) {
    if (sum(i) * 5 >= best) {
      // The peak of this run of strong bins.
      int peak = i;
      while (peak + 2 < kBins && sum(peak + 1) >= sum(peak)) ++peak;
      return (peak + 0.5) * kBinM - kRangeM;
    }
  }
  return std::nullopt;
}

namespace {

class SensorDepthEstimator final : public DepthEstimator {
 public:
  std::string name() const override { return "sensor"; }
  StatusOr<std::optional<DepthEstimate>> Estimate(const Frame& frame) override {
    if (!frame.depth.has_value()) return std::optional<DepthEstimate>();
    DepthEstimate e;
    e.depth = *frame.depth;
    e.camera = frame.depth_camera;
    return std::optional<DepthEstimate>(std::move(e));
  }
  void Reset() override {}
};

/// Keyframe multi-view stereo with one of the stereo backends.
class KeyframeMvsEstimator final : public DepthEstimator {
 public:
  KeyframeMvsEstimator(const DepthEstimatorOptions& options, ThreadPool* pool)
      : options_(options), keyframes_(options.keyframes) {
    if (options.type == "plane_sweep") {
      sweep_ = std::make_unique<PlaneSweepStereo>(options.plane_sweep, pool);
      if (options.floor_planes > 0) {
        PlaneSweepOptions floor = options.plane_sweep;
        floor.num_planes = options.floor_planes;
        floor_sweep_ = std::make_unique<PlaneSweepStereo>(floor, pool);
      }
    } else {
      sgbm_ = std::make_unique<SgbmStereo>(options.sgbm);
    }
  }
  std::string name() const override { return options_.type; }
  void Reset() override {
    keyframes_.Clear();
    up_sum_.setZero();
    floor_finder_.Reset();
  }

  StatusOr<std::optional<DepthEstimate>> Estimate(const Frame& frame) override {
    if (frame.color.empty()) {
      return InvalidArgumentError(fmt::format("frame {} has no colour image", frame.index));
    }
    const int w = options_.width_px;
    const int h =
        options_.height_px > 0
            ? options_.height_px
            : std::max(16,
                       static_cast<int>(std::lround(static_cast<double>(w) * frame.color.height() /
                                                    frame.color.width())));
    const PinholeCamera camera = frame.color_camera.Scaled(w, h);
    GreyImage grey = ToGrey(frame.color, w, h);
    std::optional<DepthEstimate> result;
    const std::vector<int> best =
        keyframes_.SelectBest(frame.world_from_camera, options_.num_sources);
    if (static_cast<int>(best.size()) >= options_.min_sources) {
      const StereoView reference{&grey, camera, frame.world_from_camera};
      sources_.clear();
      DepthEstimate e;
      for (int i : best) {
        const Keyframe& kf = keyframes_.keyframes()[i];
        sources_.push_back({&kf.grey, kf.camera, kf.world_from_camera});
        e.source_frames.push_back(kf.frame_index);
      }
      e.camera = camera;
      if (sweep_ != nullptr) {
        HM_RETURN_IF_ERROR(sweep_->Compute(reference, sources_, &depth_, &confidence_));
        if (const std::optional<PlaneSweepStereo::PlaneFamily> family = FloorFamily(frame, camera);
            family.has_value()) {
          // The more confident of the two sweeping directions, per pixel.
          floor_sweep_->SetPlaneFamily(family);
          HM_RETURN_IF_ERROR(
              floor_sweep_->Compute(reference, sources_, &floor_depth_, &floor_confidence_));
          for (size_t k = 0; k < depth_.size(); ++k) {
            const float d = floor_depth_.data()[k], c = floor_confidence_.data()[k];
            if (d > 0.0f && (!(depth_.data()[k] > 0.0f) || c > confidence_.data()[k])) {
              depth_.data()[k] = d;
              confidence_.data()[k] = c;
            }
          }
        }
        e.depth = depth_;
        e.confidence = confidence_;
        if (options_.geometric_views > 0) {
          checked_.clear();
          for (int i : keyframes_.SelectBest(frame.world_from_camera, options_.geometric_views))
            checked_.push_back(&keyframes_.keyframes()[i]);
          FilterByKeyframeDepths(camera, frame.world_from_camera, checked_,
                                 options_.geometric_max_relative_difference,
                                 options_.geometric_min_consistent,
                                 !options_.geometric_drop_unchecked, &e.depth, &e.confidence);
        }
        result = std::move(e);
      } else {
        // The best keyframe that rectifies usefully.
        for (size_t s = 0; s < sources_.size() && !result.has_value(); ++s) {
          HM_ASSIGN_OR_RETURN(std::optional<DepthImage> d, sgbm_->Compute(reference, sources_[s]));
          if (d.has_value()) {
            e.depth = std::move(*d);
            e.source_frames = {e.source_frames[s]};
            result = std::move(e);
          }
        }
      }
    }
    // A new keyframe keeps its raw estimate (before the geometric check) for later checks.
    if (keyframes_.IsNewKeyframe(frame.world_from_camera)) {
      keyframes_.MaybeAdd(frame.index, frame.world_from_camera, camera, std::move(grey),
                          options_.geometric_views > 0 && sweep_ != nullptr && result.has_value()
                              ? DepthImage(depth_)
                              : DepthImage());
    }
    return result;
  }

 private:
  // The floor-parallel planes for this frame, or none (no floor sweep, or its floor is not
  // found yet). Feeds the floor finder with the fronto-parallel sweep's depth_.
  std::optional<PlaneSweepStereo::PlaneFamily> FloorFamily(const Frame& frame,
                                                           const PinholeCamera& camera) {
    if (floor_sweep_ == nullptr) return std::nullopt;
    Eigen::Vector3d up;
    if (options_.floor_up == "auto") {
      // Image up (-y) of every frame so far, in the world.
      up_sum_ -= frame.world_from_camera.RotationMatrix().col(1);
      up = SnapToAxis(up_sum_, 30.0);
    } else {
      up = *FloorAxis(options_.floor_up);
    }
    double base = 0.0;
    if (options_.floor_height == "auto") {
      floor_finder_.Add(depth_, confidence_, camera, frame.world_from_camera, up);
      const std::optional<double> floor = floor_finder_.Floor();
      if (!floor.has_value()) return std::nullopt;
      if (!logged_floor_ || std::abs(*floor - last_floor_) > 0.05) {
        HM_LOG_DEBUG("mvs: floor at {:.2f} m along ({:.2f}, {:.2f}, {:.2f}) (frame {})", *floor,
                     up.x(), up.y(), up.z(), frame.index);
        logged_floor_ = true;
        last_floor_ = *floor;
      }
      base = *floor;
    }
    return PlaneSweepStereo::PlaneFamily{up, base + options_.floor_min_height_m,
                                         base + options_.floor_max_height_m};
  }

  DepthEstimatorOptions options_;
  KeyframeStore keyframes_;
  std::unique_ptr<PlaneSweepStereo> sweep_;
  std::unique_ptr<SgbmStereo> sgbm_;
  std::vector<StereoView> sources_;
  std::vector<const Keyframe*> checked_;
  DepthImage depth_;
  Image<float> confidence_;
  std::unique_ptr<PlaneSweepStereo> floor_sweep_;     // floor-parallel planes (floor_planes > 0)
  Eigen::Vector3d up_sum_ = Eigen::Vector3d::Zero();  // floor_up = auto
  FloorFinder floor_finder_;                          // floor_height = auto
  bool logged_floor_ = false;
  double last_floor_ = 0.0;
  DepthImage floor_depth_;
  Image<float> floor_confidence_;
};

}  // namespace

StatusOr<std::unique_ptr<DepthEstimator>> MakeDepthEstimator(const DepthEstimatorOptions& options,
                                                             ThreadPool* pool) {
  HM_RETURN_IF_ERROR(options.Validate());
  if (options.type == "sensor") return std::unique_ptr<DepthEstimator>(new SensorDepthEstimator());
  return std::unique_ptr<DepthEstimator>(new KeyframeMvsEstimator(options, pool));
}

}  // namespace hybridmap
