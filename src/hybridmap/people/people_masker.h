#pragma once
/// People maskers: a frame and the world-space skeletons of the people in it in, a people mask
/// (0/255, the colour image's size) out. The mask depopulates the frame's depth before fusion.

#include <memory>
#include <string>
#include <vector>

#include "hybridmap/core/frame.h"
#include "hybridmap/core/status.h"
#include "hybridmap/people/skeleton.h"

namespace hybridmap::people {

/// Conservative bounding volumes around each skeleton's bones, rendered (on the CPU) into the
/// mask: the original system's shapes and radii. Each limb is a tapered cylinder from its base
/// keypoint to base + stretch * (top - base): forearms 0.2 m (stretched x3 to cover the hand),
/// upper arms 0.2 m (x1.5), thighs 0.2 -> 0.15 m (x1.25), shins 0.15 m (x1.5, the foot), the
/// torso nose -> mid-hip 0.4 m, and the head a sphere on the nose of 1.25 x |nose - neck| (neck =
/// mid-shoulder). Keypoints with a score below `min_score` are not used.
struct BoundingVolumeOptions {
  double forearm_radius_m = 0.2, forearm_stretch = 3.0;
  double upper_arm_radius_m = 0.2, upper_arm_stretch = 1.5;
  double thigh_base_radius_m = 0.2, thigh_top_radius_m = 0.15, thigh_stretch = 1.25;
  double shin_radius_m = 0.15, shin_stretch = 1.5;
  double torso_radius_m = 0.4;
  double head_radius_factor = 1.25;
  double min_score = 0.0;
  /// Cylinder and sphere tessellation.
  int slices = 12;
  /// Square dilation of the mask, in pixels (0: none, as the original).
  int dilation_px = 0;

  template <typename V>
  void Visit(V& v) {
    v("forearm_radius_m", forearm_radius_m, "radius around elbow -> wrist (m)");
    v("forearm_stretch", forearm_stretch, "forearm length factor (covers the hand)");
    v("upper_arm_radius_m", upper_arm_radius_m, "radius around shoulder -> elbow (m)");
    v("upper_arm_stretch", upper_arm_stretch, "upper arm length factor");
    v("thigh_base_radius_m", thigh_base_radius_m, "radius at the hip (m)");
    v("thigh_top_radius_m", thigh_top_radius_m, "radius at the knee (m)");
    v("thigh_stretch", thigh_stretch, "thigh length factor");
    v("shin_radius_m", shin_radius_m, "radius around knee -> ankle (m)");
    v("shin_stretch", shin_stretch, "shin length factor (covers the foot)");
    v("torso_radius_m", torso_radius_m, "radius around nose -> mid-hip (m)");
    v("head_radius_factor", head_radius_factor, "head sphere radius / |nose - neck|");
    v("min_score", min_score, "keypoints below this score are not used");
    v("slices", slices, "tessellation of cylinders and spheres");
    v("dilation_px", dilation_px, "square dilation of the mask (pixels)");
  }
  Status Validate() const;
};

class PeopleMasker {
 public:
  virtual ~PeopleMasker() = default;
  /// The people mask of `frame` (its colour camera and pose) given the people's skeletons.
  /// Thread-safe.
  virtual StatusOr<Mask> MakeMask(const Frame& frame,
                                  const std::vector<Skeleton>& skeletons) const = 0;
};

class BoundingVolumeMasker final : public PeopleMasker {
 public:
  /// Options must be valid.
  explicit BoundingVolumeMasker(const BoundingVolumeOptions& options);
  StatusOr<Mask> MakeMask(const Frame& frame,
                          const std::vector<Skeleton>& skeletons) const override;

 private:
  BoundingVolumeOptions options_;
};

/// "bounding_volumes", or "body_silhouettes" (body_silhouette_masker.h: the default body model,
/// `options.dilation_px`).
StatusOr<std::unique_ptr<PeopleMasker>> MakePeopleMasker(const std::string& type,
                                                         const BoundingVolumeOptions& options);

}  // namespace hybridmap::people
