#pragma once
/// Monocular visual odometry on the CPU: the camera's pose from colour alone, up to scale.
///
/// - Features: Shi-Tomasi corners, bucketed over a grid so that they cover the image, followed
///   from frame to frame by pyramidal Lucas-Kanade optical flow with a forward-backward check;
///   the search starts where the constant-velocity motion predicts. Pixels of an exclusion mask
///   (the people) give no corners and end the tracks that enter them, so people walking through
///   do not drag the pose; what moves without a mask fails PnP-RANSAC's rigidity test.
/// - Initialisation from two views: the tracks are explained by an essential matrix (general
///   scene) or a homography (a plane, as a floor from a drone), whichever explains more of them
///   (ORB-SLAM's rule); the pose is recovered, the inliers triangulated, and the pair accepted
///   only with enough points of enough parallax, a translation that shows once the rotation is
///   taken out, and two frames in a row agreeing on the motion. The first view is the world
///   frame, the baseline's length the unit (the metric scale comes later, from altitude).
/// - Tracking: PnP-RANSAC of the tracks that carry a map point, then a Levenberg-Marquardt
///   refinement on the inliers; the outliers' tracks end.
/// - Keyframes when the tracked points fall below a share of the last keyframe's or after a
///   number of frames. At a keyframe the tracks without a point are triangulated against the
///   oldest keyframe that saw them (parallax, depth and reprojection checks), new corners fill
///   the empty cells, and a sliding-window bundle adjustment (Ceres) refines the recent
///   keyframes and their points (inline, or with `ba_thread` on its own thread while the next
///   frames are tracked, the result applied at the next keyframe).
/// - Loss (too few inliers) and relocalisation: ORB descriptors of the keyframes' points are
///   matched against the frame's and solved by PnP-RANSAC. The state and a quality figure come
///   with every pose.
/// Not thread-safe: one caller, one frame at a time, in time order. With `ba_thread`, uses one
/// more thread for the bundle adjustment.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/config.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"
#include "hybridmap/core/transform.h"

namespace hybridmap::tracking {

struct TrackerOptions {
  /// Feature tracks kept alive; new corners fill the grid's emptier cells at each keyframe.
  int max_features = 800;
  int grid_columns = 8;
  int grid_rows = 6;
  double min_feature_distance_px = 8.0;
  /// Shi-Tomasi quality, as a share of the best corner's.
  double corner_quality = 0.001;
  /// Lucas-Kanade window (pixels) and pyramid levels; the forward-backward error (pixels)
  /// above which a track ends.
  int flow_window = 21;
  int flow_levels = 3;
  double max_flow_error_px = 2.0;
  /// Initialisation: tracks needed, triangulated points needed and their median parallax.
  int min_init_tracks = 80;
  int min_init_points = 50;
  double min_init_parallax_deg = 3.0;
  /// And the median motion of the tracks once the rotation is taken out, as a share of the
  /// image width: the translation must show before the pair is trusted.
  double min_init_translation_flow = 0.02;
  /// Two frames in a row must agree on the motion's direction within this (degrees).
  double max_init_disagreement_deg = 10.0;
  /// Tracking: the RANSAC reprojection threshold (pixels) and the inliers below which
  /// tracking is lost.
  double ransac_threshold_px = 3.0;
  int min_tracked_points = 25;
  /// A keyframe when the tracked points fall below this share of the last keyframe's, when
  /// the tracks moved this share of the image width since it (median), or after this many
  /// frames.
  double keyframe_tracked_ratio = 0.8;
  double keyframe_flow = 0.02;
  int max_frames_between_keyframes = 10;
  /// New points: their largest reprojection error (pixels) and least parallax (degrees).
  double triangulation_error_px = 2.0;
  double min_triangulation_parallax_deg = 1.0;
  /// The keyframes the local bundle adjustment moves, and its iterations.
  int local_keyframes = 12;
  int ba_iterations = 8;
  /// The local bundle adjustment on its own thread: solved while the next frames are tracked
  /// against the map as it was, applied at the next keyframe (so that a run repeats whatever
  /// the timing); not for the map's first window nor for keyframes less than 3 frames apart.
  /// About 15 % faster a frame at 30 fps, but the frames in between use points not yet
  /// adjusted, which makes some flights fail where the inline adjustment does not
  /// (docs/benchmarks.md "Tracking"). False: on the tracking thread, at its keyframe.
  bool ba_thread = false;
  /// Frames that fail (blur, an occlusion) are skipped, up to this many in a row, and the
  /// next one is tracked from the last good one; then tracking is lost.
  int max_skipped_frames = 3;
  /// A pose further than this (degrees) from the motion model's prediction is a wrong solution
  /// and its frame is skipped.
  double max_rotation_jump_deg = 30.0;
  /// Relocalisation: corners of a lost frame (described by ORB, as the keyframes' tracks are),
  /// and the inliers that accept a pose.
  int relocalisation_features = 1000;
  int min_relocalisation_inliers = 20;

