#pragma once
/// The options of every people masker, with the type that MakePeopleMasker (people_masker.h)
/// makes. Apart from people_masker.h because the body-silhouette masker's options need the
/// masker interface.

#include <string>

#include "hybridmap/core/config.h"
#include "hybridmap/core/status.h"
#include "hybridmap/people/body_silhouette_masker.h"
#include "hybridmap/people/people_masker.h"

namespace hybridmap::people {

/// Which masker, and the options of every type (only the chosen ones are used).
struct PeopleMaskerOptions {
  /// "bounding_volumes", "segmentation", "body_silhouettes", "depth_volumes" or "union"
  /// (people_masker.h).
  std::string type = "bounding_volumes";
  /// type "union": the maskers ORed, comma-separated (any types but "union").
  std::string union_of = "segmentation,bounding_volumes";
  /// type union: 0 = the OR of every part. Above 0: the first part's mask, and each piece of
  /// the others (one bounding volume: a limb, the torso, the head; for other maskers one
  /// person's mask) where the first's mask covers less than this share of it (a fallback for
  /// the people and limbs that, say, the segmentation misses).
  double union_fallback_share = 0.0;
  /// The fallback's pieces: "parts" (each bounding volume, for the other maskers each person)
  /// or "people" (each person's mask).
  std::string union_fallback_pieces = "parts";
  /// Refinement of the mask by colour (before the dilation): "none", or "grabcut" (OpenCV's
  /// GrabCut per person region: the mask is probable foreground, a band of `refine_band_px`
  /// around it probable background, the rest of the region background; the result is what
  /// GrabCut labels foreground).
  std::string refine = "none";
  int refine_band_px = 12;
  int refine_iterations = 1;
  /// grabcut: a piece larger than this many pixels is cut at a smaller scale (0 = full size).
  int refine_max_pixels = 0;
  /// grabcut: the mask's pixels farther than this inside its edge are sure foreground, which
  /// GrabCut keeps (pixels; 0 = all probable foreground, GrabCut may drop any of them).
  int refine_keep_px = 0;
  /// grabcut: the pixels of this masker's mask (a single type, usually "depth_volumes"; empty =
  /// none) join the mask as sure foreground, which GrabCut keeps.
  std::string refine_keep = "";
  /// Square dilation of the final mask (pixels; 0 = none).
  int dilation_px = 0;
  BoundingVolumeOptions bounding_volumes;
  SegmentationMaskerOptions segmentation;
  BodySilhouetteOptions body_silhouettes;
  DepthVolumeOptions depth_volumes;

  template <typename V>
  void Visit(V& v) {
    VisitSelection(v);
    v("bounding_volumes", bounding_volumes, "type bounding_volumes: the volumes");
  }
  /// Every field but `bounding_volumes` (hybridmap run keeps those at people.bounding_volumes,
  /// where they were before maskers had types; see PeopleMaskerSelection).
  template <typename V>
  void VisitSelection(V& v) {
    v("type", type,
      "people masker: bounding_volumes, segmentation, body_silhouettes, depth_volumes or union",
      config::OneOf{"bounding_volumes, segmentation, body_silhouettes, depth_volumes, union"});
    v("union_of", union_of, "type union: the maskers ORed, comma-separated");
    v("union_fallback_share", union_fallback_share,
      "type union: 0 = OR all; else the first, the others' pieces where it covers less (0-1)",
      config::Range{0.0, 1.0});
    v("union_fallback_pieces", union_fallback_pieces,
      "type union: fallback pieces: parts (each volume) or people", config::OneOf{"parts, people"});
    v("refine", refine, "mask refinement by colour: none or grabcut",
      config::OneOf{"none, grabcut"});
    v("refine_band_px", refine_band_px, "grabcut: band around the mask it may grow into (px)",
      config::Range{1, 100});
    v("refine_iterations", refine_iterations, "grabcut: iterations", config::Range{1, 20});
    v("refine_max_pixels", refine_max_pixels,
      "grabcut: larger pieces are cut at a smaller scale (pixels; 0 = full size)");
    v("refine_keep_px", refine_keep_px,
      "grabcut: the mask deeper than this inside its edge is kept (pixels; 0 = none)",
      config::Range{0, 100});
    v("refine_keep", refine_keep,
      "grabcut: a masker whose mask joins as sure foreground (e.g. depth_volumes; empty = none)");
    v("dilation_px", dilation_px, "square dilation of the mask (pixels)", config::Range{0, 100});
    v("segmentation", segmentation, "type segmentation: the learned person segmentation");
    v("body_silhouettes", body_silhouettes, "type body_silhouettes: the fitted bodies");
    v("depth_volumes", depth_volumes, "type depth_volumes: the depth inside the volumes");
  }
  Status Validate() const;
};

/// A config section of the PeopleMaskerOptions fields other than `bounding_volumes`.
struct PeopleMaskerSelection {
  PeopleMaskerOptions* options;
  template <typename V>
  void Visit(V& v) {
    options->VisitSelection(v);
  }
};

}  // namespace hybridmap::people
