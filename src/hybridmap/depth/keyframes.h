#pragma once
/// Keyframes for monocular multi-view stereo: the paper's rule for adding one (translation to the
/// closest keyframe > 5 cm or angle > 5 degrees) and its score for choosing the reference
/// keyframe (Golodetz et al. 2022, eq. 1), generalised to the best k keyframes, in a bounded
/// store (the original system never evicts).

#include <cstddef>
#include <deque>
#include <string>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"
#include "hybridmap/core/transform.h"

namespace hybridmap {

/// A grey image, float intensities in [0, 255] (the working resolution of the depth estimator).
using GreyImage = Image<float>;

/// Luma (BT.601) of an RGB image, resized (area averaging) to width x height.
GreyImage ToGrey(const ColorImage& color, int width, int height);

struct KeyframeOptions {
  /// A new keyframe when the translation to the closest keyframe exceeds this (m) ...
  double new_keyframe_translation_m = 0.05;
  /// ... or the angle to it exceeds this (degrees).
  double new_keyframe_angle_deg = 5.0;
  /// Score exp(-(t - delta_t)^2 / sigma_t^2), 0 unless t >= tau_t and angle <= tau_theta.
  double score_delta_t_m = 0.4;
  double score_sigma_t_m = 0.2;
  double score_tau_t_m = 0.025;
  double score_tau_theta_deg = 20.0;
  /// Angle measure: "look" (between the optical axes, as the original code: roll ignored) or
  /// "rotation" (the full relative rotation).
  std::string angle = "look";
  /// At most this many keyframes are kept; when full, the one farthest from the new keyframe
  /// is evicted (ties: the oldest).
  int max_keyframes = 30;

  template <typename V>
  void Visit(V& v) {
    v("new_keyframe_translation_m", new_keyframe_translation_m,
      "new keyframe when the translation to the closest keyframe exceeds this (m)");
    v("new_keyframe_angle_deg", new_keyframe_angle_deg,
      "... or the angle to it exceeds this (degrees)");
    v("score_delta_t_m", score_delta_t_m, "keyframe score: preferred baseline delta_t (m)");
    v("score_sigma_t_m", score_sigma_t_m, "keyframe score: sigma_t (m)");
    v("score_tau_t_m", score_tau_t_m, "keyframe score: minimum baseline tau_t (m)");
    v("score_tau_theta_deg", score_tau_theta_deg, "keyframe score: maximum angle (degrees)");
    v("angle", angle, "angle measure: look (optical axes, the original's) or rotation");
    v("max_keyframes", max_keyframes, "keyframes kept at most (farthest evicted)");
  }
  Status Validate() const;
};

struct Keyframe {
  int frame_index = 0;
  Rigid3d world_from_camera;
  PinholeCamera camera;  // of `grey` (and `depth`)
  GreyImage grey;
  /// The keyframe's own depth estimate (0 = invalid), empty when it had none.
  DepthImage depth;
};

/// Multi-view geometric consistency with the keyframes' own estimates: each valid pixel of
/// `depth` (in `camera` at `world_from_camera`) is projected into every keyframe with a depth of
/// the same size; it is consistent with one when the keyframe's depth at the projection (nearest
/// pixel) differs from the point's depth there by at most `max_relative_difference` of it, and
/// checked by one when that depth is valid. A pixel is kept when it is consistent with at least
/// `min_consistent` keyframes (capped at the number that checked it), or, with
/// `keep_unchecked`, when none checked it. Removed pixels get depth 0 (and confidence 0 when
/// `confidence` is not null). Returns the number removed.
size_t FilterByKeyframeDepths(const PinholeCamera& camera, const Rigid3d& world_from_camera,
                              const std::vector<const Keyframe*>& keyframes,
                              double max_relative_difference, int min_consistent,
                              bool keep_unchecked, DepthImage* depth, Image<float>* confidence);

/// The distance measures between two poses used by the rule and the score.
struct PoseDistance {
  double translation_m = 0;
  double angle_deg = 0;
};
PoseDistance ComputePoseDistance(const Rigid3d& a, const Rigid3d& b, const KeyframeOptions& o);

/// The paper's score S^f(k) of a keyframe at distance `d` from the frame.
double KeyframeScore(const PoseDistance& d, const KeyframeOptions& options);

/// Not thread-safe: one user (the depth estimator).
class KeyframeStore {
 public:
  explicit KeyframeStore(const KeyframeOptions& options) : options_(options) {}

  /// Indices (into keyframes()) of up to `k` keyframes with a positive score for a frame at
  /// `world_from_camera`, best first.
  std::vector<int> SelectBest(const Rigid3d& world_from_camera, int k) const;
  /// The paper's rule: whether a frame at this pose would become a new keyframe.
  bool IsNewKeyframe(const Rigid3d& world_from_camera) const;
  /// Adds the frame when IsNewKeyframe (evicting one if full); returns whether it was added.
  /// `grey` and `depth` (its estimate, may be empty) are moved from only when it is added.
  bool MaybeAdd(int frame_index, const Rigid3d& world_from_camera, const PinholeCamera& camera,
                GreyImage&& grey, DepthImage&& depth = DepthImage());

  const std::deque<Keyframe>& keyframes() const { return keyframes_; }
  size_t size() const { return keyframes_.size(); }
  void Clear() { keyframes_.clear(); }

 private:
  KeyframeOptions options_;
  std::deque<Keyframe> keyframes_;  // oldest first
};

}  // namespace hybridmap
