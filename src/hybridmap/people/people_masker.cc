#include "hybridmap/people/people_masker.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string_view>
#include <unordered_map>

#include "hybridmap/core/rasterizer.h"
#include "hybridmap/people/body_silhouette_masker.h"
#include "hybridmap/people/masker_options.h"
#include "hybridmap/people/segmentation_masker.h"

namespace hybridmap::people {

Status BoundingVolumeOptions::Validate() const {
  for (double r : {forearm_radius_m, upper_arm_radius_m, thigh_base_radius_m, thigh_top_radius_m,
                   shin_radius_m, torso_radius_m}) {
    if (!(r > 0 && r < 2))
      return InvalidArgumentError(fmt::format("bounding volume radius {} m must be in (0, 2)", r));
  }
  for (double s :
       {forearm_stretch, upper_arm_stretch, thigh_stretch, shin_stretch, head_radius_factor}) {
    if (!(s > 0 && s < 10))
      return InvalidArgumentError(fmt::format("bounding volume factor {} must be in (0, 10)", s));
  }
  if (slices < 4 || slices > 64)
    return InvalidArgumentError(fmt::format("slices = {} must be in 4..64", slices));
  return Status::Ok();
}

Status DepthVolumeOptions::Validate() const {
  HM_RETURN_IF_ERROR(volumes.Validate().WithContext("depth_volumes.volumes"));
  if (!(margin_m >= 0 && margin_m <= 2)) {
    return InvalidArgumentError(
        fmt::format("depth_volumes.margin_m = {} must be in [0, 2]", margin_m));
  }
  if (!(margin_growth_mps >= 0 && margin_growth_mps <= 10)) {
    return InvalidArgumentError(
        fmt::format("depth_volumes.margin_growth_mps = {} must be in [0, 10]", margin_growth_mps));
  }
  if (!(max_margin_m >= 0 && max_margin_m <= 2)) {
    return InvalidArgumentError(
        fmt::format("depth_volumes.max_margin_m = {} must be in [0, 2]", max_margin_m));
  }
  if (!(floor_clearance_m >= 0 && floor_clearance_m <= 0.5)) {
    return InvalidArgumentError(
        fmt::format("depth_volumes.floor_clearance_m = {} must be in [0, 0.5]", floor_clearance_m));
  }
  return Status::Ok();
}

Status SegmentationMaskerOptions::Validate() const {
  HM_RETURN_IF_ERROR(config::CheckDeclared(*this, "segmentation."));
  if (!(threshold > 0 && threshold < 1)) {
    return InvalidArgumentError(
        fmt::format("segmentation.threshold = {} must be in (0, 1)", threshold));
  }
  if (!(box_margin >= 0 && box_margin <= 1)) {
    return InvalidArgumentError(
        fmt::format("segmentation.box_margin = {} must be in [0, 1]", box_margin));
  }
  if (!(min_keypoint_score >= 0 && min_keypoint_score <= 1)) {
    return InvalidArgumentError(
        fmt::format("segmentation.min_keypoint_score = {} must be in [0, 1]", min_keypoint_score));
  }
  if (min_seen_keypoints < 1 || min_seen_keypoints > 33) {
    return InvalidArgumentError(
        fmt::format("segmentation.min_seen_keypoints = {} must be in 1..33", min_seen_keypoints));
  }
  if (max_people < 1 || max_people > 32) {
    return InvalidArgumentError(
        fmt::format("segmentation.max_people = {} must be in 1..32", max_people));
  }
  return Status::Ok();
}

namespace {

constexpr std::string_view kMaskerTypes =
    "bounding_volumes, segmentation, body_silhouettes, depth_volumes, union";

// The comma-separated names of `list`, trimmed; empty names are kept (and then rejected).
std::vector<std::string> SplitList(const std::string& list) {
  std::vector<std::string> names;
  size_t start = 0;
  while (true) {
    const size_t comma = list.find(',', start);
    std::string name = list.substr(start, comma == std::string::npos ? comma : comma - start);
    const size_t a = name.find_first_not_of(" \t"), b = name.find_last_not_of(" \t");
    names.push_back(a == std::string::npos ? "" : name.substr(a, b - a + 1));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return names;
}

bool KnownSingleType(const std::string& type) {
  return type == "bounding_volumes" || type == "segmentation" || type == "body_silhouettes" ||
         type == "depth_volumes";
}

}  // namespace

Status PeopleMaskerOptions::Validate() const {
  HM_RETURN_IF_ERROR(config::CheckDeclared(*this, "masker."));
  if (dilation_px < 0 || dilation_px > 100) {
    return InvalidArgumentError(
        fmt::format("masker.dilation_px = {} must be in 0..100", dilation_px));
  }
  if (refine_max_pixels != 0 && refine_max_pixels < 1000) {
    return InvalidArgumentError(fmt::format(
        "masker.refine_max_pixels = {} must be 0 (no limit) or at least 1000", refine_max_pixels));
  }
  if (!refine_keep.empty() && (refine_keep == "union" || !KnownSingleType(refine_keep))) {
    return InvalidArgumentError(
        fmt::format("masker.refine_keep = '{}' is not one of bounding_volumes, segmentation, "
                    "body_silhouettes, depth_volumes (or empty)",
                    refine_keep));
  }
  if (!refine_keep.empty() && refine != "grabcut") {
    return InvalidArgumentError(
        fmt::format("masker.refine_keep = '{}' needs masker.refine = grabcut (it is '{}')",
                    refine_keep, refine));
  }
  std::vector<std::string> types{type};
  if (type == "union") {
    types = SplitList(union_of);
    for (const std::string& t : types) {
      if (t == "union" || !KnownSingleType(t)) {
        return InvalidArgumentError(
            fmt::format("masker.union_of = '{}': '{}' is not one of bounding_volumes, "
                        "segmentation, body_silhouettes, depth_volumes",
                        union_of, t));
      }
    }
  } else if (!KnownSingleType(type)) {
    return InvalidArgumentError(
        fmt::format("people masker '{}' is not built (available: {})", type, kMaskerTypes));
  }
  if (!refine_keep.empty()) types.push_back(refine_keep);
  for (const std::string& t : types) {
    if (t == "bounding_volumes") HM_RETURN_IF_ERROR(bounding_volumes.Validate());
    if (t == "segmentation") HM_RETURN_IF_ERROR(segmentation.Validate());
    if (t == "body_silhouettes")
      HM_RETURN_IF_ERROR(body_silhouettes.Validate().WithContext("masker.body_silhouettes"));
    if (t == "depth_volumes") HM_RETURN_IF_ERROR(depth_volumes.Validate().WithContext("masker"));
  }
  return Status::Ok();
}

namespace {

// One piece per person: its mask made alone (label = its index; where people overlap the first
// wins).
StatusOr<Image<int>> PersonPieces(const PeopleMasker& masker, const Frame& frame,
                                  const std::vector<Skeleton>& skeletons) {
  Image<int> parts(frame.color_camera.width, frame.color_camera.height, -1);
  for (size_t person = 0; person < skeletons.size(); ++person) {
    HM_ASSIGN_OR_RETURN(const Mask m, masker.MakeMask(frame, {skeletons[person]}));
    if (m.width() != parts.width() || m.height() != parts.height()) {
      return InternalError(fmt::format("masker gave a {}x{} mask for a {}x{} camera", m.width(),
                                       m.height(), parts.width(), parts.height()));
    }
    for (size_t i = 0; i < m.size(); ++i) {
      if (m.data()[i] != 0 && parts.data()[i] < 0) parts.data()[i] = static_cast<int>(person);
    }
  }
  return parts;
}

}  // namespace

StatusOr<Image<int>> PeopleMasker::MakeParts(const Frame& frame,
                                             const std::vector<Skeleton>& skeletons) const {
  return PersonPieces(*this, frame, skeletons);
}

Mask DilateMask(const Mask& mask, int px) {
  if (px <= 0 || mask.empty()) return mask;
  Mask out(mask.width(), mask.height(), 0);
  const cv::Mat src(mask.height(), mask.width(), CV_8UC1, const_cast<std::uint8_t*>(mask.data()));
  cv::Mat dst(out.height(), out.width(), CV_8UC1, out.data());
  cv::dilate(src, dst, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * px + 1, 2 * px + 1)));
  return out;
}

