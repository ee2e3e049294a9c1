#include "hybridmap/server/session.h"

#include <fmt/format.h>

#include "hybridmap/core/log.h"
#include "hybridmap/io/file_io.h"
#include "hybridmap/io/json_io.h"
#include "hybridmap/server/skeleton_output.h"

namespace hybridmap {

namespace {

constexpr size_t kSharedDetections = 32;  // frames whose detections are kept for the other worker

}  // namespace

Session::Session(SessionSetup setup, std::shared_ptr<MapSink> sink)
    : setup_(std::move(setup)),
      sink_(std::move(sink)),
      queue_(setup_.queue_capacity, setup_.strategy, setup_.seed),
      pipeline_(setup_.pipeline, setup_.parts, {sink_->maps.get(), &sink_->mutex},
                setup_.pipeline.people.floor_known, nullptr, &sink_->stats),
      live_tracker_(setup_.pipeline.people.tracking),
      started_(Clock::now()) {
  frame_memory_bytes_ = SessionFrameMemoryBytes(setup_.calibration, setup_.queue_capacity);
  worker_ = std::thread([this] { WorkerLoop(); });
  if (setup_.parts.detector != nullptr) skeleton_worker_ = std::thread([this] { SkeletonLoop(); });
}

Session::~Session() { Finish(); }

std::uint64_t SessionFrameMemoryBytes(const net::SessionCalibration& calibration,
                                      size_t queue_capacity) {
  const auto pixels = [](const PinholeCamera& c) {
    return static_cast<std::uint64_t>(c.width) * static_cast<std::uint64_t>(c.height);
  };
  const std::uint64_t frame_bytes =
      3 * pixels(calibration.color_camera) +
      4 * pixels(calibration.depth_camera.value_or(calibration.color_camera));
  return frame_bytes * (queue_capacity + 3);
}

net::native::FrameResult Session::Submit(const net::WireFrame& wire, std::string* why) {
  // Counted once the frame is queued, dropped or rejected: a frame counted received is in the
  // queue (or counted as dropped), never still on its way.
  StatusOr<Frame> frame = net::DecodeWireFrame(wire, setup_.calibration);
  if (!frame.ok()) {
    rejected_++;
    received_++;
    if (why != nullptr) *why = frame.status().message();
    return net::native::FrameResult::kRejected;
  }
  const std::uint64_t sequence = next_sequence_++;
  if (setup_.parts.detector != nullptr) {
    // The live slot keeps only the newest frame (its own copy: the pipeline changes its frame
    // in place); the skeleton worker never sees one twice.
    latest_frame_.Put({sequence, std::make_shared<const Frame>(*frame)});
  }
  net::native::FrameResult result = net::native::FrameResult::kDropped;
  {
    auto handle = queue_.BeginPush();
    if (handle) {
      QueuedFrame* element = handle.element();
      element->frame = std::move(*frame);
      element->received = Clock::now();
      element->sequence = sequence;
      result = net::native::FrameResult::kQueued;
    }
  }  // committed
  received_++;
  return result;
}

void Session::MarkSaved(const Status& outcome) {
  saved_ = outcome.ok();
  std::lock_guard<std::mutex> lock(save_mutex_);
  save_error_ = outcome.ok() ? std::string() : outcome.ToString();
}

void Session::WriteSkeletonsLine(const nlohmann::json& line) {
  if (setup_.skeletons_path.empty() || skeletons_failed_) return;
  if (!skeletons_file_.is_open()) {
    std::error_code ec;
    std::filesystem::create_directories(setup_.skeletons_path.parent_path(), ec);
    skeletons_file_.open(setup_.skeletons_path);
    if (!skeletons_file_) {
      HM_LOG_ERROR("session {}: cannot write {}", id(), setup_.skeletons_path.string());
      skeletons_failed_ = true;
    }
  }
  if (skeletons_file_) skeletons_file_ << line.dump() << "\n" << std::flush;
}

std::string Session::LatestSkeletonsJson() const {
  std::lock_guard<std::mutex> lock(latest_mutex_);
  return latest_skeletons_json_;
}

void Session::Finish() {
  queue_.Shutdown();
  latest_frame_.Shutdown();
  std::lock_guard<std::mutex> lock(finish_mutex_);
  if (worker_.joinable()) worker_.join();
  if (skeleton_worker_.joinable()) skeleton_worker_.join();
  if (!finished_) finished_at_ = Clock::now();
  finished_ = true;
}

Session::Detections Session::FindDetections(std::uint64_t sequence) const {
  std::lock_guard<std::mutex> lock(shared_mutex_);
  for (const auto& [s, d] : shared_) {
    if (s == sequence) return d;
  }
  return nullptr;
}

void Session::ShareDetections(std::uint64_t sequence, Detections detections) {
  std::lock_guard<std::mutex> lock(shared_mutex_);
  shared_.emplace_back(sequence, std::move(detections));
  while (shared_.size() > kSharedDetections) shared_.pop_front();
}

void Session::WorkerLoop() {
  RateLimiter error_log(std::chrono::seconds(2));
  while (auto item = queue_.Pop()) {
    QueuedFrame& queued = *item;
    const Detections found =
        setup_.parts.detector != nullptr ? FindDetections(queued.sequence) : Detections();
    if (found != nullptr) detections_shared_++;
    StatusOr<FrameOutcome> out = pipeline_.Process(queued.frame, found.get());
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      pipeline_stats_ = pipeline_.stats();
    }
    if (!out.ok()) {
      rejected_++;
      if (error_log.Allow()) {
        HM_LOG_WARN("session {}: frame {} failed: {}", id(), queued.frame.index,
                    out.status().ToString());
      }
      continue;
    }
    if (out->detected) {
      if (found == nullptr) {
        ShareDetections(
            queued.sequence,
            std::make_shared<const std::vector<people::DetectedPerson>>(out->detections));
      }
      {
        std::lock_guard<std::mutex> lock(sink_->people_mutex);
        sink_->people.Add(queued.frame.timestamp_s, out->skeletons, static_cast<int>(id()),
                          out->bodies);
      }
      nlohmann::json line =
          SkeletonsLine(queued.frame, out->skeletons, out->bodies, out->detections);
      line["session"] = id();
      WriteSkeletonsLine(line);
    }
    if (out->fused()) {
      {
        std::lock_guard<std::mutex> lock(sink_->mutex);
        sink_->poses.push_back(queued.frame.world_from_camera);
        sink_->fused++;
        sink_->memory_bytes = sink_->maps->MemoryBytes();
      }
      latency_.Add("latency",
                   std::chrono::duration<double>(Clock::now() - queued.received).count());
      // A time stamp on the system clock (a live client's capture time, as the drone client
      // sends): the latency from capture to fusion, across both processes.
      const double since_capture = SystemClockSeconds() - queued.frame.timestamp_s;
      if (since_capture >= 0 && since_capture < 300) latency_.Add("capture", since_capture);
    }
  }
}

