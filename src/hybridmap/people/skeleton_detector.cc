#include "hybridmap/people/skeleton_detector.h"

#include <algorithm>
#include <cmath>
#include <tuple>
#include <utility>

#include "hybridmap/people/ground_truth_detector.h"

namespace hybridmap::people {
namespace {

constexpr double kMaxFloorDistanceM = 20.0;
// Height of the ankle joint above the floor when standing (adult anthropometry: 7-9 cm).
constexpr double kAnkleHeightM = 0.08;
// Heights above the floor of an upright adult's (1.7 m) mid-hip (COCO hips, a few centimetres
// above the femoral heads) and mid-shoulder, standing or walking (m).
constexpr double kMidHipHeightM = 0.98, kMidShoulderHeightM = 1.40;
// ... and knees (a walking person's, knee joint centres; in the simulator 0.41-0.60 m).
constexpr double kMidKneeHeightM = 0.50;
// Rays flatter than this (sine of the angle to the horizontal, 8.6 degrees) do not place by a
// height: 5 cm off the usual height would move the person by more than 0.33 m.
constexpr double kMinSlope = 0.15;
// Keypoints this close to the image border (fraction of its height) are not taken as seen.
constexpr double kBorderFraction = 0.01;
// Ankles need more: MoveNet puts the ankles of a person whose feet are below the image on
// its bottom rows, with the scores of seen ankles (on sim flights, true ankles 50-170 px
// below a 480 px image were reported 10-20 px above its border).
constexpr double kFootBorderFraction = 0.05;
// How far a hip or shoulder may stand from its usual height for the body to count as upright.
constexpr double kUprightToleranceM = 0.3;
// A keypoint's own depth farther than this from its body's is not its own (m).
constexpr double kOwnDepthBandM = 0.35;

// Keypoint k reaches min_score away from the image border (where a model puts a body part that
// is outside the image).
bool Seen(const Skeleton2d& person, const PinholeCamera& camera, int k, double min_score,
          double border_fraction = kBorderFraction) {
  const double margin = border_fraction * camera.height;
  const Eigen::Vector2d& p = person.points_px[k];
  return person.scores[k] >= min_score && p.x() >= margin && p.y() >= margin &&
         p.x() <= camera.width - 1.0 - margin && p.y() <= camera.height - 1.0 - margin;
}

Eigen::Vector3d RayWorld(const PinholeCamera& camera, const Rigid3d& world_from_camera,
                         const Eigen::Vector2d& px) {
  return world_from_camera.rotation() * camera.Unproject(px.x(), px.y(), 1.0);
}

// Proposals whose body region is smaller than this (px) are not lifted: BlazePose needs some
// pixels, and such people are too far to place.
constexpr double kMinProposalSidePx = 24.0;
// A proposal is a known person when both its mid-hip and mid-shoulder lie within this share of
// its body radius (|k1 - k0|) of that person's (MoveNet puts every keypoint somewhere, confident
// or not, so all count).
constexpr double kSameTorsoShare = 0.35;
// A lifted proposal repeats a known person when the median distance of the keypoints that both
// hold confidently is under this share of the larger side of its keypoints' box.
constexpr double kRepeatShare = 0.15;

Skeleton2d Coco17FromBlazePose(const Skeleton2d& blazepose) {
  Skeleton2d coco;
  coco.keypoint_set = KeypointSetId::kCoco17;
  coco.score = blazepose.score;
  Eigen::AlignedBox2d box;
  for (int k = 0; k < coco17::kCount; ++k) {
    const int j = BlazePose33FromCoco17()[k];
    coco.points_px.push_back(blazepose.points_px[j]);
    coco.scores.push_back(blazepose.scores[j]);
    box.extend(blazepose.points_px[j]);
  }
  coco.box_px = {box.min().x(), box.min().y(), box.max().x(), box.max().y()};
  return coco;
}

Eigen::Vector2d Mid(const Skeleton2d& p, int a, int b) {
  return 0.5 * (p.points_px[a] + p.points_px[b]);
}

// True when a person already found has this proposal's mid-hip and mid-shoulder.
bool Explained(const PoseDetection& proposal, const std::vector<DetectedPerson>& people) {
  const double tolerance =
      kSameTorsoShare * (proposal.keypoints_px[1] - proposal.keypoints_px[0]).norm();
  for (const DetectedPerson& d : people) {
    const Skeleton2d& p = d.image;
    if (p.keypoint_set != KeypointSetId::kCoco17 ||
        static_cast<int>(p.points_px.size()) != coco17::kCount) {
      continue;
    }
    const Eigen::Vector2d hip = Mid(p, coco17::kLeftHip, coco17::kRightHip);
    const Eigen::Vector2d shoulder = Mid(p, coco17::kLeftShoulder, coco17::kRightShoulder);
    if ((hip - proposal.keypoints_px[0]).norm() < tolerance &&
        (shoulder - proposal.keypoints_px[2]).norm() < tolerance) {
      return true;
    }
  }
  return false;
}

// True when `coco` (from a proposal) lies on a person already found.
bool Repeats(const Skeleton2d& coco, const std::vector<DetectedPerson>& people, double min_score) {
  const double size = std::max(coco.box_px.width(), coco.box_px.height());
  for (const DetectedPerson& d : people) {
    const Skeleton2d& p = d.image;
    if (static_cast<int>(p.points_px.size()) != coco17::kCount) continue;
    std::vector<double> e;
    for (int k = 0; k < coco17::kCount; ++k) {
      if (coco.scores[k] >= min_score && p.scores[k] >= min_score) {
        e.push_back((coco.points_px[k] - p.points_px[k]).norm());
      }
    }
    if (e.size() < 3) continue;
    std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
    if (e[e.size() / 2] < kRepeatShare * size) return true;
  }
  return false;
}

class MoveNetDetector final : public SkeletonDetector {
 public:
  MoveNetDetector(std::unique_ptr<MoveNetMultiPose> net, std::unique_ptr<BlazePose> blazepose,
                  std::unique_ptr<BlazePoseDetector> proposer,
                  const SkeletonDetectorOptions& options)
      : net_(std::move(net)),
        blazepose_(std::move(blazepose)),
        proposer_(std::move(proposer)),
        min_keypoint_score_(options.min_keypoint_score),
        min_person_score_(options.movenet.min_person_score),
        use_depth_(options.use_depth),
        blazepose_max_people_(options.blazepose_max_people),
        blazepose_min_presence_(options.blazepose_min_presence),
        proposals_max_people_(options.proposals_max_people),
        placement_(options.placement) {}