UnionMasker::UnionMasker(std::vector<std::unique_ptr<PeopleMasker>> parts, double fallback_share,
                         bool per_person)
    : parts_(std::move(parts)), fallback_share_(fallback_share), per_person_(per_person) {
  HM_CHECK(!parts_.empty());
  for (const auto& p : parts_) HM_CHECK(p != nullptr);
  HM_CHECK(fallback_share >= 0.0 && fallback_share <= 1.0);
}

StatusOr<Mask> UnionMasker::MakeMask(const Frame& frame,
                                     const std::vector<Skeleton>& skeletons) const {
  auto same_size = [](const Mask& a, const Mask& b, size_t k) {
    if (a.width() == b.width() && a.height() == b.height()) return Status::Ok();
    return InternalError(fmt::format("union masker: part {} gave a {}x{} mask, part 0 {}x{}", k,
                                     b.width(), b.height(), a.width(), a.height()));
  };
  if (fallback_share_ <= 0.0) {
    HM_ASSIGN_OR_RETURN(Mask out, parts_[0]->MakeMask(frame, skeletons));
    for (size_t k = 1; k < parts_.size(); ++k) {
      HM_ASSIGN_OR_RETURN(const Mask m, parts_[k]->MakeMask(frame, skeletons));
      HM_RETURN_IF_ERROR(same_size(out, m, k));
      for (size_t i = 0; i < out.size(); ++i) out.data()[i] |= m.data()[i];
    }
    return out;
  }
  // The first part on everybody; each other part's pieces (MakeParts: a bounding volume each,
  // or a person each) where the first's mask covers less than the share of the piece.
  HM_ASSIGN_OR_RETURN(const Mask first, parts_[0]->MakeMask(frame, skeletons));
  Mask out = first;
  for (size_t k = 1; k < parts_.size(); ++k) {
    HM_ASSIGN_OR_RETURN(const Image<int> pieces, per_person_
                                                     ? PersonPieces(*parts_[k], frame, skeletons)
                                                     : parts_[k]->MakeParts(frame, skeletons));
    if (pieces.width() != first.width() || pieces.height() != first.height()) {
      return InternalError(fmt::format("union masker: part {} gave {}x{} pieces, part 0 {}x{}", k,
                                       pieces.width(), pieces.height(), first.width(),
                                       first.height()));
    }
    std::unordered_map<int, std::pair<size_t, size_t>> counts;  // piece: area, covered
    for (size_t i = 0; i < pieces.size(); ++i) {
      const int piece = pieces.data()[i];
      if (piece < 0) continue;
      auto& [area, covered] = counts[piece];
      ++area;
      covered += first.data()[i] != 0;
    }
    for (size_t i = 0; i < pieces.size(); ++i) {
      const int piece = pieces.data()[i];
      if (piece < 0) continue;
      const auto& [area, covered] = counts[piece];
      if (static_cast<double>(covered) < fallback_share_ * static_cast<double>(area))
        out.data()[i] = kMaskOn;
    }
  }
  return out;
}

