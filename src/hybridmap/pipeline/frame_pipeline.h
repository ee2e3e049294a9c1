#pragma once
/// The per-frame pipeline, one for `hybridmap run` and `hybridmap serve`: what turns one posed
/// frame into map evidence, skeletons and bodies. `run` drives it over a sequence in order,
/// each `serve` session over its queue; both are thin loops around Process.
///
/// The steps, always in this order (docs/architecture.md says why):
///   1. people detection (on the frame's colour and sensor depth) in parallel with depth
///      (the sensor's, or multi-view stereo against the keyframes);
///   2. COCO-17 people placed again on the estimated depth (detection ran without it);
///   3. tracking (the people to publish, and the people to mask: the frame's, lost tracks,
///      people found later in a second pass), plausibility and bodies;
///   4. the people mask (the masker, or the sequence's own), then the map's evidence (the
///      octree's occupied space leaves it, its free space joins it);
///   5. depopulation of the depth by the mask;
///   6. post-processing (estimated depth; sensor depth when asked);
///   7. fusion into the map set.
///
/// Threads: Process runs on the caller's thread; detection runs on the pipeline's one people
/// thread while multi-view stereo runs (on `threads` of the pool). Nothing else is started.

#include <array>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "hybridmap/core/frame.h"
#include "hybridmap/core/status.h"
#include "hybridmap/core/thread_pool.h"
#include "hybridmap/core/timing.h"
#include "hybridmap/depth/depth_estimator.h"
#include "hybridmap/depth/depth_metrics.h"
#include "hybridmap/depth/postprocess.h"
#include "hybridmap/mapping/map_set.h"
#include "hybridmap/people/body_fitting.h"
#include "hybridmap/people/body_plausibility.h"
#include "hybridmap/people/people_masker.h"
#include "hybridmap/people/skeleton_detector.h"
#include "hybridmap/people/tracker.h"
#include "hybridmap/pipeline/map_people_masks.h"
#include "hybridmap/pipeline/pipeline_options.h"

namespace hybridmap {

/// Why a frame was not fused.
enum class NotFused {
  kNone = 0,
  kNoSensorDepth,   // depth = sensor and the frame has none
  kNoDepthYet,      // multi-view stereo found no keyframe with enough baseline (the camera has
                    // not moved enough yet)
  kPostProcessed,   // post-processing dropped the image (the first frame, or too few valid)
  kIntegrateFailed  // the maps refused it (logged)
};
inline constexpr size_t kNotFusedCount = 5;
/// "no_sensor_depth", "no_depth_yet", "post_processed", "integrate_failed".
const char* NotFusedName(NotFused reason);
/// What each reason means, for logs.
const char* NotFusedExplanation(NotFused reason);

/// Counts summed over the frames processed.
struct PipelineStats {
  size_t frames = 0;
  size_t fused = 0;
  std::array<size_t, kNotFusedCount> not_fused{};  // indexed by NotFused (0 stays 0)
  size_t depopulated_pixels = 0;                   // valid depth pixels removed by the people masks
  size_t free_space_pixels = 0;                    // mask pixels added by people.free_space
  size_t occupied_veto_pixels = 0;                 // mask pixels its veto removed
  size_t detection_frames = 0;                     // frames people were detected in
  size_t skeletons = 0;                            // published skeletons, summed over frames
  /// People seen in the image but not placed in the world (no depth, the floor not known),
  /// summed over frames: in skeletons.jsonl's "unplaced", neither tracked nor published.
  size_t unplaced = 0;
  int tracks = 0;     // tracks started
  size_t bodies = 0;  // skeletons a body was fitted to
  /// Skeletons refused a body as implausible, per people::Implausibility (0 stays 0).
  std::array<size_t, people::kImplausibilityCount> bodies_rejected{};
  size_t without_depth() const;  // not fused for want of depth (every reason but the maps')
};

/// One frame's results.
struct FrameOutcome {
  NotFused not_fused = NotFused::kNone;
  bool fused() const { return not_fused == NotFused::kNone; }
  /// The depth fused (after depopulation and post-processing), when there was depth.
  std::optional<DepthImage> depth;
  PinholeCamera depth_camera;
  /// The people mask (people_masks = skeletons or sequence), the colour image's size.
  std::optional<Mask> mask;
  /// With a detector: the frame's detections (as found, before tracking) and the published
  /// skeletons with their bodies (parallel; empty without body fitting).
  bool detected = false;
  std::vector<people::DetectedPerson> detections;
  std::vector<people::Skeleton> skeletons;
  std::vector<std::optional<people::BodyPose>> bodies;
};

/// Step 3's bodies: one per skeleton (parallel to `skeletons`), none for a skeleton that fails
/// the plausibility check (the up axis +z when `floor_known`) or cannot be fitted. Counts into
/// `stats` (may be null). Thread-safe (the fitter is).
std::vector<std::optional<people::BodyPose>> FitBodies(
    const people::BodyFitter& fitter, const std::vector<people::Skeleton>& skeletons,
    bool floor_known, int frame_index, PipelineStats* stats = nullptr);

/// The pipeline's parts that may be shared (each thread-safe), made by MakePipelineParts or
/// given by the caller (a remote detector, a fake in tests).
struct PipelineParts {
  std::shared_ptr<const people::SkeletonDetector> detector;  // null: no people
  std::shared_ptr<const people::PeopleMasker> masker;        // people_masks = skeletons
  std::shared_ptr<const MapPeopleMasks> map_masks;           // people.free_space
  std::shared_ptr<const people::BodyFitter> fitter;          // people.fit_bodies
};

/// The masker, the map's masks and the body fitter of `options` (the detector is the caller's:
/// `detector`, which may be null when options.people.detector is none). `free_space_map`
/// overrides options.people.free_space_map (a first pass's octree, read alone).
StatusOr<PipelineParts> MakePipelineParts(const PipelineOptions& options,
                                          std::shared_ptr<const people::SkeletonDetector> detector,
                                          const std::string& free_space_map_override = {});

/// Where frames are fused: a map set, and the mutex that guards it when others read or fuse
/// into it meanwhile (null: the pipeline's alone).
struct PipelineTarget {
  MapSet* maps = nullptr;
  std::mutex* mutex = nullptr;
};

class FramePipeline {
 public:
  /// `options` must be valid. `floor_known`: world z up and z = 0 the floor (the run's option,
  /// or a gravity-aligned session). `pool` (may be null: one is made of options.threads when
  /// multi-view stereo is first needed) runs the estimator. `timings` (may be null) gets each
  /// step's time.
  FramePipeline(const PipelineOptions& options, PipelineParts parts, PipelineTarget target,
                bool floor_known, ThreadPool* pool = nullptr, StageStats* timings = nullptr);
  ~FramePipeline();
  FramePipeline(const FramePipeline&) = delete;
  FramePipeline& operator=(const FramePipeline&) = delete;