  StatusOr<std::vector<DetectedPerson>> Detect(const DetectorFrame& frame) const override {
    if (frame.color == nullptr) return InvalidArgumentError("DetectorFrame without colour");
    if (frame.depth != nullptr && (frame.depth->width() != frame.color->width() ||
                                   frame.depth->height() != frame.color->height())) {
      return InvalidArgumentError("DetectorFrame: depth and colour differ in size");
    }
    const DepthImage* depth = use_depth_ ? frame.depth : nullptr;
    HM_ASSIGN_OR_RETURN(std::vector<Skeleton2d> people, net_->Detect(*frame.color));
    std::vector<DetectedPerson> out;
    int lifted = 0;
    for (Skeleton2d& p : people) {
      DetectedPerson d;
      d.mask_only = p.score < min_person_score_;
      if (blazepose_ != nullptr && !d.mask_only && lifted < blazepose_max_people_) {
        if (const auto roi = RoiFromCoco17(p, min_keypoint_score_)) {
          ++lifted;
          HM_ASSIGN_OR_RETURN(BlazePoseResult pose, blazepose_->Run(*frame.color, *roi));
          if (pose.presence >= blazepose_min_presence_) {
            d.world =
                PlaceMetricSkeleton(pose, *roi, frame.camera, frame.world_from_camera,
                                    frame.floor_known, depth, min_keypoint_score_, placement_);
          }
        }
      }
      if (!d.world) {
        d.world = PlaceCoco17(p, frame.camera, frame.world_from_camera, depth, frame.floor_known,
                              min_keypoint_score_);
      }
      d.image = std::move(p);
      out.push_back(std::move(d));
    }
    if (proposer_ != nullptr && blazepose_ != nullptr && proposals_max_people_ > 0) {
      HM_RETURN_IF_ERROR(AddProposedPeople(frame, depth, &out));
    }
    // The people for masks only last (MoveNet's order is by score, the proposals came after).
    std::stable_partition(out.begin(), out.end(),
                          [](const DetectedPerson& d) { return !d.mask_only; });
    return out;
  }
  KeypointSetId keypoint_set() const override {
    return blazepose_ != nullptr ? KeypointSetId::kBlazePose33 : KeypointSetId::kCoco17;
  }