DilatedMasker::DilatedMasker(std::unique_ptr<PeopleMasker> inner, int dilation_px)
    : inner_(std::move(inner)), dilation_px_(dilation_px) {
  HM_CHECK(inner_ != nullptr);
  HM_CHECK(dilation_px > 0 && dilation_px <= 100);
}

StatusOr<Mask> DilatedMasker::MakeMask(const Frame& frame,
                                       const std::vector<Skeleton>& skeletons) const {
  HM_ASSIGN_OR_RETURN(const Mask m, inner_->MakeMask(frame, skeletons));
  return DilateMask(m, dilation_px_);
}

GrabCutRefinedMasker::GrabCutRefinedMasker(std::unique_ptr<PeopleMasker> inner, int band_px,
                                           int iterations, int max_pixels, int keep_px,
                                           std::unique_ptr<PeopleMasker> keep)
    : inner_(std::move(inner)),
      keep_(std::move(keep)),
      band_px_(band_px),
      iterations_(iterations),
      max_pixels_(max_pixels),
      keep_px_(keep_px) {
  HM_CHECK(inner_ != nullptr);
  HM_CHECK(band_px > 0 && band_px <= 100 && iterations > 0 && iterations <= 20 && max_pixels >= 0);
  HM_CHECK(keep_px >= 0 && keep_px <= 100);
}

