#include "hybridmap/server/offline_run.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>

#include "hybridmap/core/config.h"
#include "hybridmap/core/log.h"
#include "hybridmap/core/render.h"
#include "hybridmap/core/thread_pool.h"
#include "hybridmap/core/timing.h"
#include "hybridmap/depth/depth_metrics.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/io/json_io.h"
#include "hybridmap/mapping/depopulate.h"
#include "hybridmap/people/keypoint_set.h"
#include "hybridmap/server/map_outputs.h"
#include "hybridmap/server/map_people_masks.h"
#include "hybridmap/server/skeleton_output.h"

namespace hybridmap {

Status PictureOptions::Validate() const {
  if (width_px < 16 || height_px < 16 || width_px > 8192 || height_px > 8192) {
    return InvalidArgumentError(
        fmt::format("picture size {}x{} must be within 16..8192 pixels", width_px, height_px));
  }
  if (!(fov_deg > 5 && fov_deg < 170)) {
    return InvalidArgumentError(fmt::format("picture.fov_deg = {} must be in (5, 170)", fov_deg));
  }
  return Status::Ok();
}

Status PeopleRunOptions::Validate() const {
  if (detector != "none" && detector != "movenet" && detector != "movenet_blazepose" &&
      detector != "ground_truth" && detector != "remote") {
    return InvalidArgumentError(
        "people.detector = '" + detector +
        "' is not one of none, movenet, movenet_blazepose, ground_truth, remote");
  }
  HM_RETURN_IF_ERROR(detection.Validate());
  if (detector == "remote") HM_RETURN_IF_ERROR(remote.Validate().WithContext("people.remote"));
  HM_RETURN_IF_ERROR(tracking.Validate());
  if (!(mask_unseen_s >= 0.0 && mask_unseen_s <= 60.0)) {
    return InvalidArgumentError(
        fmt::format("people.mask_unseen_s = {} must be in [0, 60]", mask_unseen_s));
  }
  HM_RETURN_IF_ERROR(bodies.Validate().WithContext("people.bodies"));
  HM_RETURN_IF_ERROR(free_space.Validate().WithContext("people"));
  if (first_pass_far_free_stride_px < 0) {
    return InvalidArgumentError(fmt::format(
        "people.first_pass_far_free_stride_px = {} must be >= 0", first_pass_far_free_stride_px));
  }
  if (second_pass_own_hits < 0 || second_pass_own_hits > 3) {
    return InvalidArgumentError(
        fmt::format("people.second_pass_own_hits = {} must be in [0, 3]", second_pass_own_hits));
  }
  if (!(second_pass_mask_ahead_s >= 0.0 && second_pass_mask_ahead_s <= 60.0)) {
    return InvalidArgumentError(fmt::format(
        "people.second_pass_mask_ahead_s = {} must be in [0, 60]", second_pass_mask_ahead_s));
  }
  if (free_space_two_pass && !free_space_map.empty()) {
    return InvalidArgumentError(
        "people.free_space_two_pass and people.free_space_map = '" + free_space_map +
        "' exclude each other (the second pass reads the first pass's octree)");
  }
  if ((free_space_two_pass || !free_space_map.empty()) && !free_space.enabled) {
    return InvalidArgumentError(fmt::format(
        "people.{} needs people.free_space.enabled = true",
        free_space_two_pass ? "free_space_two_pass" : "free_space_map = '" + free_space_map + "'"));
  }
  return masker.Validate();
}

Status RunConfig::Validate() const {
  if (threads < 1 || threads > 256) {
    return InvalidArgumentError(fmt::format("threads = {} must be in [1, 256]", threads));
  }
  if (max_frames < 0)
    return InvalidArgumentError(fmt::format("max_frames = {} must be >= 0", max_frames));
  if (frame_stride < 1) {
    return InvalidArgumentError(fmt::format("frame_stride = {} must be >= 1", frame_stride));
  }
  if (first_frame < 0)
    return InvalidArgumentError(fmt::format("first_frame = {} must be >= 0", first_frame));
  if (people_masks != "none" && people_masks != "sequence" && people_masks != "skeletons") {
    return InvalidArgumentError("people_masks = '" + people_masks +
                                "' is not one of none, skeletons, sequence");
  }
  if (people_masks == "skeletons" && people.detector == "none") {
    return InvalidArgumentError(
        "people_masks = skeletons needs a skeleton detector (people.detector)");
  }
  HM_RETURN_IF_ERROR(people.Validate());
  if (people.free_space.enabled && !maps.use_octree && people.free_space_map.empty() &&
      !people.free_space_two_pass) {
    return InvalidArgumentError(
        "people.free_space.enabled needs the octree's free space (maps.use_octree = true, or "
        "people.free_space_map or people.free_space_two_pass)");
  }
  if (people.free_space.enabled && people_masks != "skeletons") {
    return InvalidArgumentError(
        "people.free_space.enabled changes the masks of people_masks = "
        "skeletons, not of people_masks = " +
        people_masks);
  }
  if (depth != "sensor" && depth != "mvs" && depth != "auto") {
    return InvalidArgumentError("depth = '" + depth +
                                "' is not a depth source (sensor, mvs, auto)");
  }
  HM_RETURN_IF_ERROR(mvs.Validate());
  HM_RETURN_IF_ERROR(postprocess.Validate());
  HM_RETURN_IF_ERROR(maps.Validate());
  return picture.Validate();
}

namespace {

nlohmann::json TimingsJson(const StageStats& stats) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [stage, s] : stats.Summaries()) {
    out[stage] = {{"count", s.count},         {"total_s", s.total_s}, {"mean_ms", s.mean_ms},
                  {"median_ms", s.median_ms}, {"p95_ms", s.p95_ms},   {"min_ms", s.min_ms},
                  {"max_ms", s.max_ms}};
  }
  return out;
}

