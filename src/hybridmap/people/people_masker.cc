#include "hybridmap/people/people_masker.h"

#include <fmt/format.h>

#include <cmath>

#include "hybridmap/core/rasterizer.h"
#include "hybridmap/people/body_silhouette_masker.h"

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
  if (dilation_px < 0 || dilation_px > 100) {
    return InvalidArgumentError(fmt::format("dilation_px = {} must be in 0..100", dilation_px));
  }
  return Status::Ok();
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

  void Triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    raster->DrawTriangle((camera_from_world * a).cast<float>(),
                         (camera_from_world * b).cast<float>(),
                         (camera_from_world * c).cast<float>(), 0);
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

StatusOr<Mask> BoundingVolumeMasker::MakeMask(const Frame& frame,
                                              const std::vector<Skeleton>& skeletons) const {
  HM_RETURN_IF_ERROR(frame.color_camera.Validate().WithContext("bounding volume masker"));
  Rasterizer raster(frame.color_camera);
  Shapes shapes{&raster, frame.world_from_camera.Inverse(), options_.slices};
  for (const Skeleton& s : skeletons) {
    const KeypointSet& set = GetKeypointSet(s.keypoint_set);
    if (s.points_world.size() != static_cast<size_t>(set.size())) {
      return InvalidArgumentError(fmt::format("skeleton has {} keypoints, its set {} has {}",
                                              s.points_world.size(), set.name, set.size()));
    }
    auto get = [&](std::string_view name, Eigen::Vector3d* p) {
      const int i = set.Find(name);
      if (i < 0) return false;
      if (!s.scores.empty() && s.scores[static_cast<size_t>(i)] < options_.min_score) return false;
      if (!s.points_world[static_cast<size_t>(i)].allFinite()) return false;
      *p = s.points_world[static_cast<size_t>(i)];
      return true;
    };
    auto limb = [&](std::string_view base, std::string_view top, double rb, double rt,
                    double stretch) {
      Eigen::Vector3d a, b;
      if (get(base, &a) && get(top, &b)) shapes.Cylinder(a, a + stretch * (b - a), rb, rt);
    };
    for (const char* side : {"left", "right"}) {
      const std::string l(side);
      limb(l + "_elbow", l + "_wrist", options_.forearm_radius_m, options_.forearm_radius_m,
           options_.forearm_stretch);
      limb(l + "_shoulder", l + "_elbow", options_.upper_arm_radius_m, options_.upper_arm_radius_m,
           options_.upper_arm_stretch);
      limb(l + "_hip", l + "_knee", options_.thigh_base_radius_m, options_.thigh_top_radius_m,
           options_.thigh_stretch);
      limb(l + "_knee", l + "_ankle", options_.shin_radius_m, options_.shin_radius_m,
           options_.shin_stretch);
    }
    Eigen::Vector3d nose, ls, rs, lh, rh;
    const bool have_nose = get("nose", &nose);
    const bool have_shoulders = get("left_shoulder", &ls) && get("right_shoulder", &rs);
    const bool have_hips = get("left_hip", &lh) && get("right_hip", &rh);
    if (have_hips) {
      const Eigen::Vector3d mid_hip = 0.5 * (lh + rh);
      // The torso runs from the nose, or from the neck when the face was not seen.
      if (have_nose) {
        shapes.Cylinder(nose, mid_hip, options_.torso_radius_m, options_.torso_radius_m);
      } else if (have_shoulders) {
        shapes.Cylinder(0.5 * (ls + rs), mid_hip, options_.torso_radius_m, options_.torso_radius_m);
      }
    }
    if (have_nose && have_shoulders) {
      const double r = options_.head_radius_factor * (nose - 0.5 * (ls + rs)).norm();
      if (r > 1e-3) shapes.Sphere(nose, r);
    }
  }
  Mask mask(frame.color_camera.width, frame.color_camera.height, 0);
  const Image<int>& ids = raster.ids();
  for (size_t i = 0; i < mask.size(); ++i) mask.data()[i] = ids.data()[i] >= 0 ? kMaskOn : 0;
  if (options_.dilation_px > 0) {
    const int d = options_.dilation_px;
    Mask rows(mask.width(), mask.height(), 0), out(mask.width(), mask.height(), 0);
    for (int y = 0; y < mask.height(); ++y) {
      for (int x = 0; x < mask.width(); ++x) {
        if (!mask(x, y)) continue;
        for (int k = std::max(0, x - d); k <= std::min(mask.width() - 1, x + d); ++k)
          rows(k, y) = kMaskOn;
      }
    }
    for (int y = 0; y < mask.height(); ++y) {
      for (int x = 0; x < mask.width(); ++x) {
        if (!rows(x, y)) continue;
        for (int k = std::max(0, y - d); k <= std::min(mask.height() - 1, y + d); ++k)
          out(x, k) = kMaskOn;
      }
    }
    mask = std::move(out);
  }
  return mask;
}

StatusOr<std::unique_ptr<PeopleMasker>> MakePeopleMasker(const std::string& type,
                                                         const BoundingVolumeOptions& options) {
  if (type == "body_silhouettes") {
    BodySilhouetteOptions body;
    body.dilation_px = options.dilation_px;
    return MakeBodySilhouetteMasker(body);
  }
  if (type != "bounding_volumes") {
    return InvalidArgumentError("people masker '" + type +
                                "' is not built (available: bounding_volumes, body_silhouettes)");
  }
  HM_RETURN_IF_ERROR(options.Validate());
  return std::unique_ptr<PeopleMasker>(new BoundingVolumeMasker(options));
}

}  // namespace hybridmap::people