 private:
  // The detector's proposals that no person in `out` explains, lifted by BlazePose, appended.
  Status AddProposedPeople(const DetectorFrame& frame, const DepthImage* depth,
                           std::vector<DetectedPerson>* out) const {
    HM_ASSIGN_OR_RETURN(std::vector<PoseDetection> proposals, proposer_->Detect(*frame.color));
    int added = 0;
    for (const PoseDetection& proposal : proposals) {
      if (added >= proposals_max_people_) break;
      const PersonRoi roi = RoiFromPoseDetection(proposal);
      if (roi.side_px < kMinProposalSidePx) continue;
      if (Explained(proposal, *out)) continue;  // by anyone, mask-only people too
      HM_ASSIGN_OR_RETURN(BlazePoseResult pose, blazepose_->Run(*frame.color, roi));
      if (pose.presence < blazepose_min_presence_) continue;
      Skeleton2d coco = Coco17FromBlazePose(pose.image);
      if (Repeats(coco, *out, min_keypoint_score_)) continue;
      DetectedPerson d;
      d.world = PlaceMetricSkeleton(pose, roi, frame.camera, frame.world_from_camera,
                                    frame.floor_known, depth, min_keypoint_score_, placement_);
      if (!d.world) {
        d.world = PlaceCoco17(coco, frame.camera, frame.world_from_camera, depth, frame.floor_known,
                              min_keypoint_score_);
      }
      d.image = std::move(coco);
      out->push_back(std::move(d));
      ++added;
    }
    return Status::Ok();
  }