StatusOr<Mask> GrabCutRefinedMasker::MakeMask(const Frame& frame,
                                              const std::vector<Skeleton>& skeletons) const {
  HM_ASSIGN_OR_RETURN(Mask mask, inner_->MakeMask(frame, skeletons));
  if (mask.empty() || frame.color.width() != mask.width() ||
      frame.color.height() != mask.height()) {
    return mask;
  }
  Mask kept;  // sure foreground from the keep masker, ORed into the mask
  if (keep_ != nullptr) {
    HM_ASSIGN_OR_RETURN(kept, keep_->MakeMask(frame, skeletons));
    if (kept.width() != mask.width() || kept.height() != mask.height()) {
      return InternalError(fmt::format("grabcut: the kept mask is {}x{}, the mask {}x{}",
                                       kept.width(), kept.height(), mask.width(), mask.height()));
    }
    for (size_t i = 0; i < mask.size(); ++i) mask.data()[i] |= kept.data()[i];
  }
  const cv::Mat in(mask.height(), mask.width(), CV_8UC1, mask.data());
  if (cv::countNonZero(in) == 0) return mask;
  cv::Mat grown;
  cv::dilate(
      in, grown,
      cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * band_px_ + 1, 2 * band_px_ + 1)));
  cv::Mat core;  // sure foreground: the mask eroded by keep_px
  if (keep_px_ > 0) {
    cv::erode(
        in, core,
        cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * keep_px_ + 1, 2 * keep_px_ + 1)),
        cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(255));
  }
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(grown, labels, stats, centroids, 8, CV_32S);
  const cv::Mat color(frame.color.height(), frame.color.width(), CV_8UC3,
                      const_cast<Rgb8*>(frame.color.data()));
  Mask out(mask.width(), mask.height(), 0);
  cv::Mat result(out.height(), out.width(), CV_8UC1, out.data());
  for (int c = 1; c < n; ++c) {
    // The region: the piece grown by the band once more, so that background surrounds it.
    const int m = band_px_;
    const int x0 = std::max(0, stats.at<int>(c, cv::CC_STAT_LEFT) - m);
    const int y0 = std::max(0, stats.at<int>(c, cv::CC_STAT_TOP) - m);
    const int x1 = std::min(
        mask.width(), stats.at<int>(c, cv::CC_STAT_LEFT) + stats.at<int>(c, cv::CC_STAT_WIDTH) + m);
    const int y1 = std::min(mask.height(), stats.at<int>(c, cv::CC_STAT_TOP) +
                                               stats.at<int>(c, cv::CC_STAT_HEIGHT) + m);
    const cv::Rect roi(x0, y0, x1 - x0, y1 - y0);
    cv::Mat gc(roi.size(), CV_8UC1, cv::Scalar(cv::GC_BGD));
    const cv::Mat in_roi = in(roi), grown_roi = grown(roi), labels_roi = labels(roi);
    int foreground = 0, background = 0;
    for (int y = 0; y < roi.height; ++y) {
      for (int x = 0; x < roi.width; ++x) {
        if (labels_roi.at<int>(y, x) != c) {
          ++background;
          continue;
        }
        if (in_roi.at<std::uint8_t>(y, x) != 0) {
          const bool sure = (!core.empty() && core.at<std::uint8_t>(y + y0, x + x0) != 0) ||
                            (!kept.empty() && kept(x + x0, y + y0) != 0);
          gc.at<std::uint8_t>(y, x) = sure ? cv::GC_FGD : cv::GC_PR_FGD;
          ++foreground;
        } else {
          gc.at<std::uint8_t>(y, x) = cv::GC_PR_BGD;
        }
      }
    }
    if (foreground == 0) continue;
    if (background == 0) {
      // No surrounding background to learn from (the piece fills its region): keep the mask.
      in_roi.copyTo(result(roi), grown_roi);
      continue;
    }
    cv::Mat bgd, fgd;
    // GrabCut seeds its colour models by k-means from OpenCV's thread-local generator: a fixed
    // state per piece makes the mask the same whatever ran before on this thread.
    cv::theRNG().state = 0x12345678u;
    cv::Mat piece;
    if (max_pixels_ > 0 && roi.area() > max_pixels_) {
      // A large piece is cut at a smaller scale (GrabCut's time grows with the pixels), and the
      // result scaled back with its edge interpolated.
      const double scale = std::sqrt(static_cast<double>(max_pixels_) / roi.area());
      const cv::Size small(std::max(1, static_cast<int>(std::lround(roi.width * scale))),
                           std::max(1, static_cast<int>(std::lround(roi.height * scale))));
      cv::Mat small_color, small_gc;
      cv::resize(color(roi), small_color, small, 0, 0, cv::INTER_AREA);
      cv::resize(gc, small_gc, small, 0, 0, cv::INTER_NEAREST);
      cv::grabCut(small_color, small_gc, cv::Rect(), bgd, fgd, iterations_, cv::GC_INIT_WITH_MASK);
      const cv::Mat small_piece = (small_gc == cv::GC_FGD) | (small_gc == cv::GC_PR_FGD);
      cv::Mat up;
      cv::resize(small_piece, up, roi.size(), 0, 0, cv::INTER_LINEAR);
      piece = up >= 128;
    } else {
      cv::grabCut(color(roi), gc, cv::Rect(), bgd, fgd, iterations_, cv::GC_INIT_WITH_MASK);
      piece = (gc == cv::GC_FGD) | (gc == cv::GC_PR_FGD);
    }
    cv::Mat dst = result(roi);
    dst.setTo(cv::Scalar(kMaskOn), piece);
  }
  return out;
}

