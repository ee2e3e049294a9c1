#pragma once
/// Depth for a frame from its colour image, its pose and earlier frames (the DepthEstimator
/// family of DESIGN section 4). Built-in backends, chosen by DepthEstimatorOptions::type:
///  - "plane_sweep": plane-sweep multi-view stereo against the best k keyframes (the default);
///  - "sgbm": OpenCV's semi-global block matching on the keyframe pair rectified with its
///    relative pose (for comparison; "not ready" where rectification degenerates);
///  - "sensor": the frame's own depth, passed through.
/// Post-processing (postprocess.h) is a separate step that the pipeline applies.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hybridmap/core/config.h"
#include "hybridmap/core/frame.h"
#include "hybridmap/core/status.h"
#include "hybridmap/core/thread_pool.h"
#include "hybridmap/depth/keyframes.h"
#include "hybridmap/depth/plane_sweep.h"
#include "hybridmap/depth/sgbm_stereo.h"

namespace hybridmap {

/// The world unit axis named x, y, z, -x, -y or -z; empty for any other name.
std::optional<Eigen::Vector3d> FloorAxis(const std::string& name);

/// The signed world axis nearest to `v` (not zero) when within `max_angle_deg` of it, else `v`
/// normalised.
Eigen::Vector3d SnapToAxis(const Eigen::Vector3d& v, double max_angle_deg);

/// Finds the floor's height along an up axis from depth images: a histogram (2 cm bins, +-20 m)
/// of the heights of the confident points (confidence >= 0.6, every 4th pixel and row) of the
/// images added so far; the floor is the peak of the lowest run of 6 cm sums that reach a fifth
/// of the strongest (walls spread over many heights, the floor gathers in one), once 2000
/// points are in. A new up axis (over 2 degrees from the last) starts it afresh.
class FloorFinder {
 public:
  void Add(const DepthImage& depth, const Image<float>& confidence, const PinholeCamera& camera,
           const Rigid3d& world_from_camera, const Eigen::Vector3d& up);
  /// The floor's height (m along up), or none before enough points.
  std::optional<double> Floor() const;
  void Reset();

 private:
  static constexpr double kBinM = 0.02, kRangeM = 20.0;
  static constexpr int kBins = 2000, kStride = 4, kMinPoints = 2000;
  static constexpr float kMinConfidence = 0.6f;
  std::vector<int> bins_;
  size_t points_ = 0;
  std::optional<Eigen::Vector3d> up_;
};

struct DepthEstimatorOptions {
  /// plane_sweep, sgbm or sensor.
  std::string type = "plane_sweep";
  /// Working resolution: the colour image is resized to width_px x height_px (0: keep the
  /// aspect ratio) and the depth comes out at that size.
  int width_px = 270;
  int height_px = 0;
  /// Source keyframes used per frame (the best by the keyframe score) and the fewest that give
  /// an estimate (fewer: "not ready"). 4 rather than 2: with the cost of the best source per
  /// pixel, more sources cover more of the image (HoloLens sequence: completeness 0.115 ->
  /// 0.085 m, accuracy 0.075 -> 0.073 m; docs/evaluation/depth.md).
  int num_sources = 4;
  int min_sources = 1;
  /// Geometric consistency with the keyframes' own estimates (keyframes.h,
  /// FilterByKeyframeDepths): the best `geometric_views` keyframes by score are checked (0 =
  /// off); a pixel needs `geometric_min_consistent` of those that see it valid to agree within
  /// `geometric_max_relative_difference`; pixels no keyframe checks are kept unless
  /// `geometric_drop_unchecked`.
  int geometric_views = 4;
  int geometric_min_consistent = 1;
  double geometric_max_relative_difference = 0.065;
  bool geometric_drop_unchecked = false;
  /// Multiple sweeping directions (plane sweep only): a second sweep over planes parallel to
  /// the floor, `floor_planes` of them (0 = off) at heights floor_min_height_m ..
  /// floor_max_height_m along the world axis `floor_up` (x, y, z, -x, -y or -z); each pixel
  /// keeps the more confident of the two estimates. It helps where the floor (or a tabletop) is
  /// seen at a grazing angle, which a fronto-parallel window matches badly
  /// (docs/evaluation/depth.md); it costs a second sweep.
  ///
  /// `floor_up = auto`: the mean of the cameras' up directions (image up) over the frames so
  /// far, snapped to the nearest world axis when within 30 degrees of it (cameras held roughly
  /// level, as a drone's, a phone's or a head's). `floor_height = auto`: the heights are
  /// relative to the floor, estimated as the lowest strong peak of the heights of the
  /// fronto-parallel sweep's confident points over the frames so far (no floor sweep until
  /// enough points); `given`: world heights along `floor_up`.
  int floor_planes = 32;
  std::string floor_up = "auto";
  std::string floor_height = "auto";
  double floor_min_height_m = -0.2;
  double floor_max_height_m = 1.0;
  KeyframeOptions keyframes;
  PlaneSweepOptions plane_sweep;
  SgbmOptions sgbm;