  std::unique_ptr<MoveNetMultiPose> net_;
  std::unique_ptr<BlazePose> blazepose_;         // null for "movenet"
  std::unique_ptr<BlazePoseDetector> proposer_;  // null without the detector's proposals
  double min_keypoint_score_;
  double min_person_score_;  // below: mask_only
  bool use_depth_;
  int blazepose_max_people_;
  double blazepose_min_presence_;
  int proposals_max_people_;
  PlacementOptions placement_;
};

}  // namespace

Status SkeletonDetectorOptions::Validate() const {
  if (type != "movenet" && type != "movenet_blazepose" && type != "ground_truth") {
    return InvalidArgumentError("type: unknown skeleton detector '" + type +
                                "' (known: movenet, movenet_blazepose, ground_truth)");
  }
  HM_RETURN_IF_ERROR(placement.Validate());
  if (type == "ground_truth" && ground_truth_file.empty()) {
    return InvalidArgumentError("type ground_truth needs ground_truth_file (a skeletons.json)");
  }
  if (!(ground_truth_noise_m >= 0.0 && ground_truth_noise_m <= 10.0)) {
    return InvalidArgumentError("ground_truth_noise_m must be in [0, 10], got " +
                                std::to_string(ground_truth_noise_m));
  }
  if (ground_truth_min_visible < 0 || ground_truth_min_visible > 17) {
    return InvalidArgumentError("ground_truth_min_visible must be in [0, 17], got " +
                                std::to_string(ground_truth_min_visible));
  }
  if (blazepose_max_people < 0 || blazepose_max_people > 6) {
    return InvalidArgumentError("blazepose_max_people must be in [0, 6], got " +
                                std::to_string(blazepose_max_people));
  }
  if (!(blazepose_min_presence >= 0.0 && blazepose_min_presence <= 1.0)) {
    return InvalidArgumentError("blazepose_min_presence must be in [0, 1], got " +
                                std::to_string(blazepose_min_presence));
  }
  if (proposals != "movenet" && proposals != "movenet+blazepose_detector") {
    return InvalidArgumentError("proposals: unknown person proposals '" + proposals +
                                "' (known: movenet, movenet+blazepose_detector)");
  }
  if (proposals_max_people < 0 || proposals_max_people > 6) {
    return InvalidArgumentError("proposals_max_people must be in [0, 6], got " +
                                std::to_string(proposals_max_people));
  }
  HM_RETURN_IF_ERROR(blazepose_detector.Validate().WithContext("blazepose_detector"));
  if (threads < 1 || threads > 16) {
    return InvalidArgumentError("threads must be in [1, 16], got " + std::to_string(threads));
  }
  if (!(mask_min_person_score >= 0.0 && mask_min_person_score <= 1.0)) {
    return InvalidArgumentError("mask_min_person_score must be in [0, 1], got " +
                                std::to_string(mask_min_person_score));
  }
  if (!(min_keypoint_score >= 0.0 && min_keypoint_score <= 1.0)) {
    return InvalidArgumentError("min_keypoint_score must be in [0, 1], got " +
                                std::to_string(min_keypoint_score));
  }
  return movenet.Validate().WithContext("movenet");
}

StatusOr<std::unique_ptr<SkeletonDetector>> MakeSkeletonDetector(
    const SkeletonDetectorOptions& options) {
  HM_RETURN_IF_ERROR(options.Validate().WithContext("SkeletonDetectorOptions"));
  if (options.type == "ground_truth") {
    GroundTruthDetectorOptions truth;
    truth.file = options.ground_truth_file;
    truth.noise_m = options.ground_truth_noise_m;
    truth.seed = static_cast<std::uint64_t>(options.ground_truth_seed);
    truth.min_visible = options.ground_truth_min_visible;
    return MakeGroundTruthDetector(truth);
  }
  const std::filesystem::path dir =
      options.model_dir.empty() ? DefaultModelDir() : std::filesystem::path(options.model_dir);
  OnnxModelOptions runtime;
  runtime.intra_op_threads = options.threads;
  MoveNetOptions movenet = options.movenet;  // down to the people for masks only
  movenet.min_person_score = std::min(movenet.min_person_score, options.mask_min_person_score);
  HM_ASSIGN_OR_RETURN(std::unique_ptr<MoveNetMultiPose> net,
                      MoveNetMultiPose::Create(dir, movenet, runtime));
  std::unique_ptr<BlazePose> blazepose;
  std::unique_ptr<BlazePoseDetector> proposer;
  if (options.type == "movenet_blazepose") {
    HM_ASSIGN_OR_RETURN(blazepose, BlazePose::Create(dir, runtime));
    if (options.proposals == "movenet+blazepose_detector") {
      HM_ASSIGN_OR_RETURN(proposer,
                          BlazePoseDetector::Create(dir, options.blazepose_detector, runtime));
    }
  }
  return std::unique_ptr<SkeletonDetector>(
      new MoveNetDetector(std::move(net), std::move(blazepose), std::move(proposer), options));
}

std::optional<Skeleton> PlaceCoco17(const Skeleton2d& person, const PinholeCamera& camera,
                                    const Rigid3d& world_from_camera, const DepthImage* depth,
                                    bool floor_known, double min_score) {
  std::optional<Skeleton> world;
  if (depth != nullptr) world = PlaceAtDepth(person, camera, world_from_camera, *depth, min_score);
  if (!world && floor_known) world = PlaceOnFloor(person, camera, world_from_camera, min_score);
  if (world && floor_known) CompleteUpright(person, camera, min_score, &*world);
  return world;
}

std::optional<Skeleton> PlaceOnFloor(const Skeleton2d& person, const PinholeCamera& camera,
                                     const Rigid3d& world_from_camera, double min_score) {
  const int n = static_cast<int>(person.points_px.size());
  if (person.keypoint_set != KeypointSetId::kCoco17 || n != coco17::kCount) return std::nullopt;
  auto seen = [&](int k) { return Seen(person, camera, k, min_score); };
  const Eigen::Vector3d c = world_from_camera.translation();
  // A point on the person's vertical axis: where the ray of a keypoint of known height above
  // the floor reaches that height.
  auto reach = [&](const Eigen::Vector2d& px, double height) -> std::optional<Eigen::Vector3d> {
    const Eigen::Vector3d ray = RayWorld(camera, world_from_camera, px);
    if (std::abs(ray.z()) < 1e-6) return std::nullopt;
    const double t = (height - c.z()) / ray.z();
    if (t <= 0.0) return std::nullopt;
    return c + t * ray;
  };
  // The ankles seen at least `border_fraction` of the height inside the image: their mid-point
  // at the ankles' height (empty without a seen ankle; `ahead` false when the ray does not
  // reach the floor ahead of the camera).
  const int la = coco17::kLeftAnkle, ra = coco17::kRightAnkle;
  bool ahead = true;
  auto ankles = [&](double border_fraction) -> std::optional<Eigen::Vector3d> {
    const bool l = Seen(person, camera, la, min_score, border_fraction);
    const bool r = Seen(person, camera, ra, min_score, border_fraction);
    if (!l && !r) return std::nullopt;
    const Eigen::Vector2d px =
        l && r ? Eigen::Vector2d(0.5 * (person.points_px[la] + person.points_px[ra]))
               : person.points_px[l ? la : ra];
    std::optional<Eigen::Vector3d> p;
    if (c.z() > kAnkleHeightM) p = reach(px, kAnkleHeightM);
    if (!p) ahead = false;
    return p;
  };
  // Feet out of sight: an upright adult's mid-hip and mid-shoulder stand at about known
  // heights. Each seen pair gives a point on the vertical axis; a ray nearly level with its
  // height says little, so each weighs by its squared slope.
  auto heights = [&]() -> std::optional<Eigen::Vector3d> {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double weight = 0.0;
    for (const auto& [k0, k1, height] :
         {std::tuple{coco17::kLeftHip, coco17::kRightHip, kMidHipHeightM},
          std::tuple{coco17::kLeftShoulder, coco17::kRightShoulder, kMidShoulderHeightM},
          std::tuple{coco17::kLeftKnee, coco17::kRightKnee, kMidKneeHeightM}}) {
      if (!seen(k0) || !seen(k1)) continue;
      const Eigen::Vector2d px = 0.5 * (person.points_px[k0] + person.points_px[k1]);
      const Eigen::Vector3d ray = RayWorld(camera, world_from_camera, px).normalized();
      const auto p = reach(px, height);
      if (!p || std::abs(ray.z()) < kMinSlope) continue;
      const double w = ray.z() * ray.z();
      sum += w * Eigen::Vector3d(p->x(), p->y(), 0.0);
      weight += w;
    }
    if (weight <= 0.0) return std::nullopt;  // nothing of known height in view
    return Eigen::Vector3d(sum / weight);
  };
  // Ankles well inside the image first; then the heights; then ankles at the border (where the
  // model may have put feet it did not see).
  Placement how = Placement::kFeet;
  std::optional<Eigen::Vector3d> foot = ankles(kFootBorderFraction);
  if (!ahead) return std::nullopt;
  if (!foot) {
    foot = heights();
    how = Placement::kBodyHeights;
  }
  if (!foot) {
    foot = ankles(kBorderFraction);
    how = Placement::kFeet;
    if (!foot) return std::nullopt;
  }
  Eigen::Vector3d normal(foot->x() - c.x(), foot->y() - c.y(), 0.0);  // horizontal, to the person
  if (normal.norm() > kMaxFloorDistanceM) return std::nullopt;
  if (normal.norm() < 1e-3) return std::nullopt;  // straight below: the plane is undefined
  normal.normalize();
  Skeleton s;
  s.keypoint_set = person.keypoint_set;
  s.scores = person.scores;
  s.placement = how;
  const double plane = (*foot - c).dot(normal);
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d r = RayWorld(camera, world_from_camera, person.points_px[k]);
    const double denom = r.dot(normal);
    // A ray parallel to the plane (never for a keypoint of the person seen): the plane's
    // distance along the ray's own direction.
    const double tk = denom > 1e-6 ? plane / denom : plane / std::max(r.norm(), 1e-6);
    s.points_world.push_back(c + tk * r);
  }
  return s;
}