  template <typename V>
  void Visit(V& v) {
    v("max_features", max_features, "feature tracks kept alive", config::Range{50, 5000});
    v("grid_columns", grid_columns, "feature buckets across", config::Range{1, 64});
    v("grid_rows", grid_rows, "feature buckets down", config::Range{1, 64});
    v("min_feature_distance_px", min_feature_distance_px,
      "least distance between two features (pixels)", config::Range{1.0, 100.0});
    v("corner_quality", corner_quality, "Shi-Tomasi quality as a share of the best corner's",
      config::Range{1e-5, 0.5});
    v("flow_window", flow_window, "Lucas-Kanade window (pixels)", config::Range{5, 61});
    v("flow_levels", flow_levels, "Lucas-Kanade pyramid levels", config::Range{0, 6});
    v("max_flow_error_px", max_flow_error_px,
      "forward-backward error above which a track ends (pixels)", config::Range{0.1, 10.0});
    v("min_init_tracks", min_init_tracks, "tracks to try initialising", config::Range{8, 10000});
    v("min_init_points", min_init_points, "triangulated points to accept an initialisation",
      config::Range{8, 10000});
    v("min_init_parallax_deg", min_init_parallax_deg,
      "median parallax of an initialisation (degrees)", config::Range{0.1, 30.0});
    v("min_init_translation_flow", min_init_translation_flow,
      "median rotation-free motion of an initialisation's tracks (share of the width)",
      config::Range{0.0, 0.5});
    v("max_init_disagreement_deg", max_init_disagreement_deg,
      "two frames in a row must agree on the initial motion's direction within this (degrees)",
      config::Range{1.0, 90.0});
    v("ransac_threshold_px", ransac_threshold_px, "PnP-RANSAC reprojection threshold (pixels)",
      config::Range{0.5, 20.0});
    v("min_tracked_points", min_tracked_points, "inliers below which tracking is lost",
      config::Range{6, 10000});
    v("keyframe_tracked_ratio", keyframe_tracked_ratio,
      "a keyframe when the tracked points fall below this share of the last keyframe's",
      config::Range{0.1, 1.0});
    v("keyframe_flow", keyframe_flow,
      "a keyframe when the tracks moved this share of the image width since the last (median)",
      config::Range{0.0, 1.0});
    v("max_frames_between_keyframes", max_frames_between_keyframes,
      "a keyframe after this many frames at the latest", config::Range{1, 1000});
    v("triangulation_error_px", triangulation_error_px,
      "largest reprojection error of a new point (pixels)", config::Range{0.5, 20.0});
    v("min_triangulation_parallax_deg", min_triangulation_parallax_deg,
      "least parallax of a new point (degrees)", config::Range{0.0, 30.0});
    v("local_keyframes", local_keyframes, "keyframes the local bundle adjustment moves",
      config::Range{2, 100});
    v("ba_iterations", ba_iterations, "iterations of the local bundle adjustment",
      config::Range{0, 100});
    v("ba_thread", ba_thread,
      "the local bundle adjustment on its own thread, applied at the next keyframe (faster, "
      "less robust)");
    v("max_skipped_frames", max_skipped_frames,
      "failed frames skipped in a row (tracked from the last good one) before tracking is lost",
      config::Range{0, 100});
    v("max_rotation_jump_deg", max_rotation_jump_deg,
      "a pose this far (degrees) from the motion model's is wrong: its frame is skipped",
      config::Range{1.0, 180.0});
    v("relocalisation_features", relocalisation_features, "corners of a lost frame",
      config::Range{100, 20000});
    v("min_relocalisation_inliers", min_relocalisation_inliers,
      "PnP inliers that accept a relocalisation", config::Range{6, 10000});
  }
  Status Validate() const { return config::CheckDeclared(*this); }
};

enum class TrackingState { kInitialising, kTracking, kLost, kRelocalised };
std::string_view TrackingStateName(TrackingState state);

struct TrackResult {
  TrackingState state = TrackingState::kInitialising;
  /// Valid when has_pose: states kTracking and kRelocalised.
  Rigid3d world_from_camera;
  bool has_pose = false;
  int tracks = 0;         // feature tracks alive in this frame
  int inliers = 0;        // map points kept by PnP (triangulated ones, at initialisation)
  int map_points = 0;     // in the map
  int keyframes = 0;      // stored
  bool keyframe = false;  // this frame became one
  /// inliers / candidates, in [0, 1]: how well the pose is supported.
  double quality = 0;
  /// At a keyframe: the map points its tracks carry, in the tracker's frame, after the local
  /// bundle adjustment (what the scale's floor check looks at: scale_estimator.h).
  std::vector<Eigen::Vector3d> keyframe_points;
};

class MonocularTracker {
 public:
  /// The camera of the (undistorted) frames.
  explicit MonocularTracker(const PinholeCamera& camera, const TrackerOptions& options = {});
  ~MonocularTracker();
  MonocularTracker(const MonocularTracker&) = delete;
  MonocularTracker& operator=(const MonocularTracker&) = delete;

  /// The frame's pose. `exclude` (optional, the image's size): pixels where no feature is
  /// taken (people). InvalidArgument for an image or a mask not of the camera's size.
  StatusOr<TrackResult> Track(const ColorImage& image, const Mask* exclude = nullptr);

  const PinholeCamera& camera() const { return camera_; }

 private:
  struct State;
  PinholeCamera camera_;
  TrackerOptions options_;
  std::unique_ptr<State> state_;
};

}  // namespace hybridmap::tracking