BoundingVolumeMasker::BoundingVolumeMasker(const BoundingVolumeOptions& options)
    : options_(options) {
  HM_CHECK(options.Validate().ok()) << options.Validate().ToString();
}

namespace {

struct Shapes {
  Rasterizer* raster;
  Rigid3d camera_from_world;
  int slices;
  int id = 0;  // the label of the triangles drawn

  void Triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    raster->DrawTriangle((camera_from_world * a).cast<float>(),
                         (camera_from_world * b).cast<float>(),
                         (camera_from_world * c).cast<float>(), id);
  }

  /// A closed tapered cylinder from a (radius ra) to b (radius rb).
  void Cylinder(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double ra, double rb) {
    const Eigen::Vector3d axis = b - a;
    if (axis.norm() < 1e-6) return;
    const Eigen::Vector3d w = axis.normalized();
    const Eigen::Vector3d u = w.unitOrthogonal(), v = w.cross(u);
    for (int i = 0; i < slices; ++i) {
      const double t0 = 2 * M_PI * i / slices, t1 = 2 * M_PI * (i + 1) / slices;
      const Eigen::Vector3d d0 = std::cos(t0) * u + std::sin(t0) * v,
                            d1 = std::cos(t1) * u + std::sin(t1) * v;
      const Eigen::Vector3d a0 = a + ra * d0, a1 = a + ra * d1, b0 = b + rb * d0, b1 = b + rb * d1;
      Triangle(a0, a1, b1);
      Triangle(a0, b1, b0);
      Triangle(a, a1, a0);  // caps
      Triangle(b, b0, b1);
    }
  }

  void Sphere(const Eigen::Vector3d& c, double r) {
    const int rings = std::max(4, slices / 2);
    auto point = [&](int ring, int slice) {
      const double phi = M_PI * ring / rings, theta = 2 * M_PI * slice / slices;
      return Eigen::Vector3d(c.x() + r * std::sin(phi) * std::cos(theta),
                             c.y() + r * std::sin(phi) * std::sin(theta),
                             c.z() + r * std::cos(phi));
    };
    for (int i = 0; i < rings; ++i) {
      for (int j = 0; j < slices; ++j) {
        Triangle(point(i, j), point(i + 1, j), point(i + 1, j + 1));
        Triangle(point(i, j), point(i + 1, j + 1), point(i, j + 1));
      }
    }
  }
};

}  // namespace

