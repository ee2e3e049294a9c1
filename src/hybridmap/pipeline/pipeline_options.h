#pragma once
/// The options of the frame pipeline (pipeline/frame_pipeline.h), one tree for `hybridmap run`
/// and `hybridmap serve`: both configs derive from PipelineOptions, so every pipeline key has
/// the same name in both (depth, mvs, postprocess, people_masks, people.*, maps).

#include <string>

#include "hybridmap/core/config.h"
#include "hybridmap/core/status.h"
#include "hybridmap/depth/depth_estimator.h"
#include "hybridmap/depth/postprocess.h"
#include "hybridmap/mapping/free_space.h"
#include "hybridmap/mapping/map_set.h"
#include "hybridmap/people/body_fitting.h"
#include "hybridmap/people/masker_options.h"
#include "hybridmap/people/remote_detector_options.h"
#include "hybridmap/people/skeleton_detector.h"
#include "hybridmap/people/tracker.h"

namespace hybridmap {

/// Who drives the pipeline: `run` over a sequence in order, or `serve` over a session's queue.
/// A few features need the whole sequence (its ground truth, a second pass) and are offline
/// only; Validate names them.
enum class PipelineSide { kOffline, kLive };

/// The people half of the pipeline: detection, tracking, bodies, and masks from the skeletons.
struct PeopleOptions {
  /// "none", "movenet", "movenet_blazepose" (see people::SkeletonDetectorOptions),
  /// "ground_truth" (offline: a sim sequence's own skeletons) or "remote" (a detector service in
  /// another process, net/remote_detector.h).
  std::string detector = "none";
  /// World z points up and z = 0 is the floor (as in `sim` sequences): lets the detector stand
  /// people on the floor when there is no depth. In `serve` a gravity-aligned client's session
  /// has it too.
  bool floor_known = false;
  people::SkeletonDetectorOptions detection;
  people::RemoteDetectorOptions remote;
  people::SkeletonTrackerOptions tracking;
  /// people_masks = skeletons: the masker (type, union_of, dilation_px, segmentation: the
  /// section `masker`); its bounding volumes are the section `bounding_volumes`.
  people::PeopleMaskerOptions masker;
  /// The masker also masks the tracked people the detector did not find in the frame, where
  /// the tracker expects them, for this long after they were last seen (s; 0 = only the
  /// frame's detections). With the detector's mask-only people (detection.
  /// mask_min_person_score) it is what covers people the camera comes close to.
  double mask_unseen_s = 2.0;
  /// people_masks = skeletons: also mask the depth points lying in the space the octree has
  /// seen free (mapping/free_space.h: people without a skeleton; needs maps.use_octree).
  FreeSpaceOptions free_space;
  /// An OctoMap file (".ot", with log-odds) that the free space and its veto read: a map of the
  /// room made before, whose log-odds add to the live octree's (free_space_map_with_live), or
  /// the octree of a first pass over the same sequence, read alone (space seen free later on;
  /// then free_space_map_with_live = false and free_space.own_hits = 1). Empty: the live octree.
  std::string free_space_map;
  bool free_space_map_with_live = true;
  /// Offline, twice the time: a first pass over the sequence (into first_pass/ of the output:
  /// octree only, no masks or bodies written) fuses the octree that the second pass's free
  /// space reads instead of the live one: the space seen free anywhere in the sequence, also
  /// after the frame. Needs free_space.enabled; not with free_space_map.
  bool free_space_two_pass = false;
  /// The first pass's octree also carves the free space in front of depth beyond
  /// maps.octree.max_depth_m, every n-th pixel (its maps.octree.far_free_stride_px; 0 = as
  /// the second pass's).
  int first_pass_far_free_stride_px = 4;
  /// free_space_two_pass: the second pass's free_space.own_hits (the first pass's octree holds
  /// the frame's own depth where its masks missed people); the first pass's is 0.
  int second_pass_own_hits = 1;
  /// free_space_two_pass: the second pass also masks the people the first pass found in later
  /// frames, where they are expected up to this long before they came into view (a tracker run
  /// backwards in time over the first pass's detections; people entering the view, whom the
  /// detector finds only once they are well in; s, 0 = off).
  double second_pass_mask_ahead_s = 0.25;
  /// Offline: write the people masks used as masks/frame-NNNNNN.mask.png (for `hybridmap
  /// eval-masks`).
  bool write_masks = false;
  /// Fit a body (people/body_fitting.h) to every skeleton: its pose parameters go into
  /// skeletons.jsonl ("body"), and the bodies of the people still seen at the end into map.png.
  /// A skeleton that fails bodies.plausibility (people/body_plausibility.h; the up axis is +z
  /// with floor_known) gets no body, counted in metrics.json's "bodies_rejected".
  bool fit_bodies = true;
  people::BodyFittingOptions bodies;