bool CompleteUpright(const Skeleton2d& person, const PinholeCamera& camera, double min_score,
                     Skeleton* skeleton) {
  if (person.keypoint_set != KeypointSetId::kCoco17 || skeleton == nullptr ||
      skeleton->keypoint_set != KeypointSetId::kCoco17 ||
      static_cast<int>(person.points_px.size()) != coco17::kCount ||
      static_cast<int>(skeleton->points_world.size()) != coco17::kCount) {
    return false;
  }
  auto seen = [&](int k) { return Seen(person, camera, k, min_score); };
  std::vector<Eigen::Vector3d>& w = skeleton->points_world;
  bool changed = false;
  // Each side's leg hangs from its hip, each arm from its shoulder, when the joint above was
  // seen at a plausible height.
  struct Chain {
    int root, joints[2];
    double root_height, heights[2];  // usual heights: of the root, and of the joints below it
  };
  const Chain chains[] = {
      {coco17::kLeftHip, {coco17::kLeftKnee, coco17::kLeftAnkle}, kMidHipHeightM, {0.50, 0.08}},
      {coco17::kRightHip, {coco17::kRightKnee, coco17::kRightAnkle}, kMidHipHeightM, {0.50, 0.08}},
      {coco17::kLeftShoulder,
       {coco17::kLeftElbow, coco17::kLeftWrist},
       kMidShoulderHeightM,
       {1.10, 0.85}},
      {coco17::kRightShoulder,
       {coco17::kRightElbow, coco17::kRightWrist},
       kMidShoulderHeightM,
       {1.10, 0.85}}};
  for (const Chain& chain : chains) {
    if (!seen(chain.root)) continue;
    const Eigen::Vector3d root = w[chain.root];
    if (std::abs(root.z() - chain.root_height) > kUprightToleranceM) continue;  // not upright
    Eigen::Vector3d above = root;  // the nearest joint above, seen or completed
    for (int i = 0; i < 2; ++i) {
      const int k = chain.joints[i];
      // The usual height, scaled to this person's root height.
      const double z = chain.heights[i] * root.z() / chain.root_height;
      if (seen(k) && w[k].z() > z - kUprightToleranceM && w[k].z() < above.z()) {
        above = w[k];
        continue;
      }
      w[k] = Eigen::Vector3d(above.x(), above.y(), std::min(z, above.z()));
      above = w[k];
      changed = true;
    }
  }
  return changed;
}