StatusOr<std::vector<BodyVolume>> SkeletonVolumes(const Skeleton& s,
                                                  const BoundingVolumeOptions& options) {
  const KeypointSet& set = GetKeypointSet(s.keypoint_set);
  if (s.points_world.size() != static_cast<size_t>(set.size())) {
    return InvalidArgumentError(fmt::format("skeleton has {} keypoints, its set {} has {}",
                                            s.points_world.size(), set.name, set.size()));
  }
  auto get = [&](std::string_view name, Eigen::Vector3d* p) {
    const int i = set.Find(name);
    if (i < 0) return false;
    if (!s.scores.empty() && s.scores[static_cast<size_t>(i)] < options.min_score) return false;
    if (!s.points_world[static_cast<size_t>(i)].allFinite()) return false;
    *p = s.points_world[static_cast<size_t>(i)];
    return true;
  };
  std::vector<BodyVolume> out;
  int part = 0;
  auto limb = [&](std::string_view base, std::string_view top, double rb, double rt,
                  double stretch) {
    Eigen::Vector3d a, b;
    if (get(base, &a) && get(top, &b) && (b - a).norm() >= 1e-6)
      out.push_back({a, a + stretch * (b - a), rb, rt, part});
    ++part;
  };
  for (const char* side : {"left", "right"}) {
    const std::string l(side);
    limb(l + "_elbow", l + "_wrist", options.forearm_radius_m, options.forearm_radius_m,
         options.forearm_stretch);
    limb(l + "_shoulder", l + "_elbow", options.upper_arm_radius_m, options.upper_arm_radius_m,
         options.upper_arm_stretch);
    limb(l + "_hip", l + "_knee", options.thigh_base_radius_m, options.thigh_top_radius_m,
         options.thigh_stretch);
    limb(l + "_knee", l + "_ankle", options.shin_radius_m, options.shin_radius_m,
         options.shin_stretch);
  }
  Eigen::Vector3d nose, ls, rs, lh, rh;
  const bool have_nose = get("nose", &nose);
  const bool have_shoulders = get("left_shoulder", &ls) && get("right_shoulder", &rs);
  const bool have_hips = get("left_hip", &lh) && get("right_hip", &rh);
  if (have_hips) {
    const Eigen::Vector3d mid_hip = 0.5 * (lh + rh);
    // The torso runs from the nose, or from the neck when the face was not seen.
    const std::optional<Eigen::Vector3d> top =
        have_nose
            ? std::optional(nose)
            : (have_shoulders ? std::optional<Eigen::Vector3d>(0.5 * (ls + rs)) : std::nullopt);
    if (top.has_value() && (*top - mid_hip).norm() >= 1e-6)
      out.push_back({*top, mid_hip, options.torso_radius_m, options.torso_radius_m, 8});
  }
  if (have_nose && have_shoulders) {
    const double r = options.head_radius_factor * (nose - 0.5 * (ls + rs)).norm();
    if (r > 1e-3) out.push_back({nose, nose, r, r, 9});
  }
  return out;
}

StatusOr<Image<int>> BoundingVolumeMasker::MakeParts(const Frame& frame,
                                                     const std::vector<Skeleton>& skeletons) const {
  HM_RETURN_IF_ERROR(frame.color_camera.Validate().WithContext("bounding volume masker"));
  Rasterizer raster(frame.color_camera);
  Shapes shapes{&raster, frame.world_from_camera.Inverse(), options_.slices};
  for (size_t person = 0; person < skeletons.size(); ++person) {
    HM_ASSIGN_OR_RETURN(const std::vector<BodyVolume> volumes,
                        SkeletonVolumes(skeletons[person], options_));
    for (const BodyVolume& v : volumes) {
      shapes.id = static_cast<int>(person) * kBoundingVolumeParts + v.part;
      if (v.is_sphere()) {
        shapes.Sphere(v.a, v.radius_a);
      } else {
        shapes.Cylinder(v.a, v.b, v.radius_a, v.radius_b);
      }
    }
  }
  return raster.ids();
}

StatusOr<Mask> BoundingVolumeMasker::MakeMask(const Frame& frame,
                                              const std::vector<Skeleton>& skeletons) const {
  HM_ASSIGN_OR_RETURN(const Image<int> ids, MakeParts(frame, skeletons));
  Mask mask(frame.color_camera.width, frame.color_camera.height, 0);
  for (size_t i = 0; i < mask.size(); ++i) mask.data()[i] = ids.data()[i] >= 0 ? kMaskOn : 0;
  return DilateMask(mask, options_.dilation_px);
}