  template <typename V>
  void Visit(V& v) {
    v("detector", detector,
      "skeleton detector: none, movenet, movenet_blazepose, ground_truth (run only) or remote",
      config::OneOf{"none, movenet, movenet_blazepose, ground_truth, remote"});
    v("floor_known", floor_known,
      "world z up and z = 0 the floor (sim sequences; serve: also gravity-aligned clients)");
    v("detection", detection, "skeleton detector options");
    v("remote", remote, "detector = remote: the detector service (hybridmap detect-serve)");
    v("tracking", tracking, "skeleton tracker options");
    v("bounding_volumes", masker.bounding_volumes, "people_masks = skeletons: the volumes");
    people::PeopleMaskerSelection selection{&masker};
    v("masker", selection, "people_masks = skeletons: bounding_volumes, segmentation or union");
    v("mask_unseen_s", mask_unseen_s,
      "people_masks = skeletons: also mask tracked people unseen up to this long (s; 0 = off)",
      config::Range{0.0, 60.0});
    v("free_space", free_space, "people_masks = skeletons: also mask what lies in free space");
    v("free_space_map", free_space_map,
      "people.free_space also reads this octree file (.ot): a map of the room made before");
    v("free_space_map_with_live", free_space_map_with_live,
      "free_space_map's log-odds add to the live octree's (false: the file alone)");
    v("free_space_two_pass", free_space_two_pass,
      "run only: people.free_space reads the octree of a first pass over the sequence");
    v("first_pass_far_free_stride_px", first_pass_far_free_stride_px,
      "free_space_two_pass: the first pass's maps.octree.far_free_stride_px (0 = the same)",
      config::Range{0, 64});
    v("second_pass_own_hits", second_pass_own_hits,
      "free_space_two_pass: the second pass's free_space.own_hits", config::Range{0, 3});
    v("second_pass_mask_ahead_s", second_pass_mask_ahead_s,
      "free_space_two_pass: also mask people found later, this long before (s; 0 = off)",
      config::Range{0.0, 60.0});
    v("write_masks", write_masks, "run only: write the people masks into masks/");
    v("fit_bodies", fit_bodies, "fit bodies to the skeletons (skeletons.jsonl, map.png)");
    v("bodies", bodies, "body fitting options");
  }
  Status Validate(PipelineSide side = PipelineSide::kOffline) const;
};

/// Everything the per-frame steps are configured with.
struct PipelineOptions {
  /// Thread budget of one pipeline's fusion and multi-view stereo (in `serve`, each session's).
  int threads = 2;
  /// Where depth comes from: "sensor" (the frame's depth image; `run` fails on a sequence
  /// without, `serve` counts such frames without fusing them), "mvs" (multi-view stereo from
  /// the colour images and poses, configured by `mvs`) or "auto" (sensor when the frame has
  /// depth, otherwise mvs).
  std::string depth = "auto";
  /// The multi-view stereo estimator (used when depth resolves to mvs).
  DepthEstimatorOptions mvs;
  /// Post-processing of estimated depth (the paper's steps, each switchable).
  PostProcessOptions postprocess;
  /// Also post-process sensor depth (the original system only truncates it).
  bool postprocess_sensor_depth = false;
  /// People masks used to depopulate depth before post-processing and fusion: "none",
  /// "skeletons" (people.masker on the detected skeletons: their bounding volumes by default;
  /// needs people.detector), or "sequence" (offline: the masks the sequence ships,
  /// frame-%06d.mask.png: the ground truth of synthetic sequences, i.e. a perfect masker, for
  /// evaluation).
  std::string people_masks = "none";
  PeopleOptions people;
  MapSetOptions maps;

  template <typename V>
  void Visit(V& v) {
    v("threads", threads, "thread budget for fusion and multi-view stereo", config::Range{1, 256});
    v("depth", depth, "depth source: sensor, mvs or auto (sensor if the frame has depth)",
      config::OneOf{"sensor, mvs, auto"});
    v("mvs", mvs, "multi-view stereo depth");
    v("postprocess", postprocess, "post-processing of estimated depth");
    v("postprocess_sensor_depth", postprocess_sensor_depth, "post-process sensor depth too");
    v("people_masks", people_masks,
      "depopulate depth with people masks: none, skeletons or sequence (run only)",
      config::OneOf{"none, skeletons, sequence"});
    v("people", people, "skeleton detection, tracking, bodies and masks (skeletons.jsonl)");
    v("maps", maps, "static maps");
  }
  Status Validate(PipelineSide side = PipelineSide::kOffline) const;
};

}  // namespace hybridmap
