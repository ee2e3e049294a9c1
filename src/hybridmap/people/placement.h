#pragma once
/// Placing a person without a depth image: each piece of evidence asks for a scale of the body
/// about the camera centre (which keeps every keypoint's pixel) with an uncertainty, and the
/// scales are fused as a weighted mean of their logs (weights 1 / sigma^2).

#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/people/skeleton.h"

namespace hybridmap::people {

struct PlacementOptions {
  /// Fuse every piece of evidence (true), or take the first that applies in the order feet,
  /// body heights, model size (false).
  bool fuse = true;
  /// The scale that BlazePose's metric body asks for (its bodies are smaller than real
  /// people), and the uncertainty of that (standard deviation of the log).
  double model_scale = 1.0;
  double model_sigma = 0.18;
  /// Keypoint noise in the image: this share of the person's height in pixels.
  double keypoint_sigma = 0.055;
  /// Uncertainty of a foot point's height above the floor (m), and of a standing adult's
  /// mid-hip and mid-shoulder heights (m).
  double foot_height_sigma_m = 0.03;
  double body_height_sigma_m = 0.08;
  /// The body heights when the legs are out of view (the posture is then the model's guess).
  double unseen_legs_height_sigma_m = 0.15;

  template <typename V>
  void Visit(V& v) {
    v("fuse", fuse, "fuse the distance evidence (false: the first of feet, body heights, model)");
    v("model_scale", model_scale, "scale BlazePose's metric body asks for");
    v("model_sigma", model_sigma, "uncertainty of that (sd of the log)");
    v("keypoint_sigma", keypoint_sigma, "keypoint noise as a share of the person's height (px)");
    v("foot_height_sigma_m", foot_height_sigma_m, "uncertainty of a foot point's height (m)");
    v("body_height_sigma_m", body_height_sigma_m,
      "uncertainty of a standing adult's hip and shoulder heights (m)");
    v("unseen_legs_height_sigma_m", unseen_legs_height_sigma_m,
      "the same when the legs are out of view (m)");
  }
  Status Validate() const;
};

/// A scale of a body about the camera centre asked by one piece of evidence, with the
/// standard deviation of its log.
struct ScaleEvidence {
  Placement source = Placement::kUnknown;
  double scale = 1.0;
  double sigma = 1.0;
};

struct FusedScale {
  double scale = 1.0;
  double sigma = 0.0;
  Placement source = Placement::kUnknown;  // the evidence that weighed most
  ScaleEvidence AsEvidence() const { return {source, scale, sigma}; }
};

/// The weighted mean of the evidence's log scales, its standard deviation, and the source of
/// most weight; with `fuse` false the first piece of evidence alone. Empty evidence gives
/// scale 1 with source kUnknown.
FusedScale FuseScales(const std::vector<ScaleEvidence>& evidence, bool fuse = true);

}  // namespace hybridmap::people