  /// The detection step alone: the people in `frame` (its colour, pose and sensor depth at the
  /// colour size). Thread-safe; what a live skeleton worker runs on the newest frame. Fails
  /// without a detector.
  StatusOr<std::vector<people::DetectedPerson>> Detect(const Frame& frame) const;

  /// Every step on one frame (in time order); when its sensor depth is the depth used, it moves
  /// from `frame` into the outcome. `detections`: Detect's result on this frame when
  /// it was already run (null: detected here). `also_mask`: people to mask as well (null:
  /// none; a second pass's people found later), not spared by the map's veto. Fails on an
  /// error that would fail again on the next frame (a broken masker, say); a frame that cannot
  /// be fused is an outcome, not an error.
  StatusOr<FrameOutcome> Process(Frame& frame,
                                 const std::vector<people::DetectedPerson>* detections = nullptr,
                                 const std::vector<people::Skeleton>* also_mask = nullptr);

  const PipelineStats& stats() const { return stats_; }
  bool estimates_depth() const { return estimator_ != nullptr; }
  /// With multi-view stereo on frames that also have sensor depth: the estimates against it
  /// (raw: as estimated; fused: after depopulation and post-processing, frames without an
  /// estimate counted missing).
  const DepthMetricsAccumulator& raw_depth_metrics() const { return raw_metrics_; }
  const DepthMetricsAccumulator& fused_depth_metrics() const { return fused_metrics_; }
  const PipelineParts& parts() const { return parts_; }

 private:
  // The people thread: runs one job at a time for Process.
  void PeopleLoop();
  void StartPeopleJob(std::function<void()> job);
  void WaitPeopleJob();
  StatusOr<bool> Depth(Frame& frame, FrameOutcome* out);
  void TrackAndFit(const Frame& frame, std::vector<people::DetectedPerson> found,
                   const std::vector<people::Skeleton>* also_mask, FrameOutcome* out,
                   std::vector<people::Skeleton>* to_mask, size_t* spared_people);
  Status Mask(Frame& frame, const std::vector<people::Skeleton>& to_mask, size_t spared_people,
              FrameOutcome* out);

  const PipelineOptions options_;
  const PipelineParts parts_;
  const PipelineTarget target_;
  const bool floor_known_;
  const bool mask_people_;
  ThreadPool* pool_;
  std::unique_ptr<ThreadPool> own_pool_;
  StageStats* const timings_;
  std::unique_ptr<DepthEstimator> estimator_;  // made on the first frame that needs it
  DepthPostProcessor postprocessor_;
  people::SkeletonTracker tracker_;
  DepthMetricsAccumulator raw_metrics_, fused_metrics_;
  PipelineStats stats_;

  std::thread people_thread_;  // started on the first parallel detection
  std::mutex people_mutex_;
  std::condition_variable people_cv_;
  std::function<void()> people_job_;  // guarded by people_mutex_
  bool people_busy_ = false;          // guarded by people_mutex_
  bool people_stop_ = false;          // guarded by people_mutex_
};

}  // namespace hybridmap
