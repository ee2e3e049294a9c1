#include "hybridmap/tracking/monocular_tracker.h"

#include <fmt/format.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <future>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <optional>
#include <utility>

#include "hybridmap/tracking/bundle_adjustment.h"

namespace hybridmap::tracking {

std::string_view TrackingStateName(TrackingState state) {
  switch (state) {
    case TrackingState::kInitialising:
      return "initialising";
    case TrackingState::kTracking:
      return "tracking";
    case TrackingState::kLost:
      return "lost";
    case TrackingState::kRelocalised:
      return "relocalised";
  }
  return "unknown";
}

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
// Observations a bundle adjustment leaves with a larger error (pixels) are dropped.
constexpr double kBaOutlierPx = 4.0;
// With ba_thread, the bundle adjustment goes to its own thread only for a keyframe this many
// frames or more after the last: keyframes closer together mean fast motion, where the frames
// until the next keyframe need the adjusted map.
constexpr int kMinFramesForBaThread = 3;
// A relocalised pose turned further than this (degrees) from the keyframe it matched is a
// chance fit.
constexpr double kMaxRelocalisationTurnDeg = 45.0;
// Relocalisation searches at most this many keyframes, the newest first.
constexpr int kRelocalisationKeyframes = 40;

// A corner followed from frame to frame.
struct FeatureTrack {
  cv::Point2f pixel;  // in the newest frame
  int point = -1;     // its map point, or -1
  // The keyframes that saw it, oldest first, and where.
  std::vector<std::pair<int, cv::Point2f>> seen;
};

struct MapPoint {
  Eigen::Vector3d position;
  bool bad = false;
};

struct Observation {
  int point = 0;
  Eigen::Vector2d pixel;
};

struct Keyframe {
  Rigid3d world_from_camera;
  std::vector<Observation> observations;
  // For relocalisation: ORB descriptors at the keyframe's map points.
  cv::Mat descriptors;
  std::vector<int> descriptor_point;
  // The image pyramid, while in the local window: its points are found again from it.
  std::vector<cv::Mat> pyramid;
};

// A local bundle adjustment: prepared from the map on the tracking thread, solved on its own
// copy (on the bundle adjustment's thread, or in place), applied back to the map.
struct LocalBa {
  BaProblem problem;
  std::vector<int> keyframe_of;  // the problem's cameras' keyframes
  std::vector<int> point_ids;    // the problem's points' map points
  std::vector<double> errors;    // the observations' reprojection errors once solved
  bool solved = false;
};

Eigen::Vector2d ToEigen(const cv::Point2f& p) { return {p.x, p.y}; }

// Rigid3d (world_from_camera) to OpenCV's rvec/tvec (camera_from_world), and back.
void ToRvecTvec(const Rigid3d& world_from_camera, cv::Mat* rvec, cv::Mat* tvec) {
  const Rigid3d c = world_from_camera.Inverse();
  cv::Mat r;
  cv::eigen2cv(Eigen::Matrix3d(c.RotationMatrix()), r);
  cv::Rodrigues(r, *rvec);
  cv::eigen2cv(Eigen::Vector3d(c.translation()), *tvec);
}

Rigid3d FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  cv::cv2eigen(r, rotation);
  cv::cv2eigen(tvec, translation);
  return Rigid3d(rotation, translation).Inverse();
}

// OpenCV's camera1_from_camera0 (r, t) as world_from_camera1 with camera 0 the world.
Rigid3d FromRt(const cv::Mat& r, const cv::Mat& t) {
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  cv::cv2eigen(r, rotation);
  cv::cv2eigen(t, translation);
  return Rigid3d(rotation, translation).Inverse();
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * kRadToDeg;
}

// The point seen at `ua` from world_from_a and at `ub` from world_from_b (linear triangulation),
// when it lies in front of both, reprojects within `max_error_px` in both and its rays meet at
// `min_parallax_deg` or more.
std::optional<Eigen::Vector3d> TriangulatePoint(const PinholeCamera& camera,
                                                const Rigid3d& world_from_a,
                                                const Rigid3d& world_from_b,
                                                const Eigen::Vector2d& ua,
                                                const Eigen::Vector2d& ub, double max_error_px,
                                                double min_parallax_deg) {
  const Rigid3d a_from_world = world_from_a.Inverse(), b_from_world = world_from_b.Inverse();
  const auto rows = [&](const Rigid3d& c_from_world, const Eigen::Vector2d& u,
                        Eigen::Matrix<double, 4, 4>* a, int row) {
    Eigen::Matrix<double, 3, 4> p;
    p.leftCols<3>() = c_from_world.RotationMatrix();
    p.col(3) = c_from_world.translation();
    const double x = (u.x() - camera.cx) / camera.fx, y = (u.y() - camera.cy) / camera.fy;
    a->row(row) = x * p.row(2) - p.row(0);
    a->row(row + 1) = y * p.row(2) - p.row(1);
  };
  Eigen::Matrix<double, 4, 4> a;
  rows(a_from_world, ua, &a, 0);
  rows(b_from_world, ub, &a, 2);
  const Eigen::JacobiSVD<Eigen::Matrix<double, 4, 4>> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h.w()) < 1e-12) return std::nullopt;
  const Eigen::Vector3d x = h.head<3>() / h.w();
  if (!x.allFinite()) return std::nullopt;
  const Eigen::Vector3d xa = a_from_world * x, xb = b_from_world * x;
  if (xa.z() <= 1e-6 || xb.z() <= 1e-6) return std::nullopt;
  if ((camera.Project(xa) - ua).norm() > max_error_px ||
      (camera.Project(xb) - ub).norm() > max_error_px)
    return std::nullopt;
  if (AngleDeg(x - world_from_a.translation(), x - world_from_b.translation()) < min_parallax_deg)
    return std::nullopt;
  return x;
}

}  // namespace