DepthVolumeMasker::DepthVolumeMasker(const DepthVolumeOptions& options) : options_(options) {
  HM_CHECK(options.Validate().ok()) << options.Validate().ToString();
}

namespace {

// A volume in the camera frame, with its radii grown by the margin and its box.
struct CameraVolume {
  Eigen::Vector3d a, axis;   // axis = b - a
  double inv_length2 = 0.0;  // 1 / |axis|^2, 0 for a sphere
  double radius_a = 0.0, radius_b = 0.0;
  Eigen::Vector3d lo, hi;
};

bool Inside(const CameraVolume& v, const Eigen::Vector3d& p) {
  if ((p.array() < v.lo.array()).any() || (p.array() > v.hi.array()).any()) return false;
  const Eigen::Vector3d d = p - v.a;
  const double t = std::clamp(d.dot(v.axis) * v.inv_length2, 0.0, 1.0);
  const double r = v.radius_a + t * (v.radius_b - v.radius_a);
  return (d - t * v.axis).squaredNorm() <= r * r;
}

}  // namespace

StatusOr<Mask> DepthVolumeMasker::MakeMask(const Frame& frame,
                                           const std::vector<Skeleton>& skeletons) const {
  HM_RETURN_IF_ERROR(frame.color_camera.Validate().WithContext("depth volume masker"));
  Mask mask(frame.color_camera.width, frame.color_camera.height, 0);
  if (!frame.depth.has_value() || frame.depth->empty() || skeletons.empty()) return mask;
  const DepthImage& depth = *frame.depth;
  HM_RETURN_IF_ERROR(frame.depth_camera.Validate().WithContext("depth volume masker"));
  if (frame.depth_camera.width != depth.width() || frame.depth_camera.height != depth.height()) {
    return InvalidArgumentError(fmt::format(
        "depth volume masker: the depth image is {}x{}, its camera {}x{}", depth.width(),
        depth.height(), frame.depth_camera.width, frame.depth_camera.height));
  }
  const Rigid3d camera_from_world = frame.world_from_camera.Inverse();
  std::vector<CameraVolume> volumes;
  for (const Skeleton& s : skeletons) {
    HM_ASSIGN_OR_RETURN(const std::vector<BodyVolume> body, SkeletonVolumes(s, options_.volumes));
    for (const BodyVolume& v : body) {
      CameraVolume c;
      c.a = camera_from_world * v.a;
      c.axis = camera_from_world * v.b - c.a;
      const double length2 = c.axis.squaredNorm();
      c.inv_length2 = length2 > 1e-12 ? 1.0 / length2 : 0.0;
      const double margin =
          s.unseen_s > 0.0 ? std::min(options_.margin_m + options_.margin_growth_mps * s.unseen_s,
                                      std::max(options_.margin_m, options_.max_margin_m))
                           : options_.margin_m;
      c.radius_a = v.radius_a + margin;
      c.radius_b = v.radius_b + margin;
      const double r = std::max(c.radius_a, c.radius_b);
      c.lo = c.a.cwiseMin(c.a + c.axis).array() - r;
      c.hi = c.a.cwiseMax(c.a + c.axis).array() + r;
      volumes.push_back(c);
    }
  }
  if (volumes.empty()) return mask;
  // The depth pixels inside a volume, then the colour pixels that map onto them.
  const PinholeCamera& dc = frame.depth_camera;
  Mask inside(depth.width(), depth.height(), 0);
  for (int y = 0; y < depth.height(); ++y) {
    const float* row = depth.Row(y);
    std::uint8_t* out = inside.Row(y);
    for (int x = 0; x < depth.width(); ++x) {
      const double z = row[x];
      if (!(z > 0.0) || !std::isfinite(z)) continue;
      const Eigen::Vector3d p = dc.Unproject(x, y, z);
      bool in = false;
      for (const CameraVolume& v : volumes) {
        if (Inside(v, p)) {
          in = true;
          break;
        }
      }
      if (in && frame.floor_known &&
          (frame.world_from_camera * p).z() < options_.floor_clearance_m) {
        in = false;
      }
      if (in) out[x] = kMaskOn;
    }
  }
  const bool same = inside.width() == mask.width() && inside.height() == mask.height();
  if (same) return DilateMask(inside, options_.volumes.dilation_px);
  for (int y = 0; y < mask.height(); ++y) {
    const std::uint8_t* in_row = inside.Row(NearestIndex(y, mask.height(), inside.height()));
    std::uint8_t* out = mask.Row(y);
    for (int x = 0; x < mask.width(); ++x) {
      out[x] = in_row[NearestIndex(x, mask.width(), inside.width())];
    }
  }
  return DilateMask(mask, options_.volumes.dilation_px);
}

