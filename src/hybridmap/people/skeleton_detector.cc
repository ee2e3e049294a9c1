#include "hybridmap/people/skeleton_detector.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "hybridmap/people/ground_truth_detector.h"

namespace hybridmap::people {
namespace {

constexpr double kMaxFloorDistanceM = 20.0;
// Height of the ankle joint above the floor when standing (adult anthropometry: 7-9 cm).
constexpr double kAnkleHeightM = 0.08;

Eigen::Vector3d RayWorld(const PinholeCamera& camera, const Rigid3d& world_from_camera,
                         const Eigen::Vector2d& px) {
  return world_from_camera.rotation() * camera.Unproject(px.x(), px.y(), 1.0);
}

class MoveNetDetector final : public SkeletonDetector {
 public:
  MoveNetDetector(std::unique_ptr<MoveNetMultiPose> net, std::unique_ptr<BlazePose> blazepose,
                  const SkeletonDetectorOptions& options)
      : net_(std::move(net)),
        blazepose_(std::move(blazepose)),
        min_keypoint_score_(options.min_keypoint_score),
        use_depth_(options.use_depth),
        blazepose_max_people_(options.blazepose_max_people),
        blazepose_min_presence_(options.blazepose_min_presence) {}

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
      if (blazepose_ != nullptr && lifted < blazepose_max_people_) {
        if (const auto roi = RoiFromCoco17(p, min_keypoint_score_)) {
          ++lifted;
          HM_ASSIGN_OR_RETURN(BlazePoseResult pose, blazepose_->Run(*frame.color, *roi));
          if (pose.presence >= blazepose_min_presence_) {
            d.world = PlaceMetricSkeleton(pose, *roi, frame.camera, frame.world_from_camera,
                                          frame.floor_known, depth, min_keypoint_score_);
          }
        }
      }
      if (!d.world && depth != nullptr) {
        d.world =
            PlaceAtDepth(p, frame.camera, frame.world_from_camera, *depth, min_keypoint_score_);
      }
      if (!d.world && frame.floor_known) {
        d.world = PlaceOnFloor(p, frame.camera, frame.world_from_camera, min_keypoint_score_);
      }
      d.image = std::move(p);
      out.push_back(std::move(d));
    }
    return out;
  }
  KeypointSetId keypoint_set() const override {
    return blazepose_ != nullptr ? KeypointSetId::kBlazePose33 : KeypointSetId::kCoco17;
  }

 private:
  std::unique_ptr<MoveNetMultiPose> net_;
  std::unique_ptr<BlazePose> blazepose_;  // null for "movenet"
  double min_keypoint_score_;
  bool use_depth_;
  int blazepose_max_people_;
  double blazepose_min_presence_;
};

}  // namespace

Status SkeletonDetectorOptions::Validate() const {
  if (type != "movenet" && type != "movenet_blazepose" && type != "ground_truth") {
    return InvalidArgumentError("type: unknown skeleton detector '" + type +
                                "' (known: movenet, movenet_blazepose, ground_truth)");
  }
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
  if (threads < 1 || threads > 16) {
    return InvalidArgumentError("threads must be in [1, 16], got " + std::to_string(threads));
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
  HM_ASSIGN_OR_RETURN(std::unique_ptr<MoveNetMultiPose> net,
                      MoveNetMultiPose::Create(dir, options.movenet, runtime));
  std::unique_ptr<BlazePose> blazepose;
  if (options.type == "movenet_blazepose") {
    HM_ASSIGN_OR_RETURN(blazepose, BlazePose::Create(dir, runtime));
  }
  return std::unique_ptr<SkeletonDetector>(
      new MoveNetDetector(std::move(net), std::move(blazepose), options));
}

std::optional<Skeleton> PlaceOnFloor(const Skeleton2d& person, const PinholeCamera& camera,
                                     const Rigid3d& world_from_camera, double min_score) {
  const int n = static_cast<int>(person.points_px.size());
  auto ok = [&](int k) { return k < n && person.scores[k] >= min_score; };
  Eigen::Vector2d foot_px;
  double foot_height_m = 0.0;
  const bool coco = person.keypoint_set == KeypointSetId::kCoco17;
  if (coco && ok(coco17::kLeftAnkle) && ok(coco17::kRightAnkle)) {
    foot_px = 0.5 * (person.points_px[coco17::kLeftAnkle] + person.points_px[coco17::kRightAnkle]);
    foot_height_m = kAnkleHeightM;
  } else if (coco && (ok(coco17::kLeftAnkle) || ok(coco17::kRightAnkle))) {
    foot_px = person.points_px[ok(coco17::kLeftAnkle) ? coco17::kLeftAnkle : coco17::kRightAnkle];
    foot_height_m = kAnkleHeightM;
  } else {
    return std::nullopt;  // without a foot in view the floor says nothing about the depth
  }
  const Eigen::Vector3d c = world_from_camera.translation();
  const Eigen::Vector3d ray = RayWorld(camera, world_from_camera, foot_px);
  // The ray must reach the ankles' height ahead of the camera.
  if (ray.z() >= -1e-6 || c.z() <= foot_height_m) return std::nullopt;
  const double t = (foot_height_m - c.z()) / ray.z();
  const Eigen::Vector3d foot = c + t * ray;
  Eigen::Vector3d normal(foot.x() - c.x(), foot.y() - c.y(), 0.0);  // horizontal, to the person
  if (normal.norm() > kMaxFloorDistanceM) return std::nullopt;
  if (normal.norm() < 1e-3) return std::nullopt;  // straight below: the plane is undefined
  normal.normalize();
  Skeleton s;
  s.keypoint_set = person.keypoint_set;
  s.scores = person.scores;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d r = RayWorld(camera, world_from_camera, person.points_px[k]);
    const double denom = r.dot(normal);
    const double tk = denom > 1e-6 ? (foot - c).dot(normal) / denom : t;
    s.points_world.push_back(c + tk * r);
  }
  return s;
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
  for (int k = 0; k < n; ++k) {
    s.points_world.push_back(world_from_camera *
                             camera.Unproject(person.points_px[k].x(), person.points_px[k].y(), z));
  }
  return s;
}

double IoU(const Box2d& a, const Box2d& b) {
  const Box2d i{std::max(a.min_x, b.min_x), std::max(a.min_y, b.min_y), std::min(a.max_x, b.max_x),
                std::min(a.max_y, b.max_y)};
  const double inter = i.Area();
  const double uni = a.Area() + b.Area() - inter;
  return uni > 0.0 ? inter / uni : 0.0;
}

}  // namespace hybridmap::people
