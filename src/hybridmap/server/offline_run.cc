#include "hybridmap/server/offline_run.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>

#include "hybridmap/core/config.h"
#include "hybridmap/core/keypoint_set.h"
#include "hybridmap/core/log.h"
#include "hybridmap/core/render.h"
#include "hybridmap/core/thread_pool.h"
#include "hybridmap/core/timing.h"
#include "hybridmap/depth/depth_metrics.h"
#include "hybridmap/io/file_io.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/io/json_io.h"
#include "hybridmap/net/remote_detector.h"
#include "hybridmap/server/map_outputs.h"
#include "hybridmap/server/skeleton_output.h"

namespace hybridmap {

Status RunConfig::Validate() const {
  HM_RETURN_IF_ERROR(config::CheckDeclared(*this));
  HM_RETURN_IF_ERROR(PipelineOptions::Validate(PipelineSide::kOffline));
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

// Writes the fused depth of one frame into depth/ (an empty image at the working size when
// multi-view stereo gave none, so that eval-depth counts the frame as missing).
Status WriteFusedDepth(const RunConfig& config, const std::filesystem::path& depth_dir,
                       const Frame& frame, const FrameOutcome& out, bool estimated,
                       bool* wrote_camera) {
  const std::filesystem::path path = depth_dir / fmt::format("frame-{:06d}.depth.png", frame.index);
  if (!out.depth.has_value()) {
    if (!estimated) return Status::Ok();
    const int w = config.mvs.width_px;
    const int h = config.mvs.height_px > 0
                      ? config.mvs.height_px
                      : static_cast<int>(std::lround(static_cast<double>(w) * frame.color.height() /
                                                     std::max(frame.color.width(), 1)));
    return WriteDepthPng(path, DepthImage(w, h));
  }
  HM_RETURN_IF_ERROR(WriteDepthPng(path, *out.depth));
  if (!*wrote_camera) {
    const PinholeCamera& c = out.depth_camera;
    std::ofstream cam_file(depth_dir / "camera.txt");
    cam_file << c.width << " " << c.height << " " << c.fx << " " << c.fy << " " << c.cx << " "
             << c.cy << "\n";
    *wrote_camera = true;
  }
  return Status::Ok();
}

// One pass over the sequence: a thin loop around the frame pipeline.
StatusOr<RunResult> RunPass(const FrameSource& source, const RunConfig& config,
                            const std::filesystem::path& output_dir,
                            const std::function<void(const RunProgress&)>& progress,
                            const PassLinks& links) {
  const RunResult* const first = links.first;
  const bool use_mvs = config.depth == "mvs" || (config.depth == "auto" && !source.has_depth());
  if (!use_mvs && !source.has_depth()) {
    return FailedPreconditionError("sequence '" + source.name() +
                                   "' has no depth images; use depth = mvs or auto");
  }
  std::error_code ec;
  std::filesystem::create_directories(output_dir, ec);
  if (ec)
    return IoError("cannot create output directory '" + output_dir.string() + "': " + ec.message());
  HM_RETURN_IF_ERROR(config::WriteFile((output_dir / "config.yaml").string(),
                                       links.given != nullptr ? *links.given : config));

  ThreadPool pool(config.threads);
  HM_ASSIGN_OR_RETURN(std::unique_ptr<MapSet> maps, MapSet::Make(config.maps, &pool));
  std::shared_ptr<const people::SkeletonDetector> detector;
  std::ofstream skeletons_file;
  if (config.people.detector != "none") {
    people::SkeletonDetectorOptions detection = config.people.detection;
    detection.type = config.people.detector;
    HM_ASSIGN_OR_RETURN(detector, net::MakeSkeletonDetector(detection, config.people.remote));
    skeletons_file.open(output_dir / "skeletons.jsonl");
    if (!skeletons_file)
      return IoError("cannot write '" + (output_dir / "skeletons.jsonl").string() + "'");
  }
  HM_ASSIGN_OR_RETURN(PipelineParts parts,
                      MakePipelineParts(config, detector, links.free_space_map.string()));
  StageStats stats;
  FramePipeline pipeline(config, parts, {maps.get(), nullptr}, config.people.floor_known, &pool,
                         &stats);
  PeopleHistory people_history;  // drawn in map.png
  const std::filesystem::path depth_dir = output_dir / "depth";
  if (config.write_depth) {
    std::filesystem::create_directories(depth_dir, ec);
    if (ec) return IoError("cannot create directory '" + depth_dir.string() + "': " + ec.message());
  }
  if (config.people.write_masks) {
    std::filesystem::create_directories(output_dir / "masks", ec);
    if (ec) return IoError("cannot create directory '" + (output_dir / "masks").string() + "'");
  }
  bool wrote_camera = false;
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
    poses.push_back(frame->world_from_camera);
    const size_t k = static_cast<size_t>(result.frames++);
    const std::vector<people::Skeleton>* ahead =
        links.ahead != nullptr && k < links.ahead->size() ? &(*links.ahead)[k] : nullptr;
    StatusOr<FrameOutcome> out = pipeline.Process(*frame, nullptr, ahead);
    if (!out.ok())
      return out.status().WithContext(fmt::format("frame {} of '{}'", frame->index, source.name()));
    if (out->detected) {
      if (links.record != nullptr) {
        links.record->push_back(
            {frame->timestamp_s, frame->world_from_camera.translation(), out->detections});
      }
      people_history.Add(frame->timestamp_s, out->skeletons, 0, out->bodies);
      skeletons_file << SkeletonsLine(*frame, out->skeletons, out->bodies, out->detections).dump()
                     << "\n";
    }
    if (config.people.write_masks && out->mask.has_value()) {
      HM_RETURN_IF_ERROR(WriteMaskPng(
          output_dir / "masks" / fmt::format("frame-{:06d}.mask.png", frame->index), *out->mask));
    }
    if (config.write_depth) {
      HM_RETURN_IF_ERROR(WriteFusedDepth(config, depth_dir, *frame, *out, use_mvs, &wrote_camera));
    }
    stats.Add("frame", frame_watch.ElapsedS());
    if (progress) progress({result.frames, static_cast<int>(positions.size()), wall.ElapsedS()});
  }
  const double fusion_time_s = wall.ElapsedS();
  const PipelineStats& counts = pipeline.stats();
  result.frames_integrated = static_cast<int>(counts.fused);
  result.frames_without_depth = static_cast<int>(counts.without_depth());
  result.not_fused = counts.not_fused;
  result.depopulated_pixels = counts.depopulated_pixels;
  result.free_space_pixels = counts.free_space_pixels;
  result.occupied_veto_pixels = counts.occupied_veto_pixels;
  result.skeletons = counts.skeletons;
  result.unplaced = counts.unplaced;
  result.tracks = counts.tracks;
  result.bodies = counts.bodies;
  result.bodies_rejected = counts.bodies_rejected;
  for (size_t r = 1; r < kNotFusedCount; ++r) {
    if (counts.not_fused[r] > 0) {
      HM_LOG_INFO("{} of {} frames not fused ({}): {}", counts.not_fused[r], result.frames,
                  NotFusedName(static_cast<NotFused>(r)),
                  NotFusedExplanation(static_cast<NotFused>(r)));
    }
  }

  // The maps, map.png and metrics.json are one set, written together or not at all (a failed
  // save leaves a previous run's set whole).
  HM_ASSIGN_OR_RETURN(OutputSet set, OutputSet::Begin(output_dir));
  {
    ScopedTimer t(&stats, "save_maps");
    HM_RETURN_IF_ERROR(maps->Save(set.staging()));
  }
  if (maps->tsdf() != nullptr)
    result.outputs.insert(result.outputs.end(), {"mesh.ply", "mesh.glb"});
  if (maps->octree() != nullptr)
    result.outputs.insert(result.outputs.end(), {"octree.bt", "octree.ot"});
  if (maps->tsdf() != nullptr) {
    result.outputs.emplace_back("map.png");
    ScopedTimer t(&stats, "picture");
    PeopleOverlay overlay = people_history.overlay();
    if (parts.fitter) AddRecentBodies(*parts.fitter, &overlay);
    HM_RETURN_IF_ERROR(WriteMapPicture(maps->tsdf()->ExtractMesh(), poses, config.picture,
                                       set.staging() / "map.png", &overlay));
  }
  result.wall_time_s = wall.ElapsedS() + (first != nullptr ? first->wall_time_s : 0.0);
  result.depth_source = use_mvs ? "mvs" : "sensor";
  if (config.write_depth) result.outputs.emplace_back("depth/");
  if (detector != nullptr) result.outputs.emplace_back("skeletons.jsonl");
  if (config.people.write_masks) result.outputs.emplace_back("masks/");
  if (first != nullptr) result.outputs.emplace_back("first_pass/");

  nlohmann::json metrics;
  metrics["input"] = source.name();
  metrics["frames"] = result.frames;
  metrics["frames_integrated"] = result.frames_integrated;
  metrics["frames_without_depth"] = result.frames_without_depth;
  metrics["frames_not_fused"] = NotFusedJson(counts.not_fused);
  metrics["people_masks"] = config.people_masks;
  if (parts.masker != nullptr) metrics["people_masker"] = config.people.masker.type;
  metrics["depopulated_pixels"] = result.depopulated_pixels;
  metrics["free_space_pixels"] = result.free_space_pixels;
  metrics["occupied_veto_pixels"] = result.occupied_veto_pixels;
  metrics["people_detector"] = config.people.detector;
  metrics["skeletons"] = result.skeletons;
  metrics["unplaced_people"] = result.unplaced;
  metrics["tracks"] = result.tracks;
  if (parts.fitter) {
    metrics["bodies"] = result.bodies;
    metrics["bodies_rejected"] = BodiesRejectedJson(result.bodies_rejected);
    metrics["body_model"] = BodyModelJson(parts.fitter->model());
  }
  metrics["wall_time_s"] = result.wall_time_s;
  metrics["fusion_time_s"] = fusion_time_s;
  metrics["fusion_fps"] = result.frames / std::max(fusion_time_s, 1e-9);
  metrics["threads"] = config.threads;
  metrics["depth_source"] = result.depth_source;
  if (pipeline.estimates_depth() && pipeline.raw_depth_metrics().frames() > 0) {
    // Against the sequence's own depth: the raw estimates (frames with one) and what was fused
    // after post-processing (every frame; frames without an estimate count as missing).
    metrics["depth_metrics"] = {
        {"raw", nlohmann::json::parse(ToJson(pipeline.raw_depth_metrics().Total()))},
        {"fused", nlohmann::json::parse(ToJson(pipeline.fused_depth_metrics().Total()))},
        {"frames_estimated", pipeline.raw_depth_metrics().frames()}};
  }
  if (first != nullptr) {
    metrics["first_pass"] = {{"output", "first_pass"},
                             {"wall_time_s", first->wall_time_s},
                             {"free_space_pixels", first->free_space_pixels},
                             {"occupied_veto_pixels", first->occupied_veto_pixels},
                             {"free_space_map", links.free_space_map.string()}};
  }
  metrics["timings_ms"] = TimingsJson(stats);
  nlohmann::json maps_json = nlohmann::json::object();
  for (const auto& map : maps->maps()) maps_json[map->name()] = map->Stats();
  metrics["maps"] = maps_json;
  result.metrics_path = output_dir / "metrics.json";
  HM_RETURN_IF_ERROR(WriteJsonFile(set.staging() / "metrics.json", metrics));
  HM_RETURN_IF_ERROR(set.Commit().status());
  result.outputs.insert(result.outputs.end(), {"config.yaml", "metrics.json", "manifest.json"});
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