// How a pass of a two-pass run is linked to the other (all empty or null for a single pass).
struct PassLinks {
  // The octree file people.free_space reads alone (empty: config's people.free_space_map, or
  // the live octree).
  std::filesystem::path free_space_map;
  const RunResult* first = nullptr;  // summed into the result and metrics.json
  const RunConfig* given = nullptr;  // written into config.yaml (null: the pass's config)
  std::vector<people::DetectedFrame>* record = nullptr;  // the first pass's detections
  // Per frame used: the people to mask as well, found in later frames (PeopleFoundLater).
  const std::vector<std::vector<people::Skeleton>>* ahead = nullptr;
};

// One pass over the sequence.
StatusOr<RunResult> RunPass(const FrameSource& source, const RunConfig& config,
                            const std::filesystem::path& output_dir,
                            const std::function<void(const RunProgress&)>& progress,
                            const PassLinks& links) {
  const std::filesystem::path& free_space_map = links.free_space_map;
  const RunResult* const first = links.first;
  const RunConfig* const given = links.given;
  const bool use_mvs = config.depth == "mvs" || (config.depth == "auto" && !source.has_depth());
  if (!use_mvs && !source.has_depth()) {
    return FailedPreconditionError("sequence '" + source.name() +
                                   "' has no depth images; use depth = mvs or auto");
  }
  std::error_code ec;
  std::filesystem::create_directories(output_dir, ec);
  if (ec)
    return IoError("cannot create output directory '" + output_dir.string() + "': " + ec.message());
  HM_RETURN_IF_ERROR(
      config::WriteFile((output_dir / "config.yaml").string(), given != nullptr ? *given : config));

  ThreadPool pool(config.threads);
  HM_ASSIGN_OR_RETURN(std::unique_ptr<MapSet> maps, MapSet::Make(config.maps, &pool));
  std::unique_ptr<DepthEstimator> estimator;
  if (use_mvs) {
    HM_ASSIGN_OR_RETURN(estimator, MakeDepthEstimator(config.mvs, &pool));
  }
  DepthPostProcessor postprocessor(config.postprocess);
  std::unique_ptr<people::SkeletonDetector> detector;
  std::optional<people::SkeletonTracker> tracker;
  std::ofstream skeletons_file;
  if (config.people.detector != "none") {
    people::SkeletonDetectorOptions detection = config.people.detection;
    detection.type = config.people.detector;
    HM_ASSIGN_OR_RETURN(detector, net::MakeSkeletonDetector(detection, config.people.remote));
    tracker.emplace(config.people.tracking);
    skeletons_file.open(output_dir / "skeletons.jsonl");
    if (!skeletons_file)
      return IoError("cannot write '" + (output_dir / "skeletons.jsonl").string() + "'");
  }
  std::unique_ptr<people::PeopleMasker> masker;
  if (config.people_masks == "skeletons") {
    HM_ASSIGN_OR_RETURN(masker, people::MakePeopleMasker(config.people.masker));
  }
  HM_ASSIGN_OR_RETURN(
      const MapPeopleMasks map_masks,
      MapPeopleMasks::Make(config.people.free_space, config.people.masker.depth_volumes,
                           free_space_map.empty()
                               ? std::filesystem::path(config.people.free_space_map)
                               : free_space_map,
                           // A first pass's octree holds the frames before: alone.
                           free_space_map.empty() && config.people.free_space_map_with_live));
  PeopleHistory people_history;  // drawn in map.png
  std::optional<people::BodyFitter> fitter;
  if (detector != nullptr && config.people.fit_bodies) {
    HM_ASSIGN_OR_RETURN(people::BodyFitter f, people::BodyFitter::Create(config.people.bodies));
    fitter.emplace(std::move(f));
  }
  // The world's up axis for the plausibility check: +z where the floor is known.
  const std::optional<Eigen::Vector3d> up =
      config.people.floor_known ? std::optional<Eigen::Vector3d>(Eigen::Vector3d::UnitZ())
                                : std::nullopt;
  const bool postprocess = use_mvs || config.postprocess_sensor_depth;
  // Depth quality against the sequence's own depth, when it has some and depth is estimated.
  DepthMetricsAccumulator raw_metrics, fused_metrics;
  const std::filesystem::path depth_dir = output_dir / "depth";
  if (config.write_depth) {
    std::filesystem::create_directories(depth_dir, ec);
    if (ec) return IoError("cannot create directory '" + depth_dir.string() + "': " + ec.message());
  }
  bool wrote_camera = false;
  StageStats stats;
  std::vector<int> positions;
  for (int i = config.first_frame; i < source.size(); i += config.frame_stride) {
    if (config.max_frames > 0 && static_cast<int>(positions.size()) >= config.max_frames) break;
    positions.push_back(i);
  }
  if (positions.empty()) {
    return InvalidArgumentError(
        fmt::format("no frames selected from '{}' ({} frames, first_frame {})", source.name(),
                    source.size(), config.first_frame));
  }
  RunResult result;
  std::vector<Rigid3d> poses;
  const Stopwatch wall;
  for (int position : positions) {
    Stopwatch frame_watch;
    StatusOr<Frame> frame = [&] {
      ScopedTimer t(&stats, "read");
      return source.Read(position);
    }();
    if (!frame.ok())
      return frame.status().WithContext(fmt::format("frame {} of '{}'", position, source.name()));
    ++result.frames;
    poses.push_back(frame->world_from_camera);
    std::optional<DepthImage> depth;
    PinholeCamera depth_camera;
    if (estimator != nullptr) {
      ScopedTimer t(&stats, "depth_estimation");
      HM_ASSIGN_OR_RETURN(std::optional<DepthEstimate> estimate, estimator->Estimate(*frame));
      if (estimate.has_value()) {
        depth = std::move(estimate->depth);
        depth_camera = estimate->camera;
        if (frame->depth.has_value()) raw_metrics.Add(*depth, *frame->depth);
      }
    } else if (frame->depth.has_value()) {
      depth = std::move(frame->depth);
      frame->depth.reset();
      depth_camera = frame->depth_camera;
    }
    std::vector<people::Skeleton> skeletons;  // tracked, published
    std::vector<people::Skeleton> to_mask;    // and the people to mask
    size_t spared_people = 0;                 // the first of them the veto spares
    if (detector != nullptr) {
      ScopedTimer t(&stats, "skeletons");
      people::DetectorFrame in;
      in.color = &frame->color;
      in.camera = frame->color_camera;
      in.world_from_camera = frame->world_from_camera;
      in.floor_known = config.people.floor_known;
      in.frame_index = frame->index, in.timestamp_s = frame->timestamp_s;
      if (depth.has_value() && depth->width() == frame->color.width() &&
          depth->height() == frame->color.height()) {
        in.depth = &*depth;
      }
      HM_ASSIGN_OR_RETURN(std::vector<people::DetectedPerson> found, detector->Detect(in));
      if (links.record != nullptr) {
        links.record->push_back(
            {frame->timestamp_s, frame->world_from_camera.translation(), found});
      }
      // The people to mask only when masking (no copies and no predictions otherwise).
      skeletons =
          people::TrackPeople(std::move(found), frame->timestamp_s,
                              frame->world_from_camera.translation(), config.people.mask_unseen_s,
                              &*tracker, config.people_masks == "skeletons" ? &to_mask : nullptr);
      if (links.ahead != nullptr && config.people_masks == "skeletons") {
        const size_t k = static_cast<size_t>(result.frames - 1);
        // The veto spares the people of this pass, not those predicted from later frames.
        spared_people = to_mask.size();
        if (k < links.ahead->size()) {
          people::AddPeopleNotNear((*links.ahead)[k], tracker->options().max_match_distance_m,
                                   &to_mask);
        }
      }
      std::vector<std::optional<people::BodyPose>> bodies;
      if (fitter) {
        ScopedTimer b(&stats, "body_fitting");
        for (const people::Skeleton& s : skeletons) {
          // An implausible skeleton (body_plausibility.h) gets no body, nor does one without
          // the keypoints that orient a body; both are still published and tracked.
          const people::PlausibilityResult plausible = fitter->CheckPlausibility(s, up);
          if (!plausible.plausible()) {
            HM_LOG_DEBUG("frame {}: track {} gets no body: {} ({})", frame->index, s.track_id,
                         people::ImplausibilityName(plausible.reason), plausible.detail);
            ++result.bodies_rejected[static_cast<size_t>(plausible.reason)];
            bodies.push_back(std::nullopt);
            continue;
          }
          StatusOr<people::FittedBody> body = fitter->Fit(s);
          bodies.push_back(body.ok() ? std::optional(body->pose) : std::nullopt);
          result.bodies += body.ok();
        }
      }
      people_history.Add(frame->timestamp_s, skeletons, 0, bodies);
      result.skeletons += skeletons.size();
      for (const people::Skeleton& s : skeletons)
        result.tracks = std::max(result.tracks, s.track_id + 1);
      const nlohmann::json line = {{"frame", frame->index},
                                   {"timestamp_s", frame->timestamp_s},
                                   {"people", SkeletonsJson(skeletons, bodies)}};
      skeletons_file << line.dump() << "\n";
    }
    if (config.people_masks == "skeletons") {
      ScopedTimer t(&stats, "depopulate");
      StatusOr<Mask> made = [&] {
        ScopedTimer m(&stats, "people_mask");  // the masker alone (time per masker)
        return people::MakeMaskWithDepth(*masker, &*frame, &depth, depth_camera,
                                         config.people.floor_known, to_mask);
      }();
      HM_ASSIGN_OR_RETURN(Mask mask, std::move(made));
      if (map_masks.enabled()) {
        ScopedTimer f(&stats, "free_space");
        HM_ASSIGN_OR_RETURN(
            const std::optional<Mask> spared,
            map_masks.Spared(&*frame, &depth, depth_camera, config.people.floor_known,
                             links.ahead != nullptr
                                 ? std::vector<people::Skeleton>(
                                       to_mask.begin(),
                                       to_mask.begin() + static_cast<std::ptrdiff_t>(spared_people))
                                 : to_mask));
        const FreeSpaceChange change =
            depth.has_value()
                ? map_masks.Apply(maps->octree(), *depth, depth_camera, frame->world_from_camera,
                                  spared ? &*spared : nullptr, &mask)
                : FreeSpaceChange{};
        result.free_space_pixels += change.added;
        result.occupied_veto_pixels += change.removed;
      }
      if (config.people.write_masks) {
        std::filesystem::create_directories(output_dir / "masks", ec);
        HM_RETURN_IF_ERROR(WriteMaskPng(
            output_dir / "masks" / fmt::format("frame-{:06d}.mask.png", frame->index), mask));
      }
      if (depth.has_value()) {
        HM_ASSIGN_OR_RETURN(const size_t removed, DepopulateDepth(mask, &*depth));
        result.depopulated_pixels += removed;
      }
    }
    if (depth.has_value() && config.people_masks == "sequence") {
      if (!frame->people_mask.has_value()) {
        return FailedPreconditionError(
            fmt::format("people_masks = sequence, but frame {} of '{}' has no people mask "
                        "(frame-{:06d}.mask.png)",
                        frame->index, source.name(), frame->index));
      }
      ScopedTimer t(&stats, "depopulate");
      HM_ASSIGN_OR_RETURN(const size_t removed, DepopulateDepth(*frame->people_mask, &*depth));
      result.depopulated_pixels += removed;
    }
    if (depth.has_value() && postprocess) {
      ScopedTimer t(&stats, "depth_postprocess");
      HM_ASSIGN_OR_RETURN(const bool kept,
                          postprocessor.Process(frame->world_from_camera, depth_camera, &*depth));
      if (!kept) depth.reset();
    }
    if (estimator != nullptr && frame->depth.has_value()) {
      if (depth.has_value()) {
        fused_metrics.Add(*depth, *frame->depth);
      } else {
        fused_metrics.AddMissing(*frame->depth, frame->depth->width(), frame->depth->height());
      }
    }
    if (config.write_depth) {
      if (!depth.has_value() && use_mvs) {
        // An empty image at the working size, so that eval-depth counts the frame as missing.
        const int w = config.mvs.width_px;
        const int h =
            config.mvs.height_px > 0
                ? config.mvs.height_px
                : static_cast<int>(std::lround(static_cast<double>(w) * frame->color.height() /
                                               std::max(frame->color.width(), 1)));
        HM_RETURN_IF_ERROR(WriteDepthPng(
            depth_dir / fmt::format("frame-{:06d}.depth.png", frame->index), DepthImage(w, h)));
      }
      if (depth.has_value()) {
        HM_RETURN_IF_ERROR(
            WriteDepthPng(depth_dir / fmt::format("frame-{:06d}.depth.png", frame->index), *depth));
        if (!wrote_camera) {
          std::ofstream cam_file(depth_dir / "camera.txt");
          cam_file << depth_camera.width << " " << depth_camera.height << " " << depth_camera.fx
                   << " " << depth_camera.fy << " " << depth_camera.cx << " " << depth_camera.cy
                   << "\n";
          wrote_camera = true;
        }
      }
    }
    if (!depth.has_value()) {
      ++result.frames_without_depth;
    } else {
      MapInput in;
      in.depth = &*depth;
      in.depth_camera = depth_camera;
      in.color = &frame->color;
      in.color_camera = frame->color_camera;
      in.world_from_camera = frame->world_from_camera;
      HM_RETURN_IF_ERROR(
          maps->Integrate(in, &stats).WithContext(fmt::format("frame {}", frame->index)));
      ++result.frames_integrated;
    }
    stats.Add("frame", frame_watch.ElapsedS());
    if (progress) progress({result.frames, static_cast<int>(positions.size()), wall.ElapsedS()});
  }
  const double fusion_time_s = wall.ElapsedS();

  {
    ScopedTimer t(&stats, "save_maps");
    HM_RETURN_IF_ERROR(maps->Save(output_dir));
  }
  if (maps->tsdf() != nullptr)
    result.outputs.insert(result.outputs.end(), {"mesh.ply", "mesh.glb"});
  if (maps->octree() != nullptr)
    result.outputs.insert(result.outputs.end(), {"octree.bt", "octree.ot"});
  if (maps->tsdf() != nullptr) {
    result.outputs.emplace_back("map.png");
    ScopedTimer t(&stats, "picture");
    PeopleOverlay overlay = people_history.overlay();
    if (fitter) AddRecentBodies(*fitter, &overlay);
    HM_RETURN_IF_ERROR(WriteMapPicture(maps->tsdf()->ExtractMesh(), poses, config.picture,
                                       output_dir / "map.png", &overlay));
  }
  result.wall_time_s = wall.ElapsedS() + (first != nullptr ? first->wall_time_s : 0.0);
  result.depth_source = use_mvs ? "mvs" : "sensor";
  if (config.write_depth) result.outputs.emplace_back("depth/");
  if (detector != nullptr) result.outputs.emplace_back("skeletons.jsonl");
  if (first != nullptr) result.outputs.emplace_back("first_pass/");

  nlohmann::json metrics;
  metrics["input"] = source.name();
  metrics["frames"] = result.frames;
  metrics["frames_integrated"] = result.frames_integrated;
  metrics["frames_without_depth"] = result.frames_without_depth;
  metrics["people_masks"] = config.people_masks;
  if (masker != nullptr) metrics["people_masker"] = config.people.masker.type;
  metrics["depopulated_pixels"] = result.depopulated_pixels;
  metrics["free_space_pixels"] = result.free_space_pixels;
  metrics["occupied_veto_pixels"] = result.occupied_veto_pixels;
  metrics["people_detector"] = config.people.detector;
  metrics["skeletons"] = result.skeletons;
  metrics["tracks"] = result.tracks;
  if (fitter) {
    metrics["bodies"] = result.bodies;
    metrics["bodies_rejected"] = BodiesRejectedJson(result.bodies_rejected);
    metrics["body_model"] = BodyModelJson(fitter->model());
  }
  metrics["wall_time_s"] = result.wall_time_s;
  metrics["fusion_time_s"] = fusion_time_s;
  metrics["fusion_fps"] = result.frames / std::max(fusion_time_s, 1e-9);
  metrics["threads"] = config.threads;
  metrics["depth_source"] = use_mvs ? "mvs" : "sensor";
  if (estimator != nullptr && raw_metrics.frames() > 0) {
    // Against the sequence's own depth: the raw estimates (frames with one) and what was fused
    // after post-processing (every frame; frames without an estimate count as missing).
    metrics["depth_metrics"] = {{"raw", nlohmann::json::parse(ToJson(raw_metrics.Total()))},
                                {"fused", nlohmann::json::parse(ToJson(fused_metrics.Total()))},
                                {"frames_estimated", raw_metrics.frames()}};
  }
  if (first != nullptr) {
    metrics["first_pass"] = {{"output", "first_pass"},
                             {"wall_time_s", first->wall_time_s},
                             {"free_space_pixels", first->free_space_pixels},
                             {"occupied_veto_pixels", first->occupied_veto_pixels},
                             {"free_space_map", free_space_map.string()}};
  }
  metrics["timings_ms"] = TimingsJson(stats);
  nlohmann::json maps_json = nlohmann::json::object();
  for (const auto& map : maps->maps()) maps_json[map->name()] = map->Stats();
  metrics["maps"] = maps_json;
  result.metrics_path = output_dir / "metrics.json";
  HM_RETURN_IF_ERROR(WriteJsonFile(result.metrics_path.string(), metrics));
  result.outputs.insert(result.outputs.end(), {"config.yaml", "metrics.json"});
  return result;
}

}  // namespace

