#include "hybridmap/pipeline/frame_pipeline.h"

#include <fmt/format.h>

#include <algorithm>

#include "hybridmap/core/keypoint_set.h"
#include "hybridmap/core/log.h"
#include "hybridmap/mapping/depopulate.h"
#include "hybridmap/people/appearance.h"

namespace hybridmap {

const char* NotFusedName(NotFused reason) {
  switch (reason) {
    case NotFused::kNone:
      return "none";
    case NotFused::kNoSensorDepth:
      return "no_sensor_depth";
    case NotFused::kNoDepthYet:
      return "no_depth_yet";
    case NotFused::kPostProcessed:
      return "post_processed";
    case NotFused::kIntegrateFailed:
      return "integrate_failed";
  }
  return "unknown";
}

const char* NotFusedExplanation(NotFused reason) {
  switch (reason) {
    case NotFused::kNone:
      return "fused";
    case NotFused::kNoSensorDepth:
      return "depth = sensor and the frame has no depth image";
    case NotFused::kNoDepthYet:
      return "multi-view stereo found no keyframe with enough baseline (the camera has not moved "
             "enough since the first frame, or the poses do not move)";
    case NotFused::kPostProcessed:
      return "post-processing dropped the depth (the first frame with "
             "postprocess.temporal_drop_first, or too few valid pixels left)";
    case NotFused::kIntegrateFailed:
      return "the maps refused the frame";
  }
  return "unknown";
}

size_t PipelineStats::without_depth() const {
  return not_fused[static_cast<size_t>(NotFused::kNoSensorDepth)] +
         not_fused[static_cast<size_t>(NotFused::kNoDepthYet)] +
         not_fused[static_cast<size_t>(NotFused::kPostProcessed)];
}

std::vector<std::optional<people::BodyPose>> FitBodies(
    const people::BodyFitter& fitter, const std::vector<people::Skeleton>& skeletons,
    bool floor_known, int frame_index, PipelineStats* stats) {
  // The world's up axis for the plausibility check: +z where the floor is known.
  const std::optional<Eigen::Vector3d> up =
      floor_known ? std::optional<Eigen::Vector3d>(Eigen::Vector3d::UnitZ()) : std::nullopt;
  std::vector<std::optional<people::BodyPose>> bodies;
  for (const people::Skeleton& s : skeletons) {
    // An implausible skeleton (body_plausibility.h) gets no body, nor does one without the
    // keypoints that orient a body; both are still published and tracked.
    const people::PlausibilityResult plausible = fitter.CheckPlausibility(s, up);
    if (!plausible.plausible()) {
      HM_LOG_DEBUG("frame {}: track {} gets no body: {} ({})", frame_index, s.track_id,
                   people::ImplausibilityName(plausible.reason), plausible.detail);
      if (stats != nullptr) ++stats->bodies_rejected[static_cast<size_t>(plausible.reason)];
      bodies.push_back(std::nullopt);
      continue;
    }
    StatusOr<people::FittedBody> body = fitter.Fit(s);
    bodies.push_back(body.ok() ? std::optional(body->pose) : std::nullopt);
    if (stats != nullptr) stats->bodies += body.ok();
  }
  return bodies;
}

StatusOr<PipelineParts> MakePipelineParts(const PipelineOptions& options,
                                          std::shared_ptr<const people::SkeletonDetector> detector,
                                          const std::string& free_space_map_override) {
  PipelineParts parts;
  parts.detector = std::move(detector);
  if (options.people_masks == "skeletons") {
    HM_ASSIGN_OR_RETURN(std::unique_ptr<people::PeopleMasker> masker,
                        people::MakePeopleMasker(options.people.masker));
    parts.masker = std::move(masker);
    // A first pass's octree holds the frames before: it is read alone.
    const bool override_map = !free_space_map_override.empty();
    HM_ASSIGN_OR_RETURN(
        MapPeopleMasks map_masks,
        MapPeopleMasks::Make(options.people.free_space, options.people.masker.depth_volumes,
                             override_map ? free_space_map_override : options.people.free_space_map,
                             !override_map && options.people.free_space_map_with_live));
    parts.map_masks = std::make_shared<const MapPeopleMasks>(std::move(map_masks));
  }
  if (parts.detector != nullptr && options.people.fit_bodies) {
    HM_ASSIGN_OR_RETURN(people::BodyFitter fitter,
                        people::BodyFitter::Create(options.people.bodies));
    parts.fitter = std::make_shared<const people::BodyFitter>(std::move(fitter));
  }
  return parts;
}

FramePipeline::FramePipeline(const PipelineOptions& options, PipelineParts parts,
                             PipelineTarget target, bool floor_known, ThreadPool* pool,
                             StageStats* timings)
    : options_(options),
      parts_(std::move(parts)),
      target_(target),
      floor_known_(floor_known),
      mask_people_(options.people_masks == "skeletons" && parts_.detector != nullptr &&
                   parts_.masker != nullptr),
      pool_(pool),
      timings_(timings),
      postprocessor_(options.postprocess),
      tracker_(options.people.tracking) {}

FramePipeline::~FramePipeline() {
  {
    std::lock_guard<std::mutex> lock(people_mutex_);
    people_stop_ = true;
  }
  people_cv_.notify_all();
  if (people_thread_.joinable()) people_thread_.join();
}

void FramePipeline::PeopleLoop() {
  std::unique_lock<std::mutex> lock(people_mutex_);
  for (;;) {
    people_cv_.wait(lock, [&] { return people_stop_ || people_job_ != nullptr; });
    if (people_job_ == nullptr) return;  // stopping, nothing left
    std::function<void()> job = std::move(people_job_);
    people_job_ = nullptr;
    lock.unlock();
    job();
    lock.lock();
    people_busy_ = false;
    people_cv_.notify_all();
  }
}

void FramePipeline::StartPeopleJob(std::function<void()> job) {
  if (!people_thread_.joinable()) people_thread_ = std::thread([this] { PeopleLoop(); });
  {
    std::lock_guard<std::mutex> lock(people_mutex_);
    people_job_ = std::move(job);
    people_busy_ = true;
  }
  people_cv_.notify_all();
}

void FramePipeline::WaitPeopleJob() {
  std::unique_lock<std::mutex> lock(people_mutex_);
  people_cv_.wait(lock, [&] { return !people_busy_; });
}

StatusOr<std::vector<people::DetectedPerson>> FramePipeline::Detect(const Frame& frame) const {
  if (parts_.detector == nullptr) return FailedPreconditionError("the pipeline has no detector");
  people::DetectorFrame in;
  in.color = &frame.color;
  in.camera = frame.color_camera;
  in.world_from_camera = frame.world_from_camera;
  in.floor_known = floor_known_;
  in.frame_index = frame.index;
  in.timestamp_s = frame.timestamp_s;
  if (frame.depth.has_value() && frame.depth->width() == frame.color.width() &&
      frame.depth->height() == frame.color.height()) {
    in.depth = &*frame.depth;
  }
  HM_ASSIGN_OR_RETURN(std::vector<people::DetectedPerson> found, parts_.detector->Detect(in));
  // The clothes' colours, for the tracker to tell people apart.
  for (people::DetectedPerson& person : found) {
    if (person.world)
      person.world->appearance = people::MeasureAppearance(frame.color, person.image);
  }
  return found;
}

// Step 1's depth: the frame's own, or estimated. False: no depth (out->not_fused says why).
StatusOr<bool> FramePipeline::Depth(Frame& frame, FrameOutcome* out) {
  const bool estimate =
      options_.depth == "mvs" || (options_.depth == "auto" && !frame.depth.has_value());
  if (!estimate) {
    if (!frame.depth.has_value()) {
      out->not_fused = NotFused::kNoSensorDepth;
      return false;
    }
    // Detection has run: the depth moves out of the frame (no copy of it a frame).
    out->depth = std::move(frame.depth);
    frame.depth.reset();
    out->depth_camera = frame.depth_camera;
    return true;
  }
  if (estimator_ == nullptr) {
    if (pool_ == nullptr) {
      own_pool_ = std::make_unique<ThreadPool>(options_.threads);
      pool_ = own_pool_.get();
    }
    HM_ASSIGN_OR_RETURN(estimator_, MakeDepthEstimator(options_.mvs, pool_));
  }
  ScopedTimer t(timings_, "depth_estimation");
  HM_ASSIGN_OR_RETURN(std::optional<DepthEstimate> estimated, estimator_->Estimate(frame));
  if (!estimated.has_value()) {
    out->not_fused = NotFused::kNoDepthYet;
    return false;
  }
  if (frame.depth.has_value()) raw_metrics_.Add(estimated->depth, *frame.depth);
  out->depth = std::move(estimated->depth);
  out->depth_camera = estimated->camera;
  return true;
}

// Step 3: tracking, plausibility and bodies.
void FramePipeline::TrackAndFit(const Frame& frame, std::vector<people::DetectedPerson> found,
                                const std::vector<people::Skeleton>* also_mask, FrameOutcome* out,
                                std::vector<people::Skeleton>* to_mask, size_t* spared_people) {
  ScopedTimer t(timings_, "tracking");
  out->detected = true;
  out->detections = found;
  const size_t unplaced = static_cast<size_t>(std::count_if(
      found.begin(), found.end(),
      [](const people::DetectedPerson& p) { return !p.world.has_value() && !p.mask_only; }));
  if (unplaced > 0 && stats_.unplaced == 0) {
    if (floor_known_) {
      HM_LOG_WARN(
          "frame {}: {} people seen in the image cannot be placed in the world: no depth places "
          "them and too little of them is seen to stand them on the floor (ankles, hips, "
          "shoulders or knees); they go to skeletons.jsonl's \"unplaced\", untracked",
          frame.index, unplaced);
    } else {
      HM_LOG_WARN(
          "frame {}: {} people seen in the image cannot be placed in the world: no depth places "
          "them (the frame has none, or people.detection.use_depth is off) and the floor is not "
          "known (set people.floor_known=true for gravity-aligned poses, z = 0 the floor); they "
          "go to skeletons.jsonl's \"unplaced\", untracked",
          frame.index, unplaced);
    }
  }
  stats_.unplaced += unplaced;
  // The people to mask only when masking (no copies and no predictions otherwise).
  out->skeletons = people::TrackPeople(
      std::move(found), frame.timestamp_s, frame.world_from_camera.translation(),
      options_.people.mask_unseen_s, &tracker_, mask_people_ ? to_mask : nullptr);
  *spared_people = to_mask->size();  // the veto spares the people of this pass
  if (mask_people_ && also_mask != nullptr) {
    people::AddPeopleNotNear(*also_mask, tracker_.options().max_match_distance_m, to_mask);
  }
  ++stats_.detection_frames;
  stats_.skeletons += out->skeletons.size();
  for (const people::Skeleton& s : out->skeletons)
    stats_.tracks = std::max(stats_.tracks, s.track_id + 1);
  if (parts_.fitter == nullptr) return;
  ScopedTimer b(timings_, "body_fitting");
  out->bodies = FitBodies(*parts_.fitter, out->skeletons, floor_known_, frame.index, &stats_);
}

// Step 4: the people mask and the map's evidence.
Status FramePipeline::Mask(Frame& frame, const std::vector<people::Skeleton>& to_mask,
                           size_t spared_people, FrameOutcome* out) {
  if (options_.people_masks == "sequence") {
    if (!frame.people_mask.has_value()) {
      return FailedPreconditionError(fmt::format(
          "people_masks = sequence, but frame {} has no people mask (frame-{:06d}.mask.png)",
          frame.index, frame.index));
    }
    out->mask = frame.people_mask;
    return Status::Ok();
  }
  if (!mask_people_) return Status::Ok();
  StatusOr<hybridmap::Mask> made = [&] {
    ScopedTimer m(timings_, "people_mask");  // the masker alone (time per masker)
    return people::MakeMaskWithDepth(*parts_.masker, &frame, &out->depth, out->depth_camera,
                                     floor_known_, to_mask);
  }();
  HM_ASSIGN_OR_RETURN(out->mask, std::move(made));
  const MapPeopleMasks* map_masks = parts_.map_masks.get();
  if (map_masks == nullptr || !map_masks->enabled() || !out->depth.has_value()) return Status::Ok();
  ScopedTimer f(timings_, "free_space");
  const std::vector<people::Skeleton> spared_skeletons(
      to_mask.begin(), to_mask.begin() + static_cast<std::ptrdiff_t>(spared_people));
  HM_ASSIGN_OR_RETURN(
      const std::optional<hybridmap::Mask> spared,
      map_masks->Spared(&frame, &out->depth, out->depth_camera, floor_known_, spared_skeletons));
  // The octree may be another session's too (a map file's is read-only).
  std::unique_lock<std::mutex> lock;
  if (target_.mutex != nullptr && !map_masks->map_alone() && target_.maps->octree() != nullptr)
    lock = std::unique_lock<std::mutex>(*target_.mutex);
  const FreeSpaceChange change =
      map_masks->Apply(target_.maps->octree(), *out->depth, out->depth_camera,
                       frame.world_from_camera, spared ? &*spared : nullptr, &*out->mask);
  stats_.free_space_pixels += change.added;
  stats_.occupied_veto_pixels += change.removed;
  return Status::Ok();
}

StatusOr<FrameOutcome> FramePipeline::Process(Frame& frame,
                                              const std::vector<people::DetectedPerson>* detections,
                                              const std::vector<people::Skeleton>* also_mask) {
  ++stats_.frames;
  FrameOutcome out;
  // 1. Detection beside depth: on the people thread while multi-view stereo runs.
  const bool detect = parts_.detector != nullptr && detections == nullptr;
  const bool parallel =
      detect && (options_.depth == "mvs" || (options_.depth == "auto" && !frame.depth));
  std::optional<StatusOr<std::vector<people::DetectedPerson>>> found;
  if (parallel) {
    StartPeopleJob([this, &frame, &found] {
      ScopedTimer t(timings_, "people_detection");
      found.emplace(Detect(frame));
    });
  }
  if (detect && !parallel) {  // with the frame's own depth, before it moves out of the frame
    ScopedTimer t(timings_, "people_detection");
    found.emplace(Detect(frame));
  }
  StatusOr<bool> has_depth = Depth(frame, &out);
  if (parallel) WaitPeopleJob();
  if (!has_depth.ok()) return has_depth.status();
  std::vector<people::Skeleton> to_mask;
  size_t spared_people = 0;
  if (parts_.detector != nullptr) {
    std::vector<people::DetectedPerson> people;
    if (detections != nullptr) {
      people = *detections;
    } else {
      if (!found->ok()) return found->status().WithContext("people detection");
      people = std::move(**found);
    }
    // 2. Detected before the estimated depth existed: COCO-17 people placed again on it.
    const bool estimated = out.depth.has_value() && estimator_ != nullptr &&
                           out.depth->width() == frame.color.width() &&
                           out.depth->height() == frame.color.height();
    for (people::DetectedPerson& p : people) {
      if (estimated && p.image.keypoint_set == people::KeypointSetId::kCoco17) {
        std::optional<people::Skeleton> placed =
            people::PlaceCoco17(p.image, frame.color_camera, frame.world_from_camera, &*out.depth,
                                floor_known_, options_.people.detection.min_keypoint_score);
        if (placed) p.world = std::move(placed);
      }
    }
    // 3. Tracking and bodies.
    TrackAndFit(frame, std::move(people), also_mask, &out, &to_mask, &spared_people);
  }
  if (!*has_depth) {
    ++stats_.not_fused[static_cast<size_t>(out.not_fused)];
    if (estimator_ != nullptr && frame.depth.has_value())
      fused_metrics_.AddMissing(*frame.depth, frame.depth->width(), frame.depth->height());
    return out;
  }
  // 4. The mask and the map's evidence; 5. depopulation.
  {
    ScopedTimer t(timings_, "depopulate");
    HM_RETURN_IF_ERROR(Mask(frame, to_mask, spared_people, &out));
    if (out.mask.has_value()) {
      HM_ASSIGN_OR_RETURN(const size_t removed, DepopulateDepth(*out.mask, &*out.depth));
      stats_.depopulated_pixels += removed;
    }
  }
  // 6. Post-processing.
  if (estimator_ != nullptr || options_.postprocess_sensor_depth) {
    ScopedTimer t(timings_, "depth_postprocess");
    HM_ASSIGN_OR_RETURN(const bool kept, postprocessor_.Process(frame.world_from_camera,
                                                                out.depth_camera, &*out.depth));
    if (!kept) {
      out.depth.reset();
      out.not_fused = NotFused::kPostProcessed;
    }
  }
  if (estimator_ != nullptr && frame.depth.has_value()) {
    if (out.depth.has_value()) {
      fused_metrics_.Add(*out.depth, *frame.depth);
    } else {
      fused_metrics_.AddMissing(*frame.depth, frame.depth->width(), frame.depth->height());
    }
  }
  if (!out.depth.has_value()) {
    ++stats_.not_fused[static_cast<size_t>(out.not_fused)];
    return out;
  }
  // 7. Fusion.
  MapInput in;
  in.depth = &*out.depth;
  in.depth_camera = out.depth_camera;
  in.color = &frame.color;
  in.color_camera = frame.color_camera;
  in.world_from_camera = frame.world_from_camera;
  Status fused;
  {
    std::unique_lock<std::mutex> lock;
    if (target_.mutex != nullptr) lock = std::unique_lock<std::mutex>(*target_.mutex);
    fused = target_.maps->Integrate(in, timings_);
  }
  if (!fused.ok()) {
    HM_LOG_WARN("frame {} not fused: {}", frame.index, fused.ToString());
    out.not_fused = NotFused::kIntegrateFailed;
    ++stats_.not_fused[static_cast<size_t>(out.not_fused)];
    return out;
  }
  ++stats_.fused;
  return out;
}

}  // namespace hybridmap
