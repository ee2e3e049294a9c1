#pragma once
/// Offline mode: drives the static mapping pipeline from a frame source, in order, with no
/// drops, so that results are reproducible and evaluations exact. Writes one output folder:
/// mesh.ply, mesh.glb, octree.bt, octree.ot, config.yaml, metrics.json and map.png.

#include <array>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "hybridmap/core/config.h"
#include "hybridmap/core/status.h"
#include "hybridmap/io/sequence.h"
#include "hybridmap/pipeline/frame_pipeline.h"
#include "hybridmap/pipeline/pipeline_options.h"
#include "hybridmap/server/map_outputs.h"

namespace hybridmap {

/// Everything `hybridmap run` can be configured with (YAML file and --set key=value): the
/// pipeline's options (the same keys as `serve`'s) and the run's own.
struct RunConfig : PipelineOptions {
  /// Use the first `max_frames` frames (0 = all) of every `frame_stride`-th frame.
  int max_frames = 0;
  int frame_stride = 1;
  /// First position in the sequence to use.
  int first_frame = 0;
  /// Write the depth that is fused, per frame, as depth/frame-NNNNNN.depth.png (16-bit mm) and
  /// depth/camera.txt (its intrinsics), for `hybridmap eval-depth`.
  bool write_depth = false;
  PictureOptions picture;

  template <typename V>
  void Visit(V& v) {
    v("first_frame", first_frame, "first position in the sequence to use",
      config::Range{0, 100000000});
    v("max_frames", max_frames, "number of frames to use (0 = all)", config::Range{0, 100000000});
    v("frame_stride", frame_stride, "use every n-th frame", config::Range{1, 100000});
    PipelineOptions::Visit(v);
    v("write_depth", write_depth, "write the fused depth images into depth/");
    v("picture", picture, "map.png");
  }
  Status Validate() const;
};

struct RunProgress {
  int done = 0;
  int total = 0;
  double elapsed_s = 0;
};

struct RunResult {
  int frames = 0;
  int frames_integrated = 0;
  int frames_without_depth = 0;
  /// Frames not fused, per NotFused reason (index 0 stays 0).
  std::array<size_t, kNotFusedCount> not_fused{};
  /// Valid depth pixels removed by people masks.
  size_t depopulated_pixels = 0;
  /// Mask pixels added by people.free_space (before depopulation; colour-image pixels).
  size_t free_space_pixels = 0;
  /// Mask pixels people.free_space's veto removed (in space seen occupied).
  size_t occupied_veto_pixels = 0;
  /// Skeletons detected (summed over frames) and tracks started.
  size_t skeletons = 0;
  size_t unplaced = 0;  // people seen in 2D only, summed over frames
  int tracks = 0;
  /// Skeletons a body was fitted to (people.fit_bodies).
  size_t bodies = 0;
  /// Skeletons that got no body for being implausible (people.bodies.plausibility), per
  /// people::Implausibility (index 0, kNone, stays 0); metrics.json's "bodies_rejected".
  std::array<size_t, people::kImplausibilityCount> bodies_rejected{};
  /// "sensor" or "mvs": what `depth` resolved to.
  std::string depth_source;
  double wall_time_s = 0;
  std::filesystem::path metrics_path;
  /// Names of the files written into the output folder.
  std::vector<std::string> outputs;
};

/// Runs the pipeline over `source` and writes every output into `output_dir` (created).
/// `progress` (may be empty) is called after each frame.
StatusOr<RunResult> RunOffline(const FrameSource& source, const RunConfig& config,
                               const std::filesystem::path& output_dir,
                               const std::function<void(const RunProgress&)>& progress = {});

}  // namespace hybridmap