StatusOr<RunResult> RunOffline(const FrameSource& source, const RunConfig& config,
                               const std::filesystem::path& output_dir,
                               const std::function<void(const RunProgress&)>& progress) {
  HM_RETURN_IF_ERROR(config.Validate());
  if (!config.people.free_space_two_pass) return RunPass(source, config, output_dir, progress, {});
  // The first pass: the same detection, masks and octree, nothing else kept but its octree.
  RunConfig first_config = config;
  first_config.people.free_space_two_pass = false;
  first_config.people.write_masks = false;
  first_config.people.fit_bodies = false;
  first_config.write_depth = false;
  first_config.maps.use_tsdf = false;
  first_config.maps.use_octree = true;
  first_config.people.free_space.own_hits = 0;  // the live octree
  if (config.people.first_pass_far_free_stride_px > 0) {
    first_config.maps.octree.far_free_stride_px = config.people.first_pass_far_free_stride_px;
  }
  const std::filesystem::path first_dir = output_dir / "first_pass";
  const auto twice = [&progress](int offset, double elapsed_s) {
    return [&progress, offset, elapsed_s](const RunProgress& p) {
      if (progress) progress({offset + p.done, 2 * p.total, elapsed_s + p.elapsed_s});
    };
  };
  std::vector<people::DetectedFrame> record;
  PassLinks first_links;
  first_links.record = &record;
  StatusOr<RunResult> first = RunPass(source, first_config, first_dir, twice(0, 0.0), first_links);
  if (!first.ok()) return first.status().WithContext("the first of two passes");
  RunConfig second_config = config;
  second_config.people.free_space.own_hits = config.people.second_pass_own_hits;
  const std::vector<std::vector<people::Skeleton>> ahead = people::PeopleFoundLater(
      record, config.people.tracking, config.people.second_pass_mask_ahead_s);
  PassLinks second_links;
  second_links.free_space_map = first_dir / "octree.ot";
  second_links.first = &*first;
  second_links.given = &config;
  second_links.ahead = &ahead;
  return RunPass(source, second_config, output_dir, twice(first->frames, first->wall_time_s),
                 second_links);
}

}  // namespace hybridmap
