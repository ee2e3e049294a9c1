#pragma once
/// The map's free space as a test for moving things: a depth point that lies where the occupancy
/// octree has seen empty space, again and again, cannot be the static room (every earlier ray
/// through a static surface would have ended on it), so it is something that moved there: a
/// person the people masker missed (no skeleton: out of the detector's reach, cut by the image
/// border), or a depth outlier. The pixels of such points join the people mask before fusion
/// (`run`'s and `serve`'s people.free_space, server/map_people_masks.h). Conversely a mask
/// pixel whose point lies where the octree has seen a surface again and again is the static
/// room, which a loose mask took in: the veto takes it off the mask.

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"
#include "hybridmap/mapping/octree_map.h"

namespace hybridmap {

/// A point is in free space when the octree leaf it falls in, its `cell_neighbours` leaves
/// (all 26 around it by default) and the leaves behind it along its ray up to `behind_m` all
/// have an occupancy log-odds at most `max_log_odds` (seen free more often than occupied;
/// OctoMap's miss is -0.41). A static surface always has an occupied or unknown leaf next to
/// its points (the surface's own leaves, the unseen space behind it); a person who walked into
/// space the camera saw empty has none.
///
/// The depth is tested every `stride_px` pixels in x and y, but not at depth edges nor on
/// surfaces seen edge-on (see below). A tested pixel counts when at least `min_neighbours` of
/// its 8 tested neighbours are also in free space. Every pixel whose depth is within
/// `depth_tolerance_m` of a counted tested pixel of its own or a neighbouring cell joins the
/// mask (the full-resolution edges), and the mask then grows into the rest of the person (see
/// grow_m). Defaults chosen on the tuning sequences (docs/evaluation/people-masks.md, "Free
/// space").
struct FreeSpaceOptions {
  /// Off by default; needs maps.use_octree.
  bool enabled = false;
  double max_log_odds = -0.4;
  int cell_neighbours = 26;
  double behind_m = 0.0;
  int stride_px = 4;
  int min_neighbours = 1;
  double depth_tolerance_m = 0.15;
  /// A tested pixel whose 3 x 3 neighbours' depths spread more than this share of its depth is
  /// not tested: at depth edges sensors mix the near and the far surface into points between
  /// them (flying pixels), which lie in free space but are nobody.
  double max_edge_spread = 0.05;
  /// A tested pixel whose surface is seen more obliquely than this (the angle between its ray
  /// and its normal, from the neighbouring pixels' depth) is not tested: a surface seen edge-on
  /// lies in leaves that the rays passing just above it saw free.
  double max_incidence_deg = 75.0;
  /// The mask grows from its pixels across depth-continuous neighbours (depth steps up to
  /// `grow_step` of the depth) into the pixels whose point the octree has not seen occupied
  /// (free or unknown: a person's parts next to static things or where the map has not looked),
  /// up to `grow_m` from the pixel it grew from (m; 0 = no growth).
  double grow_m = 1.0;
  double grow_step = 0.03;
  /// The occupied space's veto: a mask pixel whose point lies in a leaf seen occupied this much
  /// (log-odds at or above it; one hit is +0.85) is the static room, and leaves the mask,
  /// unless it is in the `keep` mask given to AddFreeSpace (the depth inside the skeletons'
  /// volumes: feet on the floor, a hand on a table). 0 = off.
  double veto_log_odds = 1.5;
  /// A connected piece of the mask (4-connected) whose pixels with depth are vetoed at least
  /// this share leaves the mask whole: a segment on the room whose other pixels lie where the
  /// octree has not yet seen it occupied (0 = off).
  double veto_piece_share = 0.8;
  /// The octree already holds this many hits of the frame's own depth (a first pass over the
  /// same sequence, whose masks missed the pixel): the free test (max_log_odds) allows that
  /// many hits of the map's sensor model more (OctoMap's default: 0.85 each). The growth's stop
  /// and the veto are not changed. 0 for the live octree, which has not fused the frame yet.
  int own_hits = 0;

  template <typename V>
  void Visit(V& v) {
    v("enabled", enabled, "mask the depth points in the octree's free space (needs the octree)");
    v("max_log_odds", max_log_odds, "free: octree log-odds at most this (one miss: -0.41)");
    v("cell_neighbours", cell_neighbours, "leaves around the point's that must be free: 0, 6, 26");
    v("behind_m", behind_m, "the space this far behind a point must be free too (m)");
    v("stride_px", stride_px, "test every n-th pixel in x and y");
    v("min_neighbours", min_neighbours, "a tested pixel counts with this many of its 8 (0-8)");
    v("max_edge_spread", max_edge_spread,
      "depth edges (3x3 spread / depth above this) are skipped");
    v("max_incidence_deg", max_incidence_deg, "surfaces seen more obliquely are skipped (deg)");
    v("grow_m", grow_m, "growth from the free-space pixels into unoccupied space (m; 0 = none)");
    v("grow_step", grow_step, "growth: largest depth step between neighbours (share of depth)");
    v("veto_log_odds", veto_log_odds,
      "mask pixels in leaves seen occupied this much leave the mask (one hit: 0.85; 0 = off)");
    v("veto_piece_share", veto_piece_share,
      "a mask piece vetoed at least this share leaves whole (0-1; 0 = off)");
    v("own_hits", own_hits,
      "the map holds this many hits of the frame's own depth (a first pass): discounted");
    v("depth_tolerance_m", depth_tolerance_m,
      "pixels this close in depth to a counted one join (m)");
  }
  Status Validate() const;
};

/// The free-space pixels of `depth` (seen by `depth_camera` at `world_from_camera`) against
/// `map`, as a mask of `mask_width` x `mask_height` (the colour image's size; the depth camera is
/// the same camera, scaled, as DepopulateDepth assumes). Options must be valid. `also` (may be
/// null): a second octree of independent evidence (a map made before beside the live one) whose
/// log-odds add to `map`'s, leaf by leaf (a leaf unseen in one has the other's).
Mask FreeSpaceMask(const OctreeMap& map, const DepthImage& depth, const PinholeCamera& depth_camera,
                   const Rigid3d& world_from_camera, const FreeSpaceOptions& options,
                   int mask_width, int mask_height, const OctreeMap* also = nullptr);

struct FreeSpaceChange {
  size_t added = 0;    // mask pixels in free space
  size_t removed = 0;  // mask pixels vetoed (in occupied space)
};

/// When options.enabled and `map` is not null: the veto (veto_log_odds; `keep`, may be null,
/// the mask's size, holds the pixels it spares), then `*mask` |= FreeSpaceMask(...), both
/// against `map` and `also` (as FreeSpaceMask's).
FreeSpaceChange AddFreeSpace(const OctreeMap* map, const DepthImage& depth,
                             const PinholeCamera& depth_camera, const Rigid3d& world_from_camera,
                             const FreeSpaceOptions& options, Mask* mask,
                             const Mask* keep = nullptr, const OctreeMap* also = nullptr);

}  // namespace hybridmap
