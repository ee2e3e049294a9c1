#pragma once
/// Writing a map set's outputs into a folder, shared by `hybridmap serve` sessions:
/// the maps' files (mesh.ply, mesh.glb, octree.bt, octree.ot) and map.png.

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "hybridmap/core/config.h"
#include "hybridmap/core/status.h"
#include "hybridmap/mapping/map_set.h"
#include "hybridmap/people/body_fitting.h"
#include "hybridmap/people/skeleton.h"

namespace hybridmap {

/// map.png: the overview picture of the map.
struct PictureOptions {
  int width_px = 1280;
  int height_px = 960;
  double fov_deg = 60.0;

  template <typename V>
  void Visit(V& v) {
    v("width_px", width_px, "map.png width (pixels)", config::Range{16, 8192});
    v("height_px", height_px, "map.png height (pixels)", config::Range{16, 8192});
    v("fov_deg", fov_deg, "horizontal field of view of the overview camera (degrees)",
      config::Range{5.0, 170.0});
  }
  Status Validate() const;
};

/// The people drawn over the static map in map.png: every track's path (the mid-hip, or the
/// keypoints' mean, over time) in the track's colour, the latest skeleton (its bones) of the
/// tracks still seen in the last second, and optionally posed body meshes (world, vertex
/// colours) rendered with the map.
struct PeopleOverlay {
  struct Track {
    int id = -1;  // picks the colour
    /// The newest skeleton, or with bodies fitted the newest that got a body (empty while none
    /// has: a skeleton refused a body, say an implausible one, is not drawn).
    people::Skeleton last;
    double last_seen_s = 0;
    std::vector<Eigen::Vector3d> path;
    /// The body fitted to `last`, when there is one.
    std::optional<people::BodyPose> body;
  };
  std::vector<Track> tracks;
  std::vector<TriangleMesh> bodies;
  double latest_s = 0;  // the newest frame's time
  bool empty() const { return tracks.empty() && bodies.empty(); }
};

/// Collects a PeopleOverlay from the tracked skeletons of successive frames (untracked ones,
/// track id -1, are not drawn). Not thread-safe.
class PeopleHistory {
 public:
  /// `source` tells apart the trackers of several sources (sessions of one shared map);
  /// `bodies` is empty or parallel to `skeletons`.
  void Add(double timestamp_s, const std::vector<people::Skeleton>& skeletons, int source = 0,
           const std::vector<std::optional<people::BodyPose>>& bodies = {});
  const PeopleOverlay& overlay() const { return overlay_; }

 private:
  PeopleOverlay overlay_;
  std::map<std::pair<int, int>, size_t> index_;  // (source, track id) -> in overlay_.tracks
};

/// Poses (with `fitter`) the bodies of the tracks still seen in the last second into
/// `overlay->bodies`, each tinted with its track's colour.
void AddRecentBodies(const people::BodyFitter& fitter, PeopleOverlay* overlay);

/// Saves every map of `maps` and, when it has a TSDF, a picture of its mesh seen from above
/// along the cameras' mean viewing direction (`poses`: the fused frames' world_from_camera).
/// Appends the names of the files written to `outputs`.
/// `people` (optional) is drawn over it.
Status WriteMapOutputs(MapSet& maps, const std::vector<Rigid3d>& poses,
                       const PictureOptions& picture, const std::filesystem::path& directory,
                       std::vector<std::string>* outputs, const PeopleOverlay* people = nullptr);

/// The overview picture alone.
Status WriteMapPicture(const TriangleMesh& mesh, const std::vector<Rigid3d>& poses,
                       const PictureOptions& options, const std::filesystem::path& path,
                       const PeopleOverlay* people = nullptr);
/// The overview picture as an image.
ColorImage RenderMapPicture(const TriangleMesh& mesh, const std::vector<Rigid3d>& poses,
                            const PictureOptions& options, const PeopleOverlay* people = nullptr);

}  // namespace hybridmap