  template <typename V>
  void Visit(V& v) {
    v("type", type, "backend: plane_sweep, sgbm or sensor",
      config::OneOf{"plane_sweep, sgbm, sensor"});
    v("width_px", width_px, "working width (pixels)");
    v("height_px", height_px, "working height (pixels; 0 = keep the aspect ratio)");
    v("num_sources", num_sources, "source keyframes per frame (best scores)");
    v("min_sources", min_sources, "fewest sources that give an estimate");
    v("geometric_views", geometric_views,
      "keyframes whose own estimates a depth must agree with (0 = off)");
    v("geometric_min_consistent", geometric_min_consistent,
      "how many of the keyframes that see the point must agree");
    v("geometric_max_relative_difference", geometric_max_relative_difference,
      "agreement: relative depth difference at most this");
    v("geometric_drop_unchecked", geometric_drop_unchecked,
      "drop pixels that no keyframe with depth sees");
    v("floor_planes", floor_planes, "floor-parallel planes of a second sweep (0 = off)");
    v("floor_up", floor_up, "world axis pointing up: x, y, z, -x, -y, -z or auto (from the poses)",
      config::OneOf{"x, y, z, -x, -y, -z, auto"});
    v("floor_height", floor_height,
      "given (heights are world heights) or auto (relative to the floor the sweep finds)",
      config::OneOf{"given, auto"});
    v("floor_min_height_m", floor_min_height_m,
      "lowest floor-parallel plane (m along up; from the floor with floor_height = auto)");
    v("floor_max_height_m", floor_max_height_m,
      "highest floor-parallel plane (m along up; from the floor with floor_height = auto)");
    v("keyframes", keyframes, "keyframe selection");
    v("plane_sweep", plane_sweep, "plane-sweep stereo");
    v("sgbm", sgbm, "rectified semi-global block matching (OpenCV)");
  }
  Status Validate() const;
};

/// One estimate: depth (metres along the optical axis, 0 = invalid) in `camera` (the working
/// resolution; same pose as the frame), a confidence in [0, 1] per pixel (may be empty) and the
/// frame indices of the sources used.
struct DepthEstimate {
  DepthImage depth;
  PinholeCamera camera;
  Image<float> confidence;
  std::vector<int> source_frames;
};

/// Frames are given in time order. Not thread-safe: one caller (the static mapping worker).
class DepthEstimator {
 public:
  virtual ~DepthEstimator() = default;
  virtual std::string name() const = 0;
  /// The depth of `frame`, or an empty optional when there is none yet (e.g. no suitable
  /// keyframe). Errors only on bad input (e.g. a frame with no colour image).
  virtual StatusOr<std::optional<DepthEstimate>> Estimate(const Frame& frame) = 0;
  /// Forgets all history (keyframes, previous frames).
  virtual void Reset() = 0;
};

/// The one factory. `pool` (may be null: one thread) must outlive the estimator.
StatusOr<std::unique_ptr<DepthEstimator>> MakeDepthEstimator(const DepthEstimatorOptions& options,
                                                             ThreadPool* pool);

}  // namespace hybridmap
