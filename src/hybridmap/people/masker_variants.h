#pragma once
/// Masker settings that docs/evaluation/people-masks.md measures by name, as config overrides of
/// PeopleMaskerOptions (masker_options.h), shared by people_masks_test and masker_benchmark.

#include <string>
#include <vector>

namespace hybridmap::people {

/// Body-sized bounding volumes (about the synthetic people's limb radii; the hands, feet and
/// head a little short): too tight alone, a good fallback for the segmentation.
inline std::vector<std::string> BodySizedVolumes() {
  return {"bounding_volumes.forearm_radius_m=0.07",    "bounding_volumes.forearm_stretch=1.4",
          "bounding_volumes.upper_arm_radius_m=0.08",  "bounding_volumes.upper_arm_stretch=1.1",
          "bounding_volumes.thigh_base_radius_m=0.12", "bounding_volumes.thigh_top_radius_m=0.09",
          "bounding_volumes.thigh_stretch=1.1",        "bounding_volumes.shin_radius_m=0.08",
          "bounding_volumes.shin_stretch=1.2",         "bounding_volumes.torso_radius_m=0.2",
          "bounding_volumes.head_radius_factor=0.6"};
}

/// Volumes a third of the way from the body-sized ones to the original's: loose enough to cover
/// what the segmentation and the silhouettes miss, tight enough for GrabCut to trim (chosen on
/// the tuning sequences of docs/evaluation/people-masks.md).
inline std::vector<std::string> MiddleVolumes() {
  return {"bounding_volumes.forearm_radius_m=0.113",    "bounding_volumes.forearm_stretch=1.928",
          "bounding_volumes.upper_arm_radius_m=0.120",  "bounding_volumes.upper_arm_stretch=1.232",
          "bounding_volumes.thigh_base_radius_m=0.146", "bounding_volumes.thigh_top_radius_m=0.110",
          "bounding_volumes.thigh_stretch=1.149",       "bounding_volumes.shin_radius_m=0.103",
          "bounding_volumes.shin_stretch=1.299",        "bounding_volumes.torso_radius_m=0.266",
          "bounding_volumes.head_radius_factor=0.815"};
}

/// `overrides` joined by spaces after `head`.
inline std::string JoinOverrides(std::string head, const std::vector<std::string>& overrides) {
  for (const std::string& o : overrides) head += " " + o;
  return head;
}

}  // namespace hybridmap::people