void Session::SkeletonLoop() {
  std::uint64_t seen = 0;
  RateLimiter error_log(std::chrono::seconds(2));
  while (auto latest = latest_frame_.Take(&seen)) {
    const auto& [sequence, frame] = *latest;
    Detections found = FindDetections(sequence);
    if (found != nullptr) {
      detections_shared_++;
    } else {
      StatusOr<std::vector<people::DetectedPerson>> detected = pipeline_.Detect(*frame);
      if (!detected.ok()) {
        if (error_log.Allow()) {
          HM_LOG_WARN("session {}: skeleton detection failed: {}", id(),
                      detected.status().ToString());
        }
        continue;
      }
      found = std::make_shared<const std::vector<people::DetectedPerson>>(std::move(*detected));
      ShareDetections(sequence, found);
    }
    // Mask-only people (too unsure to publish) are dropped here.
    std::vector<people::Skeleton> skeletons =
        people::TrackPeople(*found, frame->timestamp_s, frame->world_from_camera.translation(), 0.0,
                            &live_tracker_, nullptr);
    // Bodies only while someone listens: the live skeletons are for the subscribers alone.
    const bool listened = setup_.live_subscribers == nullptr || *setup_.live_subscribers > 0;
    const std::vector<std::optional<people::BodyPose>> bodies =
        setup_.parts.fitter != nullptr && listened
            ? FitBodies(*setup_.parts.fitter, skeletons, setup_.pipeline.people.floor_known,
                        frame->index)
            : std::vector<std::optional<people::BodyPose>>();
    nlohmann::json line = SkeletonsLine(*frame, skeletons, bodies, *found);
    line["session"] = id();
    skeleton_frames_++;
    std::lock_guard<std::mutex> lock(latest_mutex_);
    latest_skeletons_json_ = line.dump();
  }
}