struct MonocularTracker::State {
  cv::Ptr<cv::ORB> orb;
  cv::BFMatcher matcher{cv::NORM_HAMMING};
  cv::Mat k;  // intrinsics
  TrackingState state = TrackingState::kInitialising;
  std::vector<cv::Mat> previous_pyramid;
  std::vector<FeatureTrack> tracks;
  // Initialisation: the reference view (keyframe 0 to be) and the previous frame's candidate
  // pose against it (accepted only when two frames in a row agree on the motion).
  cv::Mat reference_grey, reference_allowed;
  std::optional<Rigid3d> previous_candidate;
  std::vector<MapPoint> points;
  std::vector<Keyframe> keyframes;
  Rigid3d last_pose, velocity;  // velocity: previous_from_last motion (world_from_camera form)
  int frames_since_keyframe = 0;
  int keyframe_tracked = 0;  // map points the last keyframe tracked
  int skipped = 0;           // frames skipped since the last pose
  // The last keyframe's bundle adjustment while it is solved on its own thread, and that
  // keyframe's pose when it was prepared.
  std::future<LocalBa> pending_ba;
  Rigid3d pending_ba_pose;
};

MonocularTracker::MonocularTracker(const PinholeCamera& camera, const TrackerOptions& options)
    : camera_(camera), options_(options), state_(std::make_unique<State>()) {
  state_->orb = cv::ORB::create(options.relocalisation_features);
  state_->k = (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
}

MonocularTracker::~MonocularTracker() = default;

namespace {

// 255 where features may be: not on the people, nor within a margin of them (their outline
// gives corners that move with them).
cv::Mat AllowedMask(const Mask* exclude, int width, int height) {
  cv::Mat allowed(height, width, CV_8UC1, cv::Scalar(255));
  if (exclude == nullptr) return allowed;
  for (int y = 0; y < height; ++y) {
    const std::uint8_t* e = exclude->Row(y);
    std::uint8_t* m = allowed.ptr<std::uint8_t>(y);
    for (int x = 0; x < width; ++x) m[x] = e[x] ? 0 : 255;
  }
  cv::erode(allowed, allowed, cv::Mat(), cv::Point(-1, -1), 4);
  return allowed;
}

// New corners where the grid's cells have fewer tracks than their share; each new track saw
// keyframe `keyframe` (when >= 0) at its pixel.
void AddCorners(const cv::Mat& grey, const cv::Mat& allowed, const TrackerOptions& options,
                int keyframe, std::vector<FeatureTrack>* tracks) {
  const int cells = options.grid_columns * options.grid_rows;
  const int quota = (options.max_features + cells - 1) / cells;
  const auto cell_of = [&](const cv::Point2f& p) {
    const int cx = std::clamp(static_cast<int>(p.x * options.grid_columns / grey.cols), 0,
                              options.grid_columns - 1);
    const int cy =
        std::clamp(static_cast<int>(p.y * options.grid_rows / grey.rows), 0, options.grid_rows - 1);
    return cy * options.grid_columns + cx;
  };
  std::vector<int> count(static_cast<size_t>(cells), 0);
  cv::Mat mask = allowed.clone();
  const int radius = static_cast<int>(std::lround(options.min_feature_distance_px));
  for (const FeatureTrack& t : *tracks) {
    ++count[static_cast<size_t>(cell_of(t.pixel))];
    cv::circle(mask, t.pixel, radius, cv::Scalar(0), -1);
  }
  int total = static_cast<int>(tracks->size());
  if (total >= options.max_features) return;
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(grey, corners, 4 * options.max_features, options.corner_quality,
                          options.min_feature_distance_px, mask, 3, false);
  // Each cell up to its share first, the strongest corners first; then the best of the rest,
  // wherever they are (a plain wall's cells leave their share to the textured ones).
  std::vector<bool> taken(corners.size(), false);
  for (const bool spread : {true, false}) {
    for (size_t i = 0; i < corners.size() && total < options.max_features; ++i) {
      if (taken[i]) continue;
      int& n = count[static_cast<size_t>(cell_of(corners[i]))];
      if (spread && n >= quota) continue;
      ++n;
      ++total;
      taken[i] = true;
      FeatureTrack t;
      t.pixel = corners[i];
      if (keyframe >= 0) t.seen.emplace_back(keyframe, corners[i]);
      tracks->push_back(std::move(t));
    }
  }
}

// Follows the tracks from the previous pyramid to this one, starting at `guess` (one per
// track); keeps those that come back to where they started (forward-backward check), stay in
// the image and off the excluded pixels.
void FollowTracks(const std::vector<cv::Mat>& previous, const std::vector<cv::Mat>& current,
                  const std::vector<cv::Point2f>& guess, const cv::Mat& allowed,
                  const TrackerOptions& options, std::vector<FeatureTrack>* tracks) {
  if (tracks->empty()) return;
  std::vector<cv::Point2f> from, to = guess, back;
  for (const FeatureTrack& t : *tracks) from.push_back(t.pixel);
  back = from;
  std::vector<std::uint8_t> status, status_back;
  std::vector<float> error;
  const cv::Size window(options.flow_window, options.flow_window);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  cv::calcOpticalFlowPyrLK(previous, current, from, to, status, error, window, options.flow_levels,
                           criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
  cv::calcOpticalFlowPyrLK(current, previous, to, back, status_back, error, window,
                           options.flow_levels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
  const double max2 = options.max_flow_error_px * options.max_flow_error_px;
  size_t kept = 0;
  for (size_t i = 0; i < tracks->size(); ++i) {
    const cv::Point2f& p = to[i];
    const cv::Point2f d = back[i] - from[i];
    if (!status[i] || !status_back[i] || d.dot(d) > max2) continue;
    if (p.x < 1 || p.y < 1 || p.x > allowed.cols - 2 || p.y > allowed.rows - 2) continue;
    if (!allowed.at<std::uint8_t>(static_cast<int>(p.y), static_cast<int>(p.x))) continue;
    FeatureTrack& t = (*tracks)[kept++];
    if (&t != &(*tracks)[i]) t = std::move((*tracks)[i]);
    t.pixel = p;
  }
  tracks->resize(kept);
}

// ORB descriptors at given places (keypoints of `grey`'s full resolution, upright, ORB's
// patch): where the tracks are at a keyframe, and at the corners of a lost frame, found by the
// tracker's own detector so that the two sides find the same places. Keypoints too near the
// border are dropped (ORB's compute); `class_id` stays with each.
cv::Mat DescribeAt(cv::ORB& orb, const cv::Mat& grey, std::vector<cv::KeyPoint>* keypoints) {
  for (cv::KeyPoint& k : *keypoints) {
    k.size = 31.0f;
    k.angle = 0.0f;
    k.octave = 0;
  }
  cv::Mat descriptors;
  orb.compute(grey, *keypoints, descriptors);
  return descriptors;
}

// The keyframe's descriptors for relocalisation: one at each track with a map point.
void DescribeKeyframe(cv::ORB& orb, const cv::Mat& grey, const std::vector<FeatureTrack>& tracks,
                      const std::vector<MapPoint>& points, Keyframe* keyframe) {
  std::vector<cv::KeyPoint> keypoints;
  for (const FeatureTrack& t : tracks) {
    if (t.point < 0 || points[static_cast<size_t>(t.point)].bad) continue;
    cv::KeyPoint k;
    k.pt = t.pixel;
    k.class_id = t.point;
    keypoints.push_back(k);
  }
  keyframe->descriptors = DescribeAt(orb, grey, &keypoints);
  keyframe->descriptor_point.clear();
  for (const cv::KeyPoint& k : keypoints) keyframe->descriptor_point.push_back(k.class_id);
}

// The last `window` keyframes and the points they see move; the other keyframes that see
// those points hold still, and with none of them the window's oldest two (the gauge, scale
// included).
LocalBa PrepareLocalBa(const TrackerOptions& options, const std::vector<Keyframe>& keyframes,
                       const std::vector<MapPoint>& points) {
  LocalBa job;
  BaProblem& problem = job.problem;
  const int n = static_cast<int>(keyframes.size());
  const int first = std::max(0, n - options.local_keyframes);
  std::vector<int> point_index(points.size(), -1);
  for (int k = first; k < n; ++k) {
    for (const Observation& o : keyframes[static_cast<size_t>(k)].observations) {
      if (points[static_cast<size_t>(o.point)].bad) continue;
      if (point_index[static_cast<size_t>(o.point)] < 0) {
        point_index[static_cast<size_t>(o.point)] = static_cast<int>(job.point_ids.size());
        job.point_ids.push_back(o.point);
        problem.points.push_back(points[static_cast<size_t>(o.point)].position);
      }
    }
  }
  std::vector<int> camera_of(static_cast<size_t>(n), -1);
  bool outside = false;
  for (int k = 0; k < n; ++k) {
    const Keyframe& kf = keyframes[static_cast<size_t>(k)];
    for (const Observation& o : kf.observations) {
      const int p = point_index[static_cast<size_t>(o.point)];
      if (p < 0) continue;
      if (camera_of[static_cast<size_t>(k)] < 0) {
        camera_of[static_cast<size_t>(k)] = static_cast<int>(job.keyframe_of.size());
        job.keyframe_of.push_back(k);
        problem.world_from_camera.push_back(kf.world_from_camera);
        problem.camera_fixed.push_back(k < first || k == 0);
        outside = outside || (k < first && k != 0);
      }
      problem.observations.push_back({camera_of[static_cast<size_t>(k)], p, o.pixel});
    }
  }
  if (!outside) {
    for (int k = first, fixed = 0; k < n && fixed < 2; ++k) {
      if (camera_of[static_cast<size_t>(k)] >= 0) {
        problem.camera_fixed[static_cast<size_t>(camera_of[static_cast<size_t>(k)])] = true;
        ++fixed;
      }
    }
  }
  return job;
}

void SolveLocalBa(const PinholeCamera& camera, const TrackerOptions& options, LocalBa* job) {
  if (job->problem.observations.empty() || options.ba_iterations == 0) return;
  BaOptions ba;
  ba.max_iterations = options.ba_iterations;
  if (!BundleAdjust(camera, ba, &job->problem).ok()) return;
  job->errors = ReprojectionErrors(camera, job->problem);
  job->solved = true;
}

// The solved poses and points into the map (which has not changed since the job was
// prepared). Observations left with a large error are dropped, and the points left with fewer
// than two observations marked bad.
void ApplyLocalBa(const LocalBa& job, std::vector<Keyframe>* keyframes,
                  std::vector<MapPoint>* points) {
  if (!job.solved) return;
  for (size_t c = 0; c < job.keyframe_of.size(); ++c) {
    (*keyframes)[static_cast<size_t>(job.keyframe_of[c])].world_from_camera =
        job.problem.world_from_camera[c];
  }
  std::vector<int> point_index(points->size(), -1);
  for (size_t i = 0; i < job.point_ids.size(); ++i) {
    (*points)[static_cast<size_t>(job.point_ids[i])].position = job.problem.points[i];
    point_index[static_cast<size_t>(job.point_ids[i])] = static_cast<int>(i);
  }
  std::vector<int> kept(job.point_ids.size(), 0);
  size_t e = 0;
  for (int k : job.keyframe_of) {
    std::vector<Observation>& obs = (*keyframes)[static_cast<size_t>(k)].observations;
    size_t out = 0;
    for (size_t i = 0; i < obs.size(); ++i) {
      const int p = point_index[static_cast<size_t>(obs[i].point)];
      if (p >= 0) {
        if (job.errors[e++] > kBaOutlierPx) continue;
        ++kept[static_cast<size_t>(p)];
      }
      obs[out++] = obs[i];
    }
    obs.resize(out);
  }
  for (size_t i = 0; i < job.point_ids.size(); ++i) {
    if (kept[i] < 2) (*points)[static_cast<size_t>(job.point_ids[i])].bad = true;
  }
}

// The tracks whose map points a bundle adjustment found bad end.
void DropBadTracks(const std::vector<MapPoint>& points, std::vector<FeatureTrack>* tracks) {
  tracks->erase(std::remove_if(tracks->begin(), tracks->end(),
                               [&](const FeatureTrack& t) {
                                 return t.point >= 0 && points[static_cast<size_t>(t.point)].bad;
                               }),
                tracks->end());
}

void LocalBundleAdjust(const PinholeCamera& camera, const TrackerOptions& options,
                       std::vector<Keyframe>* keyframes, std::vector<MapPoint>* points) {
  LocalBa job = PrepareLocalBa(options, *keyframes, *points);
  SolveLocalBa(camera, options, &job);
  ApplyLocalBa(job, keyframes, points);
}

// Map points of the recent keyframes that no track follows any more, found again in this frame:
// each followed by optical flow from the newest window keyframe that saw it, starting at its
// projection with the frame's pose, and kept when the flow comes back (forward-backward) and
// lands near the projection. Each found point starts a track. Returns how many were found.
int RecoverPoints(const std::vector<cv::Mat>& pyramid, const cv::Mat& allowed,
                  const PinholeCamera& camera, const Rigid3d& world_from_camera,
                  const std::vector<Keyframe>& keyframes, const std::vector<MapPoint>& points,
                  const TrackerOptions& options, std::vector<FeatureTrack>* tracks) {
  std::vector<bool> taken(points.size(), false);
  for (const FeatureTrack& t : *tracks) {
    if (t.point >= 0) taken[static_cast<size_t>(t.point)] = true;
  }
  const Rigid3d camera_from_world = world_from_camera.Inverse();
  const int n = static_cast<int>(keyframes.size());
  const cv::Size window(options.flow_window, options.flow_window);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  const double max_flow2 = options.max_flow_error_px * options.max_flow_error_px;
  const double max_offset = 2.0 * options.ransac_threshold_px;
  int found = 0;
  for (int k = n - 1; k >= std::max(0, n - options.local_keyframes); --k) {
    const Keyframe& kf = keyframes[static_cast<size_t>(k)];
    if (kf.pyramid.empty()) continue;
    std::vector<cv::Point2f> from, to;
    std::vector<int> which;
    for (const Observation& o : kf.observations) {
      if (taken[static_cast<size_t>(o.point)] || points[static_cast<size_t>(o.point)].bad) continue;
      taken[static_cast<size_t>(o.point)] = true;  // from the newest keyframe that saw it
      const Eigen::Vector3d xc = camera_from_world * points[static_cast<size_t>(o.point)].position;
      if (xc.z() <= 1e-6) continue;
      const Eigen::Vector2d u = camera.Project(xc);
      if (u.x() < 2 || u.y() < 2 || u.x() >= allowed.cols - 2 || u.y() >= allowed.rows - 2)
        continue;
      from.emplace_back(static_cast<float>(o.pixel.x()), static_cast<float>(o.pixel.y()));
      to.emplace_back(static_cast<float>(u.x()), static_cast<float>(u.y()));
      which.push_back(o.point);
    }
    if (from.empty()) continue;
    const std::vector<cv::Point2f> projected = to;
    std::vector<cv::Point2f> back = from;
    std::vector<std::uint8_t> status, status_back;
    std::vector<float> error;
    cv::calcOpticalFlowPyrLK(kf.pyramid, pyramid, from, to, status, error, window,
                             options.flow_levels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
    cv::calcOpticalFlowPyrLK(pyramid, kf.pyramid, to, back, status_back, error, window,
                             options.flow_levels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
    for (size_t i = 0; i < from.size(); ++i) {
      const cv::Point2f d = back[i] - from[i], off = to[i] - projected[i];
      if (!status[i] || !status_back[i] || d.dot(d) > max_flow2) continue;
      if (std::sqrt(off.dot(off)) > max_offset) continue;
      const cv::Point2f& p = to[i];
      if (p.x < 1 || p.y < 1 || p.x > allowed.cols - 2 || p.y > allowed.rows - 2) continue;
      if (!allowed.at<std::uint8_t>(static_cast<int>(p.y), static_cast<int>(p.x))) continue;
      FeatureTrack t;
      t.pixel = p;
      t.point = which[i];
      tracks->push_back(std::move(t));
      ++found;
    }
  }
  return found;
}

}  // namespace

StatusOr<TrackResult> MonocularTracker::Track(const ColorImage& image, const Mask* exclude) {
  if (image.width() != camera_.width || image.height() != camera_.height) {
    return InvalidArgumentError(fmt::format("tracker: the image is {}x{}, the camera {}x{}",
                                            image.width(), image.height(), camera_.width,
                                            camera_.height));
  }
  if (exclude != nullptr &&
      (exclude->width() != image.width() || exclude->height() != image.height())) {
    return InvalidArgumentError(fmt::format("tracker: the exclusion mask is {}x{}, the image {}x{}",
                                            exclude->width(), exclude->height(), image.width(),
                                            image.height()));
  }
  State& s = *state_;
  const cv::Mat rgb(image.height(), image.width(), CV_8UC3, const_cast<Rgb8*>(image.data()));
  cv::Mat grey;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  std::vector<cv::Mat> pyramid;
  const cv::Size window(options_.flow_window, options_.flow_window);
  cv::buildOpticalFlowPyramid(grey, pyramid, window, options_.flow_levels);
  const cv::Mat allowed = AllowedMask(exclude, image.width(), image.height());
  const bool first_frame = s.previous_pyramid.empty();
  TrackResult result;

  // Where each track should be: the map point's projection or, for tracks without one, the
  // predicted rotation's homography (no prediction before tracking starts).
  const bool tracking =
      s.state == TrackingState::kTracking || s.state == TrackingState::kRelocalised;
  // The motion model, over the frames skipped since the last pose too.
  Rigid3d predicted = s.last_pose * s.velocity;
  for (int k = 0; k < s.skipped; ++k) predicted = predicted * s.velocity;
  // The tracks as they were, for a frame that fails and is skipped.
  std::vector<FeatureTrack> before;
  if (tracking) before = s.tracks;
  if (!first_frame) {
    std::vector<cv::Point2f> guess;
    const Rigid3d camera_from_world = predicted.Inverse();
    const Rigid3d current_from_previous = camera_from_world * s.last_pose;
    // Tracks without a point are taken at the scene's median depth.
    double depth = 0;
    if (tracking) {
      std::vector<double> depths;
      const Rigid3d previous_from_world = s.last_pose.Inverse();
      for (const FeatureTrack& t : s.tracks) {
        if (t.point < 0) continue;
        const double z =
            (previous_from_world * s.points[static_cast<size_t>(t.point)].position).z();
        if (z > 0) depths.push_back(z);
      }
      if (!depths.empty()) {
        std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
        depth = depths[depths.size() / 2];
      }
    }
    for (const FeatureTrack& t : s.tracks) {
      Eigen::Vector2d u = ToEigen(t.pixel);
      if (tracking) {
        bool projected = false;
        if (t.point >= 0) {
          const Eigen::Vector3d xc =
              camera_from_world * s.points[static_cast<size_t>(t.point)].position;
          if (xc.z() > 1e-6) {
            u = camera_.Project(xc);
            projected = true;
          }
        }
        if (!projected) {
          const Eigen::Vector3d x =
              current_from_previous.rotation() *
                  camera_.Unproject(u.x(), u.y(), depth > 0 ? depth : 1.0) +
              (depth > 0 ? current_from_previous.translation() : Eigen::Vector3d::Zero());
          if (x.z() > 1e-6) u = camera_.Project(x);
        }
        if (!u.allFinite() || (u - ToEigen(t.pixel)).norm() > 0.5 * camera_.width)
          u = ToEigen(t.pixel);
      }
      guess.emplace_back(static_cast<float>(u.x()), static_cast<float>(u.y()));
    }
    FollowTracks(s.previous_pyramid, pyramid, guess, allowed, options_, &s.tracks);
  }
  // The pyramid the next frame's tracks start from (kept back when this frame is skipped).
  const auto keep_pyramid = [&] { s.previous_pyramid = std::move(pyramid); };
  result.tracks = static_cast<int>(s.tracks.size());

  const auto keyframe_result = [&](TrackResult* r) {
    r->map_points = 0;
    for (const MapPoint& p : s.points) r->map_points += p.bad ? 0 : 1;
    r->keyframes = static_cast<int>(s.keyframes.size());
  };
  const auto keyframe_points = [&](TrackResult* r) {
    for (const FeatureTrack& t : s.tracks) {
      if (t.point >= 0 && !s.points[static_cast<size_t>(t.point)].bad)
        r->keyframe_points.push_back(s.points[static_cast<size_t>(t.point)].position);
    }
  };

  // Initialisation: a reference view, then the first later frame whose motion from it is
  // well determined.
  if (s.state == TrackingState::kInitialising) {
    keep_pyramid();
    result.state = TrackingState::kInitialising;
    const auto restart = [&] {
      s.tracks.clear();
      AddCorners(grey, allowed, options_, 0, &s.tracks);
      s.reference_grey = grey.clone();
      s.reference_allowed = allowed.clone();
      s.previous_candidate.reset();
      result.tracks = static_cast<int>(s.tracks.size());
    };
    if (first_frame || static_cast<int>(s.tracks.size()) < options_.min_init_tracks) {
      restart();
      return result;
    }
    std::vector<cv::Point2f> p0, p1;
    for (const FeatureTrack& t : s.tracks) {
      p0.push_back(t.seen.front().second);
      p1.push_back(t.pixel);
    }
    cv::Mat e_inliers, h_inliers;
    const cv::Mat e = cv::findEssentialMat(p0, p1, s.k, cv::RANSAC, 0.999, 1.0, e_inliers);
    const cv::Mat h = cv::findHomography(p0, p1, cv::RANSAC, 2.0, h_inliers);
    if (e.empty() || e.rows != 3) return result;
    const int e_count = cv::countNonZero(e_inliers);
    const int h_count = h.empty() ? 0 : cv::countNonZero(h_inliers);
    // Candidate poses of the second view (camera1_from_camera0).
    std::vector<std::pair<cv::Mat, cv::Mat>> candidates;
    cv::Mat inliers;
    if (h_count > 0 && static_cast<double>(h_count) / (h_count + e_count) > 0.45) {
      std::vector<cv::Mat> rs, ts, ns;
      cv::decomposeHomographyMat(h, s.k, rs, ts, ns);
      for (size_t i = 0; i < rs.size(); ++i) candidates.emplace_back(rs[i], ts[i]);
      inliers = h_inliers;
    } else {
      cv::Mat r, t;
      cv::recoverPose(e, p0, p1, s.k, r, t, e_inliers);
      candidates.emplace_back(r, t);
      inliers = e_inliers;
    }
    // The candidate that puts the most inliers in front, with some parallax.
    int best_count = 0, second_count = 0;
    Rigid3d best_pose;
    std::vector<std::optional<Eigen::Vector3d>> best_points;
    for (const auto& [r, t] : candidates) {
      const double norm = cv::norm(t);
      if (norm < 1e-9) continue;
      const Rigid3d world_from_1 = FromRt(r, t / norm);  // a unit baseline
      std::vector<std::optional<Eigen::Vector3d>> pts(s.tracks.size());
      int n = 0;
      for (size_t i = 0; i < s.tracks.size(); ++i) {
        if (!inliers.at<std::uint8_t>(static_cast<int>(i))) continue;
        pts[i] = TriangulatePoint(camera_, Rigid3d(), world_from_1, ToEigen(p0[i]), ToEigen(p1[i]),
                                  2.0 * options_.triangulation_error_px,
                                  0.5 * options_.min_triangulation_parallax_deg);
        n += pts[i].has_value();
      }
      if (n <= best_count) {
        second_count = std::max(second_count, n);
      } else {
        second_count = best_count;
        best_count = n;
        best_pose = world_from_1;
        best_points = std::move(pts);
      }
    }
    if (best_count < options_.min_init_points) return result;
    // A homography's decompositions that explain the tracks about as well as each other: the
    // motion is ambiguous yet (ORB-SLAM's test); wait for more.
    if (second_count > 0.75 * best_count) return result;
    std::vector<double> parallax;
    for (const auto& p : best_points) {
      if (p) parallax.push_back(AngleDeg(*p, *p - best_pose.translation()));
    }
    std::nth_element(parallax.begin(), parallax.begin() + parallax.size() / 2, parallax.end());
    if (parallax[parallax.size() / 2] < options_.min_init_parallax_deg) return result;
    // The translation must show: the tracks' motion left once the rotation is taken out (a
    // camera that mostly turned gives an essential matrix whose translation is noise).
    {
      const Eigen::Matrix3d r = best_pose.RotationMatrix().transpose();  // camera1_from_camera0
      std::vector<double> flow;
      for (size_t i = 0; i < p0.size(); ++i) {
        const Eigen::Vector3d ray = r * camera_.Unproject(p0[i].x, p0[i].y, 1.0);
        if (ray.z() > 1e-6) flow.push_back((camera_.Project(ray) - ToEigen(p1[i])).norm());
      }
      if (flow.empty()) return result;
      std::nth_element(flow.begin(), flow.begin() + flow.size() / 2, flow.end());
      if (flow[flow.size() / 2] < options_.min_init_translation_flow * camera_.width) return result;
    }
    // Consistency: the motion found from this frame and the one found from the frame before
    // must agree (the translation's direction, the rotation); a small baseline lets noise trade
    // rotation for translation, which two frames do not repeat alike.
    {
      const std::optional<Rigid3d> previous = s.previous_candidate;
      s.previous_candidate = best_pose;
      if (!previous) return result;
      const double direction = AngleDeg(previous->translation(), best_pose.translation());
      const double rotation =
          previous->rotation().angularDistance(best_pose.rotation()) * kRadToDeg;
      const double turned = best_pose.AngleRad() * kRadToDeg;
      if (direction > options_.max_init_disagreement_deg || rotation > std::max(1.0, 0.5 * turned))
        return result;
    }
    // The map: both views keyframes, the points triangulated; the RANSAC outliers' tracks end.
    s.keyframes.push_back(Keyframe{Rigid3d(), {}, {}, {}, {}});
    s.keyframes.push_back(Keyframe{best_pose, {}, {}, {}, {}});
    std::vector<FeatureTrack> kept;
    for (size_t i = 0; i < s.tracks.size(); ++i) {
      if (!inliers.at<std::uint8_t>(static_cast<int>(i))) continue;
      FeatureTrack t = std::move(s.tracks[i]);
      t.seen.emplace_back(1, t.pixel);
      if (best_points[i]) {
        t.point = static_cast<int>(s.points.size());
        s.points.push_back({*best_points[i], false});
        s.keyframes[0].observations.push_back({t.point, ToEigen(t.seen.front().second)});
        s.keyframes[1].observations.push_back({t.point, ToEigen(t.pixel)});
      }
      kept.push_back(std::move(t));
    }
    s.tracks = std::move(kept);
    LocalBundleAdjust(camera_, options_, &s.keyframes, &s.points);
    // The reference's descriptors need its corners where they were then.
    {
      std::vector<FeatureTrack> at_reference = s.tracks;
      for (FeatureTrack& t : at_reference) t.pixel = t.seen.front().second;
      DescribeKeyframe(*s.orb, s.reference_grey, at_reference, s.points, &s.keyframes[0]);
      s.reference_grey.release();
      s.reference_allowed.release();
    }
    DropBadTracks(s.points, &s.tracks);
    DescribeKeyframe(*s.orb, grey, s.tracks, s.points, &s.keyframes[1]);
    s.keyframes[1].pyramid = s.previous_pyramid;
    AddCorners(grey, allowed, options_, 1, &s.tracks);
    s.state = TrackingState::kTracking;
    s.last_pose = s.keyframes[1].world_from_camera;
    s.velocity = Rigid3d();
    s.frames_since_keyframe = 0;
    s.keyframe_tracked = best_count;
    result.state = TrackingState::kTracking;
    result.world_from_camera = s.last_pose;
    result.has_pose = true;
    result.inliers = best_count;
    result.tracks = static_cast<int>(s.tracks.size());
    result.keyframe = true;
    result.quality = static_cast<double>(best_count) / p0.size();
    keyframe_result(&result);
    keyframe_points(&result);
    return result;
  }

  // Tracking: PnP of the tracks with map points; when lost, relocalisation against keyframes.
  const bool lost = s.state == TrackingState::kLost;
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> pixels;
  std::vector<int> candidate_track;  // tracking: the track of each candidate
  std::vector<int> candidate_point;  // relocalisation: the map point of each candidate
  std::vector<cv::KeyPoint> orb_keypoints;
  if (!lost) {
    for (size_t i = 0; i < s.tracks.size(); ++i) {
      const FeatureTrack& t = s.tracks[i];
      if (t.point < 0 || s.points[static_cast<size_t>(t.point)].bad) continue;
      const Eigen::Vector3d& x = s.points[static_cast<size_t>(t.point)].position;
      object.emplace_back(x.x(), x.y(), x.z());
      pixels.emplace_back(t.pixel.x, t.pixel.y);
      candidate_track.push_back(static_cast<int>(i));
    }
  }
  const auto mark_lost = [&] {
    if (s.state == TrackingState::kTracking && s.skipped < options_.max_skipped_frames) {
      // A blurred or occluded frame: skipped, the next one tracked from the last good one.
      ++s.skipped;
      s.tracks = std::move(before);
      result.state = TrackingState::kLost;
      result.tracks = 0;
      keyframe_result(&result);
      return result;
    }
    keep_pyramid();
    s.skipped = 0;
    s.state = TrackingState::kLost;
    s.tracks.clear();
    result.state = TrackingState::kLost;
    result.tracks = 0;
    keyframe_result(&result);
    return result;
  };
  cv::Mat rvec, tvec, inlier_index;
  bool solved = false;
  if (!lost && static_cast<int>(object.size()) >= options_.min_tracked_points) {
    ToRvecTvec(predicted, &rvec, &tvec);
    solved = cv::solvePnPRansac(object, pixels, s.k, cv::Mat(), rvec, tvec, true, 100,
                                static_cast<float>(options_.ransac_threshold_px), 0.99,
                                inlier_index, cv::SOLVEPNP_ITERATIVE) &&
             inlier_index.rows >= options_.min_tracked_points;
  }
  if (!solved) {
    // Relocalisation: the frame's ORB features matched to the keyframes' points.
    object.clear();
    pixels.clear();
    // The frame's corners, by the tracks' own detector, described as the keyframes' are.
    std::vector<cv::Point2f> corners;
    cv::goodFeaturesToTrack(grey, corners, options_.relocalisation_features,
                            options_.corner_quality, options_.min_feature_distance_px, allowed, 3,
                            false);
    for (const cv::Point2f& c : corners) orb_keypoints.emplace_back(c, 31.0f);
    const cv::Mat descriptors = DescribeAt(*s.orb, grey, &orb_keypoints);
    const int newest = static_cast<int>(s.keyframes.size()) - 1;
    for (int k = newest; k >= 0 && k > newest - kRelocalisationKeyframes && !solved; --k) {
      const Keyframe& kf = s.keyframes[static_cast<size_t>(k)];
      if (kf.descriptors.empty() || descriptors.empty()) continue;
      std::vector<std::vector<cv::DMatch>> knn;
      s.matcher.knnMatch(kf.descriptors, descriptors, knn, 2);
      object.clear();
      pixels.clear();
      candidate_point.clear();
      candidate_track.clear();
      for (const auto& m : knn) {
        if (m.empty() || m[0].distance > 64) continue;
        if (m.size() > 1 && m[0].distance > 0.8 * m[1].distance) continue;
        const int p = kf.descriptor_point[static_cast<size_t>(m[0].queryIdx)];
        if (s.points[static_cast<size_t>(p)].bad) continue;
        const Eigen::Vector3d& x = s.points[static_cast<size_t>(p)].position;
        object.emplace_back(x.x(), x.y(), x.z());
        pixels.emplace_back(orb_keypoints[static_cast<size_t>(m[0].trainIdx)].pt);
        candidate_point.push_back(p);
        candidate_track.push_back(m[0].trainIdx);  // the keypoint
      }
      if (static_cast<int>(object.size()) < options_.min_relocalisation_inliers) continue;
      ToRvecTvec(kf.world_from_camera, &rvec, &tvec);
      solved = cv::solvePnPRansac(object, pixels, s.k, cv::Mat(), rvec, tvec, false, 300,
                                  static_cast<float>(2.0 * options_.ransac_threshold_px), 0.999,
                                  inlier_index, cv::SOLVEPNP_AP3P) &&
               inlier_index.rows >= options_.min_relocalisation_inliers;
      // The frame looks like this keyframe: a pose far from it (further than its points' median
      // depth, or turned more than 45 degrees) is a chance fit of a few matches.
      if (solved) {
        const Rigid3d candidate = FromRvecTvec(rvec, tvec);
        std::vector<double> depths;
        const Rigid3d keyframe_from_world = kf.world_from_camera.Inverse();
        for (const cv::Point3d& x : object) {
          const double z = (keyframe_from_world * Eigen::Vector3d(x.x, x.y, x.z)).z();
          if (z > 0) depths.push_back(z);
        }
        std::nth_element(depths.begin(), depths.begin() + depths.size() / 2, depths.end());
        const double reach = depths.empty() ? 0.0 : depths[depths.size() / 2];
        solved =
            candidate.translation().allFinite() &&
            (candidate.translation() - kf.world_from_camera.translation()).norm() <= reach &&
            candidate.rotation().angularDistance(kf.world_from_camera.rotation()) * kRadToDeg <=
                kMaxRelocalisationTurnDeg;
      }
    }
    if (!solved) return mark_lost();
  }
  std::vector<cv::Point3d> in_object;
  std::vector<cv::Point2d> in_pixels;
  std::vector<bool> is_inlier(object.size(), false);
  for (int i = 0; i < inlier_index.rows; ++i) {
    const int j = inlier_index.at<int>(i);
    in_object.push_back(object[static_cast<size_t>(j)]);
    in_pixels.push_back(pixels[static_cast<size_t>(j)]);
    is_inlier[static_cast<size_t>(j)] = true;
  }
  cv::solvePnPRefineLM(in_object, in_pixels, s.k, cv::Mat(), rvec, tvec);
  const Rigid3d pose = FromRvecTvec(rvec, tvec);
  if (!pose.translation().allFinite()) return mark_lost();
  // A pose that turned far from the motion model's in one frame is a wrong PnP solution (a
  // flipped one fits a few points too): the frame is skipped. Not after a loss, where there is
  // no motion model.
  if (!lost && predicted.rotation().angularDistance(pose.rotation()) * kRadToDeg >
                   options_.max_rotation_jump_deg)
    return mark_lost();
  const bool relocalised = !candidate_point.empty();
  keep_pyramid();
  const int skipped = s.skipped;
  s.skipped = 0;
  if (relocalised) {
    // New tracks at the inlier features, carrying their points.
    s.tracks.clear();
    for (size_t j = 0; j < object.size(); ++j) {
      if (!is_inlier[j]) continue;
      FeatureTrack t;
      t.pixel = orb_keypoints[static_cast<size_t>(candidate_track[j])].pt;
      t.point = candidate_point[j];
      s.tracks.push_back(std::move(t));
    }
    s.velocity = Rigid3d();
  } else {
    // The outliers' tracks end.
    std::vector<bool> drop(s.tracks.size(), false);
    for (size_t j = 0; j < object.size(); ++j) {
      if (!is_inlier[j]) drop[static_cast<size_t>(candidate_track[j])] = true;
    }
    size_t kept = 0;
    for (size_t i = 0; i < s.tracks.size(); ++i) {
      if (drop[i]) continue;
      if (kept != i) s.tracks[kept] = std::move(s.tracks[i]);
      ++kept;
    }
    s.tracks.resize(kept);
    s.velocity = s.last_pose.Inverse() * pose;
    if (skipped > 0) s.velocity = Rigid3d();  // the motion of several frames: start afresh
  }
  s.last_pose = pose;
  s.state = relocalised ? TrackingState::kRelocalised : TrackingState::kTracking;
  ++s.frames_since_keyframe;
  result.state = s.state;
  result.world_from_camera = pose;
  result.has_pose = true;
  result.inliers = inlier_index.rows;
  result.quality = static_cast<double>(inlier_index.rows) / object.size();

  // The tracks' median motion since the last keyframe.
  double flow = 0;
  {
    const int last = static_cast<int>(s.keyframes.size()) - 1;
    std::vector<double> moved;
    for (const FeatureTrack& t : s.tracks) {
      if (!t.seen.empty() && t.seen.back().first == last)
        moved.push_back(cv::norm(t.pixel - t.seen.back().second));
    }
    if (!moved.empty()) {
      std::nth_element(moved.begin(), moved.begin() + moved.size() / 2, moved.end());
      flow = moved[moved.size() / 2];
    }
  }
  const bool need_keyframe =
      relocalised || result.inliers < options_.keyframe_tracked_ratio * s.keyframe_tracked ||
      flow > options_.keyframe_flow * camera_.width ||
      s.frames_since_keyframe >= options_.max_frames_between_keyframes;
  if (need_keyframe) {
    // The keyframe: its observations, new points from the tracks the older keyframes saw, new
    // corners, then the local bundle adjustment.
    // The last keyframe's bundle adjustment (ba_thread) comes in first; this frame, tracked
    // against the map as it was before, moves with that keyframe.
    Rigid3d keyframe_pose = pose;
    if (s.pending_ba.valid()) {
      const LocalBa job = s.pending_ba.get();
      ApplyLocalBa(job, &s.keyframes, &s.points);
      keyframe_pose =
          s.keyframes.back().world_from_camera * s.pending_ba_pose.Inverse() * keyframe_pose;
      DropBadTracks(s.points, &s.tracks);
    }
    const int index = static_cast<int>(s.keyframes.size());
    RecoverPoints(s.previous_pyramid, allowed, camera_, keyframe_pose, s.keyframes, s.points,
                  options_, &s.tracks);
    s.keyframes.push_back(Keyframe{keyframe_pose, {}, {}, {}, {}});
    for (FeatureTrack& t : s.tracks) {
      t.seen.emplace_back(index, t.pixel);
      if (t.point >= 0) {
        s.keyframes.back().observations.push_back({t.point, ToEigen(t.pixel)});
        continue;
      }
      if (t.seen.size() < 2) continue;
      const auto& [oldest, at] = t.seen.front();
      const std::optional<Eigen::Vector3d> x = TriangulatePoint(
          camera_, s.keyframes[static_cast<size_t>(oldest)].world_from_camera, keyframe_pose,
          ToEigen(at), ToEigen(t.pixel), options_.triangulation_error_px,
          options_.min_triangulation_parallax_deg);
      if (!x) continue;
      t.point = static_cast<int>(s.points.size());
      s.points.push_back({*x, false});
      for (const auto& [k, u] : t.seen)
        s.keyframes[static_cast<size_t>(k)].observations.push_back({t.point, ToEigen(u)});
    }
    if (options_.ba_thread && index >= options_.local_keyframes &&
        s.frames_since_keyframe >= kMinFramesForBaThread) {
      // Solved while the next frames are tracked; applied at the next keyframe, whatever the
      // timing, so that a run repeats. Not while the map is young (its first window of
      // keyframes), nor when keyframes come close together (fast motion, as the HoloLens
      // keyframes).
      s.pending_ba_pose = keyframe_pose;
      s.pending_ba = std::async(std::launch::async,
                                [camera = camera_, options = options_,
                                 job = PrepareLocalBa(options_, s.keyframes, s.points)]() mutable {
                                  SolveLocalBa(camera, options, &job);
                                  return std::move(job);
                                });
    } else {
      LocalBundleAdjust(camera_, options_, &s.keyframes, &s.points);
      DropBadTracks(s.points, &s.tracks);
    }
    DescribeKeyframe(*s.orb, grey, s.tracks, s.points, &s.keyframes.back());
    s.keyframes.back().pyramid = s.previous_pyramid;
    if (index >= options_.local_keyframes)
      s.keyframes[static_cast<size_t>(index - options_.local_keyframes)].pyramid.clear();
    AddCorners(grey, allowed, options_, index, &s.tracks);
    const Rigid3d refined = s.keyframes.back().world_from_camera;
    s.last_pose = refined;
    result.world_from_camera = refined;
    s.frames_since_keyframe = 0;
    s.keyframe_tracked = result.inliers;
    result.keyframe = true;
    keyframe_points(&result);
  }
  result.tracks = static_cast<int>(s.tracks.size());
  keyframe_result(&result);
  return result;
}

}  // namespace hybridmap::tracking
