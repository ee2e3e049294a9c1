#include "hybridmap/people/blazepose.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <opencv2/imgproc.hpp>
#include <tuple>
#include <vector>

#include "hybridmap/core/keypoint_set.h"

namespace hybridmap::people {
namespace {

constexpr int kCropSide = 256;
constexpr int kLandmarks = 39;  // 33 body keypoints + 6 auxiliary (ROI) points
constexpr int kBodyKeypoints = 33;
// BlazePose-33 indices of the foot points used to stand the person on the floor.
constexpr int kFootPoints[] = {29, 30, 31, 32};  // heels, foot indices (toes)
constexpr double kFootHeightM = 0.02;
// Foot points this close to the image border (fraction of its height) are not taken as seen.
constexpr double kFootBorderFraction = 0.03;
// Plausible range of the body-size correction that the floor may apply.
constexpr double kMinScale = 0.7, kMaxScale = 1.5;
// The uncertainty of a scale measured by the depth image (the log's standard deviation).
constexpr double kDepthSigma = 0.03;
// Heights above the floor of an upright adult's (1.7 m) mid-hip (COCO/BlazePose hips, a few
// centimetres above the femoral heads) and mid-shoulder, standing or walking (m).
constexpr double kMidHipHeightM = 0.98, kMidShoulderHeightM = 1.40;
// A keypoint's own depth farther than this from its body's is not its own (m).
constexpr double kOwnDepthBandM = 0.35;

double Sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

Eigen::Matrix2d Rotation2d(double rad) {
  Eigen::Matrix2d r;
  r << std::cos(rad), -std::sin(rad), std::sin(rad), std::cos(rad);
  return r;
}

// Crop pixel (continuous, [0, 256)) to image pixel (OpenCV convention).
Eigen::Vector2d CropToImage(const PersonRoi& roi, const Eigen::Vector2d& q) {
  const double s = roi.side_px / kCropSide;
  return roi.centre_px + s * Rotation2d(roi.rotation_rad) * (q - Eigen::Vector2d(128.0, 128.0));
}

}  // namespace

std::optional<PersonRoi> RoiFromCoco17(const Skeleton2d& person, double min_score) {
  if (person.keypoint_set != KeypointSetId::kCoco17 ||
      static_cast<int>(person.points_px.size()) != coco17::kCount) {
    return std::nullopt;
  }
  auto ok = [&](int k) { return person.scores[k] >= min_score; };
  if (!ok(coco17::kLeftHip) || !ok(coco17::kRightHip)) return std::nullopt;
  auto mid = [&](int a, int b) -> Eigen::Vector2d {
    return 0.5 * (person.points_px[a] + person.points_px[b]);
  };
  const Eigen::Vector2d hip = mid(coco17::kLeftHip, coco17::kRightHip);
  double radius = 0.0;
  for (int k = 0; k < coco17::kCount; ++k) {
    if (ok(k)) radius = std::max(radius, (person.points_px[k] - hip).norm());
  }
  // Up: to the mid-shoulder; without the shoulders (a person cut by the image's top or seen
  // from close above), from the mid-knee, or else the image's up.
  Eigen::Vector2d up(0.0, -1.0);
  if (ok(coco17::kLeftShoulder) && ok(coco17::kRightShoulder)) {
    up = mid(coco17::kLeftShoulder, coco17::kRightShoulder) - hip;
  } else if (ok(coco17::kLeftKnee) && ok(coco17::kRightKnee)) {
    up = hip - mid(coco17::kLeftKnee, coco17::kRightKnee);
  }
  if (radius < 4.0 || up.norm() < 1.0) return std::nullopt;
  PersonRoi roi;
  roi.centre_px = hip;
  roi.side_px = 2.5 * 1.15 * radius;
  roi.rotation_rad = std::atan2(up.x(), -up.y());
  return roi;
}

StatusOr<std::unique_ptr<BlazePose>> BlazePose::Create(const std::filesystem::path& model_dir,
                                                       const OnnxModelOptions& runtime) {
  HM_ASSIGN_OR_RETURN(std::unique_ptr<OnnxModel> model,
                      OnnxModel::Load(model_dir / "blazepose-full-landmarks.onnx", runtime));
  const auto& in = model->inputs();
  const auto& out = model->outputs();
  auto output = [&](const char* name) {
    return std::find_if(out.begin(), out.end(),
                        [&](const TensorInfo& t) { return t.name == name; });
  };
  if (in.size() != 1 || in[0].type != TensorType::kFloat32 ||
      in[0].shape != std::vector<std::int64_t>{1, kCropSide, kCropSide, 3} ||
      output("landmarks") == out.end() || output("world_landmarks") == out.end() ||
      output("poseflag") == out.end()) {
    return InvalidArgumentError(model->path().string() +
                                ": not the BlazePose landmark model of tools/models (want float "
                                "[1,256,256,3] -> poseflag, landmarks, world_landmarks, ...)");
  }
  return std::unique_ptr<BlazePose>(new BlazePose(std::move(model)));
}

StatusOr<BlazePoseResult> BlazePose::Run(const ColorImage& image, const PersonRoi& roi) const {
  if (image.empty() || !(roi.side_px > 0.0)) {
    return InvalidArgumentError("BlazePose: empty image or region");
  }
  // Crop pixel centre q maps to image pixel centre p = centre + s R (q + 0.5 - 128).
  const double s = roi.side_px / kCropSide;
  const Eigen::Matrix2d sr = s * Rotation2d(roi.rotation_rad);
  const Eigen::Vector2d t = roi.centre_px - sr * Eigen::Vector2d(127.5, 127.5);
  const cv::Mat m =
      (cv::Mat_<double>(2, 3) << sr(0, 0), sr(0, 1), t.x(), sr(1, 0), sr(1, 1), t.y());
  const cv::Mat src(image.height(), image.width(), CV_8UC3, const_cast<Rgb8*>(image.data()));
  cv::Mat crop;
  cv::warpAffine(src, crop, m, cv::Size(kCropSide, kCropSide),
                 cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT);
  std::vector<float> input(static_cast<size_t>(kCropSide) * kCropSide * 3);
  const std::uint8_t* bytes = crop.ptr<std::uint8_t>(0);  // continuous (freshly allocated)
  for (size_t i = 0; i < input.size(); ++i) input[i] = bytes[i] * (1.0f / 255.0f);
  const InputView view{TensorType::kFloat32, input.data(), {1, kCropSide, kCropSide, 3}};
  HM_ASSIGN_OR_RETURN(std::vector<FloatTensor> outputs, model_->Run({&view, 1}));
  const auto& names = model_->outputs();
  auto get = [&](const char* name) -> const std::vector<float>& {
    for (size_t k = 0; k < names.size(); ++k) {
      if (names[k].name == name) return outputs[k].values;
    }
    return outputs[0].values;  // unreachable: Create checked the names
  };
  const std::vector<float>& landmarks = get("landmarks");
  const std::vector<float>& world = get("world_landmarks");
  const std::vector<float>& flag = get("poseflag");
  if (landmarks.size() != kLandmarks * 5 || world.size() != kLandmarks * 3 || flag.empty()) {
    return InternalError(model_->path().string() + ": unexpected output sizes");
  }
  BlazePoseResult r;
  r.presence = std::clamp(flag[0], 0.0f, 1.0f);
  r.image.keypoint_set = KeypointSetId::kBlazePose33;
  r.image.score = r.presence;
  Eigen::AlignedBox2d box;
  for (int k = 0; k < kBodyKeypoints; ++k) {
    const float* l = landmarks.data() + 5 * k;
    const Eigen::Vector2d p = CropToImage(roi, {l[0], l[1]});
    r.image.points_px.push_back(p);
    r.image.scores.push_back(static_cast<float>(Sigmoid(l[3])));
    box.extend(p);
    r.metric.emplace_back(world[3 * k], world[3 * k + 1], world[3 * k + 2]);
  }
  r.image.box_px = {box.min().x(), box.min().y(), box.max().x(), box.max().y()};
  return r;
}

std::optional<Skeleton> PlaceMetricSkeleton(const BlazePoseResult& pose, const PersonRoi& roi,
                                            const PinholeCamera& camera,
                                            const Rigid3d& world_from_camera, bool floor_known,
                                            const DepthImage* depth, double min_score,
                                            const PlacementOptions& options) {
  const int n = static_cast<int>(pose.metric.size());
  if (n != kBodyKeypoints || static_cast<int>(pose.image.points_px.size()) != n) {
    return std::nullopt;
  }
  // Orientation: the crop's in-plane rotation, then the turn from the optical axis onto the
  // ray through the crop centre (the model sees every person as if on the optical axis).
  const Eigen::Matrix3d r_crop =
      Eigen::AngleAxisd(roi.rotation_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d ray = camera.Unproject(roi.centre_px.x(), roi.centre_px.y(), 1.0);
  const Eigen::Matrix3d r_ray =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ray).toRotationMatrix();
  std::vector<Eigen::Vector3d> a(n);
  for (int k = 0; k < n; ++k) a[k] = r_ray * r_crop * pose.metric[k];

  // Translation t minimising the weighted reprojection error, linearised: for each keypoint
  // with normalised coordinates (x, y): t_x - x t_z = x a_z - a_x and t_y - y t_z = y a_z - a_y.
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  int used = 0;
  for (int k = 0; k < n; ++k) {
    const double w = pose.image.scores[k];
    if (w < min_score) continue;
    ++used;
    const double x = (pose.image.points_px[k].x() - camera.cx) / camera.fx;
    const double y = (pose.image.points_px[k].y() - camera.cy) / camera.fy;
    const Eigen::Vector3d rx(1, 0, -x), ry(0, 1, -y);
    ata += w * (rx * rx.transpose() + ry * ry.transpose());
    atb += w * (rx * (x * a[k].z() - a[k].x()) + ry * (y * a[k].z() - a[k].y()));
  }
  if (used < 4) return std::nullopt;
  Eigen::Vector3d t = ata.ldlt().solve(atb);
  if (!t.allFinite() || t.z() < 0.2) return std::nullopt;

  const Eigen::Matrix3d r_wc = world_from_camera.RotationMatrix();
  const Eigen::Vector3d c = world_from_camera.translation();
  // Scale the person about the camera centre (which keeps every projection): BlazePose's
  // metric bodies are too small, and so too near. The depth image measures this person, so it
  // is preferred alone; without it the other evidence is fused.
  std::vector<ScaleEvidence> evidence;
  if (depth != nullptr) {
    std::vector<double> ratios;
    for (int k : {11, 12, 23, 24}) {  // shoulders, hips
      if (pose.image.scores[k] < min_score) continue;
      const int x = static_cast<int>(std::lround(pose.image.points_px[k].x()));
      const int y = static_cast<int>(std::lround(pose.image.points_px[k].y()));
      const double z = (a[k] + t).z();
      if (!depth->Contains(x, y) || (*depth)(x, y) <= 0.0f || z <= 0.1) continue;
      ratios.push_back(((*depth)(x, y) + kTorsoSurfaceM) / z);
    }
    if (!ratios.empty()) {
      std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
      const double lambda = ratios[ratios.size() / 2];
      if (lambda > kMinScale && lambda < kMaxScale) {
        evidence.push_back({Placement::kDepth, lambda, kDepthSigma});
      }
    }
  }
  // The floor holds the feet only where the model saw them: confident and inside the image
  // (feet it guesses outside the image put the person anywhere).
  auto seen = [&](int k, double margin = 0.0) {
    const Eigen::Vector2d& p = pose.image.points_px[k];
    return pose.image.scores[k] >= min_score && p.x() >= margin && p.y() >= margin &&
           p.x() <= camera.width - 1.0 - margin && p.y() <= camera.height - 1.0 - margin;
  };
  // A foot point at the image border may be one the model guessed beyond it.
  const double foot_margin = kFootBorderFraction * camera.height;
  bool foot_seen = false;
  for (int k : kFootPoints) foot_seen = foot_seen || seen(k, foot_margin);
  const bool legs_seen = seen(25) || seen(26) || seen(27) || seen(28);  // knees, ankles
  // The posture, in the world's orientation (up is +z with the floor known).
  Posture posture = Posture::kUnknown;
  PostureGeometry geometry;
  if (floor_known) {
    std::vector<Eigen::Vector3d> oriented(static_cast<size_t>(n));
    for (int k = 0; k < n; ++k) oriented[static_cast<size_t>(k)] = r_wc * a[k];
    posture = PostureOf(KeypointSetId::kBlazePose33, oriented, Eigen::Vector3d::UnitZ(), &geometry);
  }
  // Height above the camera of keypoint k of the body at scale 1, and the tangent of the
  // angle below level of its ray (how much a pixel moves the point where the ray meets a
  // height: the log distance changes by the ray's angular error over it).
  auto drop = [&](int k) { return (r_wc * (a[k] + t)).z(); };
  auto slope = [&](int k) {
    const Eigen::Vector3d ray = (r_wc * (a[k] + t)).normalized();
    return -ray.z() / std::max(1e-6, std::hypot(ray.x(), ray.y()));
  };
  // The angular noise of a keypoint: a share of the person's height in the image (the crop's
  // side is about 1.25 of it).
  const double pixel_rad = options.keypoint_sigma * (roi.side_px / 1.25) / camera.fx;
  if (evidence.empty() && floor_known && foot_seen && FeetCarryBody(geometry)) {
    // The lowest foot point on the floor.
    int lowest = kFootPoints[0];
    for (int k : kFootPoints) {
      if (drop(k) < drop(lowest)) lowest = k;
    }
    const double height = c.z() - kFootHeightM;  // of the camera above the foot point
    if (drop(lowest) < -1e-6 && height > 0.05 && slope(lowest) > 1e-3) {
      const double lambda = -height / drop(lowest);
      const double sigma =
          std::hypot(pixel_rad / slope(lowest), options.foot_height_sigma_m / height);
      if (lambda > kMinScale && lambda < kMaxScale) {
        evidence.push_back({Placement::kFeet, lambda, sigma});
      }
    }
  }
  if ((evidence.empty() || evidence.front().source != Placement::kDepth) && floor_known &&
      (posture == Posture::kStanding || (!legs_seen && geometry.torso_tilt_deg < 30.0))) {
    // An upright adult's mid-hip and mid-shoulder stand at about known heights: each asks
    // for the scale lambda with lambda * drop = height - camera height, uncertain by the
    // height's spread over its distance below (or above) the camera and by the keypoint's
    // angular noise over its ray's slope; the two are fused by their weights.
    const double height_sigma =
        legs_seen ? options.body_height_sigma_m : options.unseen_legs_height_sigma_m;
    std::vector<ScaleEvidence> parts;
    for (const auto& [k0, k1, height] :
         {std::tuple{23, 24, kMidHipHeightM}, std::tuple{11, 12, kMidShoulderHeightM}}) {
      if (!seen(k0) || !seen(k1)) continue;
      const double d = 0.5 * (drop(k0) + drop(k1));
      const double below = height - c.z();  // of the keypoint, below the camera when < 0
      const double slope_k = 0.5 * std::abs(slope(k0) + slope(k1));
      if (std::abs(d) < 1e-3 || std::abs(below) < 1e-3 || slope_k < 1e-3) continue;
      const double lambda = below / d;
      if (!(lambda > kMinScale && lambda < kMaxScale)) continue;
      parts.push_back({Placement::kBodyHeights, lambda,
                       std::hypot(height_sigma / std::abs(below), pixel_rad / slope_k)});
    }
    if (!parts.empty()) evidence.push_back(FuseScales(parts).AsEvidence());
  }
  FusedScale fused;
  if (!evidence.empty() && evidence.front().source == Placement::kDepth) {
    fused = {evidence.front().scale, 0.0, Placement::kDepth};  // measured
  } else {
    evidence.push_back({Placement::kModelSize, options.model_scale, options.model_sigma});
    fused = FuseScales(evidence, options.fuse);
  }
  const double scale = fused.scale;
  const Placement how = fused.source;
  Skeleton s;
  s.keypoint_set = KeypointSetId::kBlazePose33;
  s.scores = pose.image.scores;
  s.placement = how;
  s.distance_sigma = fused.sigma;
  s.posture = posture;
  const double root_distance = (0.5 * (a[23] + a[24]) + t).norm();  // at scale 1
  for (const ScaleEvidence& e : evidence) {
    s.evidence.push_back({e.source, e.scale * root_distance, e.sigma});
  }
  for (int k = 0; k < n; ++k) {
    Eigen::Vector3d p = scale * (a[k] + t);  // camera frame
    // With depth: a seen keypoint whose own depth agrees with the body's goes halfway onto its
    // own ray at that depth plus the joint's depth below the surface (limbs reach in front of
    // and behind the torso, which the model's shape gets only roughly; the depth at a thin
    // limb's pixel is noisy, so the model's point keeps half the say).
    if (depth != nullptr && seen(k)) {
      const int x = static_cast<int>(std::lround(pose.image.points_px[k].x()));
      const int y = static_cast<int>(std::lround(pose.image.points_px[k].y()));
      const float dk = depth->Contains(x, y) ? (*depth)(x, y) : 0.0f;
      const double under = k <= 10                           ? kHeadSurfaceM
                           : (k <= 12 || k == 23 || k == 24) ? kTorsoSurfaceM
                                                             : kLimbSurfaceM;
      if (dk > 0.0f && std::abs(dk + under - p.z()) < kOwnDepthBandM) {
        const double own = dk + under;
        const Eigen::Vector3d q =
            camera.Unproject(pose.image.points_px[k].x(), pose.image.points_px[k].y(), own);
        p = 0.5 * (p + q);
      }
    }
    s.points_world.push_back(world_from_camera * p);
  }
  return s;
}

}  // namespace hybridmap::people