std::optional<Skeleton> PlaceAtDepth(const Skeleton2d& person, const PinholeCamera& camera,
                                     const Rigid3d& world_from_camera, const DepthImage& depth,
                                     double min_score) {
  const int n = static_cast<int>(person.points_px.size());
  auto depth_at = [&](int k) -> float {
    const int x = static_cast<int>(std::lround(person.points_px[k].x()));
    const int y = static_cast<int>(std::lround(person.points_px[k].y()));
    return depth.Contains(x, y) ? depth(x, y) : 0.0f;
  };
  std::vector<float> torso, all;
  for (int k = 0; k < n; ++k) {
    if (person.scores[k] < min_score) continue;
    const float z = depth_at(k);
    if (z <= 0.0f) continue;
    all.push_back(z);
    const bool is_torso = person.keypoint_set == KeypointSetId::kCoco17 &&
                          (k == coco17::kLeftShoulder || k == coco17::kRightShoulder ||
                           k == coco17::kLeftHip || k == coco17::kRightHip);
    if (is_torso) torso.push_back(z);
  }
  std::vector<float>& use = torso.empty() ? all : torso;
  if (use.empty()) return std::nullopt;
  std::nth_element(use.begin(), use.begin() + use.size() / 2, use.end());
  const double z = use[use.size() / 2] + (torso.empty() ? 0.0 : kTorsoSurfaceM);
  Skeleton s;
  s.keypoint_set = person.keypoint_set;
  s.scores = person.scores;
  s.placement = Placement::kDepth;
  const bool coco = person.keypoint_set == KeypointSetId::kCoco17 && n == coco17::kCount;
  for (int k = 0; k < n; ++k) {
    // A confident COCO-17 keypoint whose own depth agrees with the body's takes its own (arms
    // and legs reach in front of and behind the torso), plus the depth of the joint below the
    // surface of its part; elsewhere (background, another person) the body's.
    double zk = z;
    if (coco && person.scores[k] >= min_score) {
      const float dk = depth_at(k);
      const double under = k <= coco17::kRightEar                            ? kHeadSurfaceM
                           : k <= coco17::kRightShoulder                     ? kTorsoSurfaceM
                           : k == coco17::kLeftHip || k == coco17::kRightHip ? kTorsoSurfaceM
                                                                             : kLimbSurfaceM;
      if (dk > 0.0f && std::abs(dk + under - z) < kOwnDepthBandM) zk = dk + under;
    }
    s.points_world.push_back(
        world_from_camera * camera.Unproject(person.points_px[k].x(), person.points_px[k].y(), zk));
  }
  return s;
}

const char* PlacementName(Placement p) {
  switch (p) {
    case Placement::kDepth:
      return "depth";
    case Placement::kFeet:
      return "feet";
    case Placement::kBodyHeights:
      return "body_heights";
    case Placement::kModelSize:
      return "model_size";
    case Placement::kTrackSize:
      return "track_size";
    case Placement::kMapBound:
      return "map_bound";
    case Placement::kUnknown:
      break;
  }
  return "unknown";
}

double IoU(const Box2d& a, const Box2d& b) {
  const Box2d i{std::max(a.min_x, b.min_x), std::max(a.min_y, b.min_y), std::min(a.max_x, b.max_x),
                std::min(a.max_y, b.max_y)};
  const double inter = i.Area();
  const double uni = a.Area() + b.Area() - inter;
  return uni > 0.0 ? inter / uni : 0.0;
}

}  // namespace hybridmap::people
