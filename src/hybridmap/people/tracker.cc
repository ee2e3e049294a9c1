#include "hybridmap/people/tracker.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "hybridmap/core/assignment.h"

namespace hybridmap::people {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
// The distance uncertainty of a skeleton measured by depth (or of an unknown source), and of
// one guessed without a figure (sd of the log).
constexpr double kMeasuredSigma = 0.03;
constexpr double kGuessedSigma = 0.2;

// A skeleton's distance uncertainty: its own, else by its placement (0: measured).
double DistanceSigma(const Skeleton& s) {
  if (s.distance_sigma > 0.0) return s.distance_sigma;
  return IsGuessed(s.placement) ? kGuessedSigma : 0.0;
}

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

// The signature's bones by keypoint name: one or two (left, right) per entry.
struct SignatureBone {
  const char* a[2];
  const char* b[2];
  int sides;
};
constexpr SignatureBone kSignatureBoneNames[kSignatureBones] = {
    {{"left_shoulder", nullptr}, {"right_shoulder", nullptr}, 1},             // shoulder width
    {{"left_hip", nullptr}, {"right_hip", nullptr}, 1},                       // hip width
    {{"left_shoulder", "right_shoulder"}, {"left_elbow", "right_elbow"}, 2},  // upper arm
    {{"left_elbow", "right_elbow"}, {"left_wrist", "right_wrist"}, 2},        // forearm
    {{"left_shoulder", "right_shoulder"}, {"left_hip", "right_hip"}, 2},      // torso side
    {{"left_hip", "right_hip"}, {"left_knee", "right_knee"}, 2},              // thigh
    {{"left_knee", "right_knee"}, {"left_ankle", "right_ankle"}, 2},          // shin
};

// Keypoint indices of each signature bone side in one set (-1 where the set lacks one).
struct SignatureIndex {
  int a[kSignatureBones][2];
  int b[kSignatureBones][2];
};

SignatureIndex MakeSignatureIndex(KeypointSetId id) {
  const KeypointSet& set = GetKeypointSet(id);
  SignatureIndex index;
  for (int k = 0; k < kSignatureBones; ++k) {
    for (int side = 0; side < 2; ++side) {
      const SignatureBone& bone = kSignatureBoneNames[k];
      index.a[k][side] = side < bone.sides ? set.Find(bone.a[side]) : -1;
      index.b[k][side] = side < bone.sides ? set.Find(bone.b[side]) : -1;
    }
  }
  return index;
}

const SignatureIndex& IndexFor(KeypointSetId id) {
  // Built once per set (static, immutable afterwards: thread-safe).
  static const SignatureIndex kIndex[] = {
      MakeSignatureIndex(KeypointSetId::kCoco17), MakeSignatureIndex(KeypointSetId::kBlazePose33),
      MakeSignatureIndex(KeypointSetId::kSmpl24), MakeSignatureIndex(KeypointSetId::kLcrNet15),
      MakeSignatureIndex(KeypointSetId::kXNect19)};
  return kIndex[static_cast<int>(id)];
}

constexpr double kMinBoneM = 0.05, kMaxBoneM = 1.2;
// What a pair is worth against leaving its skeleton and track unmatched, in gates (measured:
// 2 and 3 gave the same identity figures on the detected sims, 3 fewer switches with noisy
// ground truth; docs/evaluation/skeletons.md).
constexpr double kPairWorth = 3.0;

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
  if (!(position_smoothing > 0.0 && position_smoothing <= 1.0)) {
    return InvalidArgumentError("position_smoothing must be in (0, 1], got " +
                                std::to_string(position_smoothing));
  }
  if (!(signature_weight >= 0.0) || !std::isfinite(signature_weight)) {
    return InvalidArgumentError("signature_weight must be finite and >= 0, got " +
                                std::to_string(signature_weight));
  }
  if (!(signature_smoothing > 0.0 && signature_smoothing <= 1.0)) {
    return InvalidArgumentError("signature_smoothing must be in (0, 1], got " +
                                std::to_string(signature_smoothing));
  }
  if (!(learn_max_sigma >= 0.0) || !(size_sigma_floor > 0.0)) {
    return InvalidArgumentError("learn_max_sigma must be >= 0 and size_sigma_floor > 0, got " +
                                std::to_string(learn_max_sigma) + " and " +
                                std::to_string(size_sigma_floor));
  }
  if (rescale_min_frames < 1) {
    return InvalidArgumentError("rescale_min_frames must be >= 1, got " +
                                std::to_string(rescale_min_frames));
  }
  if (!(signature_min_score >= 0.0 && signature_min_score <= 1.0)) {
    return InvalidArgumentError("signature_min_score must be in [0, 1], got " +
                                std::to_string(signature_min_score));
  }
  if (!(appearance_weight >= 0.0) || !std::isfinite(appearance_weight)) {
    return InvalidArgumentError("appearance_weight must be finite and >= 0, got " +
                                std::to_string(appearance_weight));
  }
  if (!(appearance_smoothing > 0.0 && appearance_smoothing <= 1.0)) {
    return InvalidArgumentError("appearance_smoothing must be in (0, 1], got " +
                                std::to_string(appearance_smoothing));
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

BodySignature MeasureBodySignature(const Skeleton& skeleton, double min_score) {
  BodySignature out;
  out.fill(kNaN);
  const int n = static_cast<int>(skeleton.points_world.size());
  if (static_cast<int>(skeleton.scores.size()) != n) return out;
  const SignatureIndex& index = IndexFor(skeleton.keypoint_set);
  const auto scored = [&](int k) {
    return k >= 0 && k < n && skeleton.scores[static_cast<size_t>(k)] >= min_score &&
           skeleton.scores[static_cast<size_t>(k)] > 0.0f;
  };
  for (int bone = 0; bone < kSignatureBones; ++bone) {
    double sum = 0.0;
    int count = 0;
    for (int side = 0; side < 2; ++side) {
      const int a = index.a[bone][side], b = index.b[bone][side];
      if (!scored(a) || !scored(b)) continue;
      const double length = (skeleton.points_world[static_cast<size_t>(a)] -
                             skeleton.points_world[static_cast<size_t>(b)])
                                .norm();
      if (!(length >= kMinBoneM && length <= kMaxBoneM)) continue;
      sum += length;
      ++count;
    }
    if (count > 0) out[static_cast<size_t>(bone)] = sum / count;
  }
  return out;
}

double SignatureDifference(const BodySignature& a, const BodySignature& b) {
  double sum = 0.0;
  int count = 0;
  for (int k = 0; k < kSignatureBones; ++k) {
    if (std::isnan(a[static_cast<size_t>(k)]) || std::isnan(b[static_cast<size_t>(k)])) continue;
    sum += std::abs(a[static_cast<size_t>(k)] - b[static_cast<size_t>(k)]);
    ++count;
  }
  return count >= 2 ? sum / count : 0.0;
}

SkeletonTracker::SkeletonTracker(const SkeletonTrackerOptions& options) : options_(options) {
  HM_CHECK(options_.Validate().ok()) << options_.Validate().ToString();
}

Eigen::Vector3d SkeletonTracker::Predict(const Track& track, double timestamp_s) const {
  const double unseen_s = timestamp_s - track.last_seen_s;
  return track.root + track.velocity * std::min(unseen_s, options_.max_prediction_s);
}

void SkeletonTracker::AddToSignature(const BodySignature& measured, Track* track) const {
  for (size_t k = 0; k < measured.size(); ++k) {
    if (std::isnan(measured[k])) continue;
    const int count = ++track->signature_count[k];
    const double weight = std::max(options_.signature_smoothing, 1.0 / count);
    track->signature[k] =
        count == 1 ? measured[k] : weight * measured[k] + (1.0 - weight) * track->signature[k];
  }
}

std::optional<double> SkeletonTracker::SizeRatio(const Track& track,
                                                 const BodySignature& signature) const {
  std::vector<double> ratios;
  for (int k = 0; k < kSignatureBones; ++k) {
    if (track.measured_count[k] >= options_.rescale_min_frames && std::isfinite(signature[k]) &&
        signature[k] > 0.0) {
      ratios.push_back(track.measured[k] / signature[k]);
    }
  }
  if (ratios.size() < 2) return std::nullopt;
  std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
  const double ratio = ratios[ratios.size() / 2];
  // A factor beyond these is a wrong match or a broken skeleton, not a misjudged distance.
  if (!(ratio > 0.6 && ratio < 1.6)) return std::nullopt;
  return ratio;
}

void SkeletonTracker::AddToMeasured(const BodySignature& measured, double sigma,
                                    Track* track) const {
  if (sigma > options_.learn_max_sigma) return;
  const double w = 1.0 / std::pow(std::max(sigma, kMeasuredSigma), 2);
  bool any = false;
  for (int k = 0; k < kSignatureBones; ++k) {
    if (!std::isfinite(measured[k])) continue;
    ++track->measured_count[k];
    track->measured_weight[k] += w;
    track->measured[k] = track->measured_count[k] == 1
                             ? measured[k]
                             : track->measured[k] + (measured[k] - track->measured[k]) * w /
                                                        track->measured_weight[k];
    any = true;
  }
  if (any) track->size_weight += w;
}

std::optional<SkeletonTracker::SizeFusion> SkeletonTracker::FuseSize(const Track& track,
                                                                     const BodySignature& signature,
                                                                     double sigma) const {
  if (!(sigma > 0.0) || !options_.rescale_guessed) return std::nullopt;
  const std::optional<double> ratio = SizeRatio(track, signature);
  if (!ratio || !(track.size_weight > 0.0)) return std::nullopt;
  SizeFusion f;
  f.ratio = *ratio;
  f.track_sigma = std::max(options_.size_sigma_floor, 1.0 / std::sqrt(track.size_weight));
  const double wt = 1.0 / (f.track_sigma * f.track_sigma), ws = 1.0 / (sigma * sigma);
  f.scale = std::exp(wt / (wt + ws) * std::log(*ratio));
  f.sigma = 1.0 / std::sqrt(wt + ws);
  return f;
}

void SkeletonTracker::Update(double timestamp_s, std::vector<Skeleton>* skeletons,
                             const std::optional<Eigen::Vector3d>& camera_centre) {
  // Drop stale tracks.
  std::erase_if(
      tracks_, [&](const Track& t) { return timestamp_s - t.last_seen_s > options_.max_missed_s; });
  const size_t n = skeletons->size();
  std::vector<std::optional<Eigen::Vector3d>> roots(n);
  std::vector<BodySignature> signatures(n);
  for (size_t s = 0; s < n; ++s) {
    roots[s] = SkeletonRoot((*skeletons)[s]);
    signatures[s] = MeasureBodySignature((*skeletons)[s], options_.signature_min_score);
  }
  // Cost matrix: skeletons x tracks, +inf outside the gate (and for skeletons without a root).
  std::vector<std::vector<double>> cost(n, std::vector<double>(tracks_.size(), kInf));
  for (size_t s = 0; s < n; ++s) {
    if (!roots[s]) continue;
    const double sigma = camera_centre.has_value() ? DistanceSigma((*skeletons)[s]) : 0.0;
    for (size_t t = 0; t < tracks_.size(); ++t) {
      const Track& track = tracks_[t];
      const double unseen_s = timestamp_s - track.last_seen_s;
      // An uncertain distance is compared as the fusion with the track's size would put it.
      Eigen::Vector3d root = *roots[s];
      BodySignature signature = signatures[s];
      if (const std::optional<SizeFusion> f = FuseSize(track, signature, sigma)) {
        root = *camera_centre + f->scale * (root - *camera_centre);
        for (double& bone : signature) bone *= f->scale;
      }
      const double d = (root - Predict(track, timestamp_s)).norm();
      // The gate also widens by the skeleton's own distance uncertainty (two sigmas of its
      // distance from the camera): placed without depth, a person jitters along the ray.
      const double along = camera_centre ? 2.0 * sigma * (root - *camera_centre).norm() : 0.0;
      const double gate =
          options_.max_match_distance_m + options_.gate_growth_mps * unseen_s + along;
      if (!(d <= gate)) continue;
      // In gates: the root distance over the track's gate plus the weighted signature
      // difference over the base gate, less what the pair is worth.
      cost[s][t] = d / gate +
                   options_.signature_weight * SignatureDifference(signature, track.signature) /
                       options_.max_match_distance_m -
                   kPairWorth;
      // The clothes tell apart people whose positions do not: those placed without depth.
      if (DistanceSigma((*skeletons)[s]) > 0.0 && (*skeletons)[s].appearance && track.appearance) {
        if (const std::optional<double> a =
                AppearanceDistance(*(*skeletons)[s].appearance, *track.appearance))
          cost[s][t] += options_.appearance_weight * *a;
      }
    }
  }
  const std::vector<int> assignment =
      tracks_.empty() ? std::vector<int>(n, -1) : PartialAssignment(cost);
  const size_t old_tracks = tracks_.size();
  for (size_t s = 0; s < n; ++s) {
    Skeleton& skeleton = (*skeletons)[s];
    if (!roots[s]) {
      skeleton.track_id = -1;
      continue;
    }
    const int t = assignment[s];
    if (t < 0) {  // a new track
      Track track;
      track.id = next_id_++;
      track.root = *roots[s];
      track.last_seen_s = timestamp_s;
      track.signature.fill(kNaN);
      track.measured.fill(kNaN);
      AddToSignature(signatures[s], &track);
      AddToMeasured(signatures[s], DistanceSigma(skeleton), &track);
      track.appearance = skeleton.appearance;
      skeleton.track_id = track.id;
      track.last = skeleton;
      track.last_root = *roots[s];
      tracks_.push_back(std::move(track));
      continue;
    }
    HM_CHECK(static_cast<size_t>(t) < old_tracks);
    Track& track = tracks_[static_cast<size_t>(t)];
    // The track's size learned so far moves the skeleton; then the skeleton's own size, as
    // placed, teaches the track.
    const double own_sigma = DistanceSigma(skeleton);
    const BodySignature own_signature = signatures[s];
    const std::optional<SizeFusion> fusion =
        camera_centre ? FuseSize(track, signatures[s], own_sigma) : std::nullopt;
    if (fusion) {
      const double root_distance = (*roots[s] - *camera_centre).norm();
      for (Eigen::Vector3d& p : skeleton.points_world)
        p = *camera_centre + fusion->scale * (p - *camera_centre);
      skeleton.evidence.push_back(
          {Placement::kTrackSize, fusion->ratio * root_distance, fusion->track_sigma});
      if (fusion->track_sigma < own_sigma) skeleton.placement = Placement::kTrackSize;
      skeleton.distance_sigma = fusion->sigma;
      roots[s] = SkeletonRoot(skeleton);
      signatures[s] = MeasureBodySignature(skeleton, options_.signature_min_score);
    }
    AddToMeasured(own_signature, own_sigma, &track);
    const double dt = timestamp_s - track.last_seen_s;
    const Eigen::Vector3d predicted = Predict(track, timestamp_s);
    if (dt > 1e-6) {
      const Eigen::Vector3d v = (*roots[s] - track.root) / dt;
      // A new track starts at rest: one noisy step is no speed yet.
      track.velocity =
          options_.velocity_smoothing * v + (1.0 - options_.velocity_smoothing) * track.velocity;
    }
    track.root =
        options_.position_smoothing * *roots[s] + (1.0 - options_.position_smoothing) * predicted;
    track.last_seen_s = timestamp_s;
    AddToSignature(signatures[s], &track);
    if (skeleton.appearance) {
      if (!track.appearance) track.appearance.emplace();
      BlendAppearance(*skeleton.appearance, options_.appearance_smoothing, &*track.appearance);
    }
    skeleton.track_id = track.id;
    track.last = skeleton;
    track.last_root = *roots[s];
  }
}

std::vector<Skeleton> SkeletonTracker::Unseen(double timestamp_s, double max_unseen_s) const {
  std::vector<Skeleton> out;
  for (const Track& track : tracks_) {
    const double unseen_s = timestamp_s - track.last_seen_s;
    if (!(unseen_s > 1e-9 && unseen_s <= max_unseen_s)) continue;
    Skeleton s = track.last;
    const Eigen::Vector3d shift = Predict(track, timestamp_s) - track.last_root;
    for (Eigen::Vector3d& p : s.points_world) p += shift;
    s.unseen_s = unseen_s;
    s.image.reset();  // not seen in this frame
    out.push_back(std::move(s));
  }
  return out;
}

void AddPeopleNotNear(std::vector<Skeleton> more, double gate_m, std::vector<Skeleton>* to_mask) {
  std::vector<Eigen::Vector3d> roots;
  for (const Skeleton& s : *to_mask) {
    if (std::optional<Eigen::Vector3d> root = SkeletonRoot(s)) roots.push_back(*root);
  }
  for (Skeleton& s : more) {
    const std::optional<Eigen::Vector3d> root = SkeletonRoot(s);
    const bool near =
        root.has_value() && std::any_of(roots.begin(), roots.end(), [&](const Eigen::Vector3d& r) {
          return (r - *root).norm() < gate_m;
        });
    if (!near) to_mask->push_back(std::move(s));
  }
}

std::vector<Skeleton> TrackPeople(std::vector<DetectedPerson> found, double timestamp_s,
                                  const Eigen::Vector3d& camera_centre, double mask_unseen_s,
                                  SkeletonTracker* tracker, std::vector<Skeleton>* to_mask) {
  std::vector<Skeleton> tracked, mask_only;
  for (DetectedPerson& p : found) {
    if (!p.world.has_value()) continue;
    p.world->image = std::move(p.image);
    (p.mask_only ? mask_only : tracked).push_back(std::move(*p.world));
  }
  tracker->Update(timestamp_s, &tracked, camera_centre);
  if (to_mask != nullptr) {
    to_mask->clear();
    to_mask->insert(to_mask->end(), tracked.begin(), tracked.end());
    for (Skeleton& s : mask_only) to_mask->push_back(std::move(s));
    if (mask_unseen_s > 0.0) {
      AddPeopleNotNear(tracker->Unseen(timestamp_s, mask_unseen_s),
                       tracker->options().max_match_distance_m, to_mask);
    }
  }
  return tracked;
}

std::vector<std::vector<Skeleton>> PeopleFoundLater(const std::vector<DetectedFrame>& frames,
                                                    const SkeletonTrackerOptions& tracking,
                                                    double ahead_s) {
  std::vector<std::vector<Skeleton>> later(frames.size());
  if (!(ahead_s > 0.0)) return later;
  SkeletonTracker backwards(tracking);
  for (size_t k = frames.size(); k-- > 0;) {
    std::vector<Skeleton> to_mask;
    // Time reversed: the constant-velocity prediction runs backwards.
    TrackPeople(frames[k].people, -frames[k].timestamp_s, frames[k].camera_centre, ahead_s,
                &backwards, &to_mask);
    for (Skeleton& s : to_mask) {
      if (s.unseen_s > 0.0) later[k].push_back(std::move(s));
    }
  }
  return later;
}

}  // namespace hybridmap::people
