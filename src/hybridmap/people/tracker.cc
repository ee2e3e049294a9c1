#include "hybridmap/people/tracker.h"

#include <algorithm>
#include <string>

namespace hybridmap::people {
namespace {

// Indices of the two hips (or of a single mid-hip keypoint twice) in each keypoint set.
std::pair<int, int> Hips(KeypointSetId set) {
  switch (set) {
    case KeypointSetId::kCoco17:
      return {coco17::kLeftHip, coco17::kRightHip};
    case KeypointSetId::kBlazePose33:
      return {23, 24};
    case KeypointSetId::kSmpl24:
      return {0, 0};  // pelvis
    case KeypointSetId::kLcrNet15:
    case KeypointSetId::kXNect19:
      return {14, 14};  // MidHip
  }
  return {-1, -1};
}

}  // namespace

Status SkeletonTrackerOptions::Validate() const {
  if (!(max_match_distance_m > 0.0)) {
    return InvalidArgumentError("max_match_distance_m must be > 0, got " +
                                std::to_string(max_match_distance_m));
  }
  if (!(gate_growth_mps >= 0.0)) {
    return InvalidArgumentError("gate_growth_mps must be >= 0, got " +
                                std::to_string(gate_growth_mps));
  }
  if (!(max_prediction_s >= 0.0)) {
    return InvalidArgumentError("max_prediction_s must be >= 0, got " +
                                std::to_string(max_prediction_s));
  }
  if (!(max_missed_s >= 0.0)) {
    return InvalidArgumentError("max_missed_s must be >= 0, got " + std::to_string(max_missed_s));
  }
  if (!(velocity_smoothing >= 0.0 && velocity_smoothing <= 1.0)) {
    return InvalidArgumentError("velocity_smoothing must be in [0, 1], got " +
                                std::to_string(velocity_smoothing));
  }
  return Status::Ok();
}

std::optional<Eigen::Vector3d> SkeletonRoot(const Skeleton& skeleton) {
  const int n = static_cast<int>(skeleton.points_world.size());
  if (static_cast<int>(skeleton.scores.size()) != n) return std::nullopt;
  const auto [a, b] = Hips(skeleton.keypoint_set);
  if (a >= 0 && b < n && skeleton.scores[a] > 0.0f && skeleton.scores[b] > 0.0f) {
    return 0.5 * (skeleton.points_world[a] + skeleton.points_world[b]);
  }
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int count = 0;
  for (int k = 0; k < n; ++k) {
    if (skeleton.scores[k] > 0.0f) {
      sum += skeleton.points_world[k];
      ++count;
    }
  }
  if (count == 0) return std::nullopt;
  return sum / count;
}

SkeletonTracker::SkeletonTracker(const SkeletonTrackerOptions& options) : options_(options) {
  HM_CHECK(options_.Validate().ok()) << options_.Validate().ToString();
}

void SkeletonTracker::Update(double timestamp_s, std::vector<Skeleton>* skeletons) {
  // Drop stale tracks.
  std::erase_if(
      tracks_, [&](const Track& t) { return timestamp_s - t.last_seen_s > options_.max_missed_s; });
  std::vector<std::optional<Eigen::Vector3d>> roots;
  for (const Skeleton& s : *skeletons) roots.push_back(SkeletonRoot(s));
  struct Pair {
    double distance;
    size_t skeleton, track;
  };
  std::vector<Pair> pairs;
  for (size_t s = 0; s < roots.size(); ++s) {
    if (!roots[s]) continue;
    for (size_t t = 0; t < tracks_.size(); ++t) {
      const Track& track = tracks_[t];
      const double unseen_s = timestamp_s - track.last_seen_s;
      const Eigen::Vector3d predicted =
          track.root + track.velocity * std::min(unseen_s, options_.max_prediction_s);
      const double d = (*roots[s] - predicted).norm();
      const double gate = options_.max_match_distance_m + options_.gate_growth_mps * unseen_s;
      if (d <= gate) pairs.push_back({d, s, t});
    }
  }
  std::sort(pairs.begin(), pairs.end(),
            [](const Pair& a, const Pair& b) { return a.distance < b.distance; });
  std::vector<bool> skeleton_done(skeletons->size(), false), track_done(tracks_.size(), false);
  for (const Pair& p : pairs) {
    if (skeleton_done[p.skeleton] || track_done[p.track]) continue;
    skeleton_done[p.skeleton] = track_done[p.track] = true;
    Track& track = tracks_[p.track];
    const double dt = timestamp_s - track.last_seen_s;
    if (dt > 1e-6) {
      const Eigen::Vector3d v = (*roots[p.skeleton] - track.root) / dt;
      track.velocity = track.has_velocity ? options_.velocity_smoothing * v +
                                                (1.0 - options_.velocity_smoothing) * track.velocity
                                          : v;
      track.has_velocity = true;
    }
    track.root = *roots[p.skeleton];
    track.last_seen_s = timestamp_s;
    (*skeletons)[p.skeleton].track_id = track.id;
  }
  for (size_t s = 0; s < skeletons->size(); ++s) {
    if (skeleton_done[s]) continue;
    if (!roots[s]) {
      (*skeletons)[s].track_id = -1;
      continue;
    }
    Track track;
    track.id = next_id_++;
    track.root = *roots[s];
    track.last_seen_s = timestamp_s;
    tracks_.push_back(track);
    (*skeletons)[s].track_id = track.id;
  }
}

}  // namespace hybridmap::people