namespace {

StatusOr<std::unique_ptr<PeopleMasker>> MakeSingleMasker(const std::string& type,
                                                         const PeopleMaskerOptions& options) {
  if (type == "bounding_volumes") {
    return std::unique_ptr<PeopleMasker>(new BoundingVolumeMasker(options.bounding_volumes));
  }
  if (type == "segmentation") {
    HM_ASSIGN_OR_RETURN(std::unique_ptr<SegmentationMasker> masker,
                        SegmentationMasker::Create(options.segmentation));
    return std::unique_ptr<PeopleMasker>(std::move(masker));
  }
  if (type == "body_silhouettes") return MakeBodySilhouetteMasker(options.body_silhouettes);
  if (type == "depth_volumes")
    return std::unique_ptr<PeopleMasker>(new DepthVolumeMasker(options.depth_volumes));
  return InvalidArgumentError(
      fmt::format("people masker '{}' is not built (available: {})", type, kMaskerTypes));
}

}  // namespace

StatusOr<Mask> MakeMaskWithDepth(const PeopleMasker& masker, Frame* frame,
                                 std::optional<DepthImage>* depth,
                                 const PinholeCamera& depth_camera, bool floor_known,
                                 const std::vector<Skeleton>& skeletons) {
  std::swap(frame->depth, *depth);
  const PinholeCamera frame_depth_camera = frame->depth_camera;
  const bool frame_floor_known = frame->floor_known;
  frame->depth_camera = depth_camera;
  frame->floor_known = floor_known;
  StatusOr<Mask> mask = masker.MakeMask(*frame, skeletons);
  std::swap(frame->depth, *depth);
  frame->depth_camera = frame_depth_camera;
  frame->floor_known = frame_floor_known;
  return mask;
}

StatusOr<std::unique_ptr<PeopleMasker>> MakePeopleMasker(const PeopleMaskerOptions& options) {
  HM_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<PeopleMasker> masker;
  if (options.type == "union") {
    std::vector<std::unique_ptr<PeopleMasker>> parts;
    for (const std::string& t : SplitList(options.union_of)) {
      HM_ASSIGN_OR_RETURN(std::unique_ptr<PeopleMasker> part, MakeSingleMasker(t, options));
      parts.push_back(std::move(part));
    }
    masker = std::make_unique<UnionMasker>(std::move(parts), options.union_fallback_share,
                                           options.union_fallback_pieces == "people");
  } else {
    HM_ASSIGN_OR_RETURN(masker, MakeSingleMasker(options.type, options));
  }
  if (options.refine == "grabcut") {
    std::unique_ptr<PeopleMasker> keep;
    if (!options.refine_keep.empty()) {
      HM_ASSIGN_OR_RETURN(keep, MakeSingleMasker(options.refine_keep, options));
    }
    masker = std::make_unique<GrabCutRefinedMasker>(
        std::move(masker), options.refine_band_px, options.refine_iterations,
        options.refine_max_pixels, options.refine_keep_px, std::move(keep));
  }
  if (options.dilation_px > 0) {
    masker = std::make_unique<DilatedMasker>(std::move(masker), options.dilation_px);
  }
  return masker;
}

StatusOr<std::unique_ptr<PeopleMasker>> MakePeopleMasker(const std::string& type,
                                                         const BoundingVolumeOptions& volumes) {
  PeopleMaskerOptions options;
  options.type = type;
  options.bounding_volumes = volumes;
  options.body_silhouettes.dilation_px = volumes.dilation_px;
  return MakePeopleMasker(options);
}

}  // namespace hybridmap::people
