#include "hybridmap/depth/depth_estimator.h"

#include <fmt/format.h>

#include <cmath>

namespace hybridmap {

Status DepthEstimatorOptions::Validate() const {
  if (type != "plane_sweep" && type != "sgbm" && type != "sensor") {
    return InvalidArgumentError("mvs.type = '" + type +
                                "' is not a depth backend (plane_sweep, "
                                "sgbm, sensor)");
  }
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
  HM_RETURN_IF_ERROR(keyframes.Validate());
  HM_RETURN_IF_ERROR(plane_sweep.Validate());
  return sgbm.Validate();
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
    } else {
      sgbm_ = std::make_unique<SgbmStereo>(options.sgbm);
    }
  }
  std::string name() const override { return options_.type; }
  void Reset() override { keyframes_.Clear(); }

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
  DepthEstimatorOptions options_;
  KeyframeStore keyframes_;
  std::unique_ptr<PlaneSweepStereo> sweep_;
  std::unique_ptr<SgbmStereo> sgbm_;
  std::vector<StereoView> sources_;
  std::vector<const Keyframe*> checked_;
  DepthImage depth_;
  Image<float> confidence_;
};

}  // namespace

StatusOr<std::unique_ptr<DepthEstimator>> MakeDepthEstimator(const DepthEstimatorOptions& options,
                                                             ThreadPool* pool) {
  HM_RETURN_IF_ERROR(options.Validate());
  if (options.type == "sensor") return std::unique_ptr<DepthEstimator>(new SensorDepthEstimator());
  return std::unique_ptr<DepthEstimator>(new KeyframeMvsEstimator(options, pool));
}

}  // namespace hybridmap