SessionStats Session::Stats() const {
  SessionStats s;
  s.id = id();
  s.client = setup_.client;
  s.protocol = setup_.protocol;
  s.received = received_;
  PipelineStats p;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    p = pipeline_stats_;
  }
  s.rejected = rejected_;
  s.fused = p.fused;
  s.without_depth = p.without_depth();
  for (size_t i = 0; i < kNotFusedCount; ++i) s.not_fused[i] = p.not_fused[i];
  // A frame the maps refused was decoded but not fused: counted with the rejected.
  s.rejected += p.not_fused[static_cast<size_t>(NotFused::kIntegrateFailed)];
  s.depopulated_pixels = p.depopulated_pixels;
  s.free_space_pixels = p.free_space_pixels;
  s.occupied_veto_pixels = p.occupied_veto_pixels;
  s.skeleton_frames = skeleton_frames_;
  s.skeletons = p.skeletons;
  s.bodies = p.bodies;
  for (size_t i = 0; i < s.bodies_rejected.size(); ++i) s.bodies_rejected[i] = p.bodies_rejected[i];
  s.detections_shared = detections_shared_;
  s.queue = queue_.counters();
  Clock::time_point end = Clock::now();
  {
    std::lock_guard<std::mutex> lock(finish_mutex_);
    if (finished_) end = finished_at_;
    s.finished = finished_;
  }
  const double elapsed = std::chrono::duration<double>(end - started_).count();
  s.input_fps = s.received / std::max(elapsed, 1e-9);
  s.mapping_hz = s.fused / std::max(elapsed, 1e-9);
  s.skeleton_hz = s.skeleton_frames / std::max(elapsed, 1e-9);
  const auto summaries = latency_.Summaries();
  if (const auto it = summaries.find("latency"); it != summaries.end()) {
    s.mean_latency_ms = it->second.mean_ms;
    s.p95_latency_ms = it->second.p95_ms;
  }
  if (const auto it = summaries.find("capture"); it != summaries.end()) {
    s.capture_latency_frames = it->second.count;
    s.median_capture_latency_ms = it->second.median_ms;
    s.p95_capture_latency_ms = it->second.p95_ms;
  }
  s.output_dir = sink_->directory.string();
  s.saved = saved_;
  {
    std::lock_guard<std::mutex> lock(save_mutex_);
    s.save_error = save_error_;
  }
  return s;
}

nlohmann::json SessionStatsJson(const SessionStats& s) {
  return {{"id", s.id},
          {"client", s.client},
          {"protocol", s.protocol},
          {"received", s.received},
          {"fused", s.fused},
          {"without_depth", s.without_depth},
          {"not_fused", NotFusedJson(s.not_fused)},
          {"rejected", s.rejected},
          {"dropped_new", s.queue.discarded},
          {"dropped_queued", s.queue.replaced},
          {"queued", s.queue.queued},
          {"input_fps", s.input_fps},
          {"mapping_hz", s.mapping_hz},
          {"depopulated_pixels", s.depopulated_pixels},
          {"free_space_pixels", s.free_space_pixels},
          {"occupied_veto_pixels", s.occupied_veto_pixels},
          {"skeleton_frames", s.skeleton_frames},
          {"skeletons", s.skeletons},
          {"bodies", s.bodies},
          {"bodies_rejected", BodiesRejectedJson(s.bodies_rejected)},
          {"skeleton_hz", s.skeleton_hz},
          {"detections_shared", s.detections_shared},
          {"mean_latency_ms", s.mean_latency_ms},
          {"p95_latency_ms", s.p95_latency_ms},
          {"capture_latency_frames", s.capture_latency_frames},
          {"median_capture_latency_ms", s.median_capture_latency_ms},
          {"p95_capture_latency_ms", s.p95_capture_latency_ms},
          {"finished", s.finished},
          {"saved", s.saved},
          {"save_error", s.save_error},
          {"output_dir", s.output_dir}};
}

Status SaveSink(MapSink& sink, const PictureOptions& picture,
                const std::vector<SessionStats>& sessions) {
  PeopleOverlay people;
  {
    std::lock_guard<std::mutex> lock(sink.people_mutex);
    people = sink.people.overlay();
  }
  if (sink.fitter != nullptr) AddRecentBodies(*sink.fitter, &people);
  std::lock_guard<std::mutex> lock(sink.mutex);
  HM_ASSIGN_OR_RETURN(OutputSet set, OutputSet::Begin(sink.directory));
  std::vector<std::string> outputs;
  HM_RETURN_IF_ERROR(
      WriteMapOutputs(*sink.maps, sink.poses, picture, set.staging(), &outputs, &people));
  nlohmann::json metrics;
  metrics["frames_fused"] = sink.fused;
  nlohmann::json maps = nlohmann::json::object();
  for (const auto& map : sink.maps->maps()) maps[map->name()] = map->Stats();
  metrics["maps"] = maps;
  nlohmann::json timings = nlohmann::json::object();
  for (const auto& [stage, s] : sink.stats.Summaries()) {
    timings[stage] = {{"count", s.count},
                      {"mean_ms", s.mean_ms},
                      {"median_ms", s.median_ms},
                      {"p95_ms", s.p95_ms}};
  }
  metrics["timings_ms"] = timings;
  nlohmann::json list = nlohmann::json::array();
  for (const SessionStats& s : sessions) {
    list.push_back(SessionStatsJson(s));
  }
  metrics["sessions"] = list;
  HM_RETURN_IF_ERROR(
      WriteFileBytes(set.staging() / "metrics.json",
                     metrics.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n"));
  return set.Commit().status();
}

}  // namespace hybridmap
