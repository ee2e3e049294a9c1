#include "hybridmap/server/mapping_server.h"

#include <fmt/format.h>

#include <fstream>
#include <future>
#include <nlohmann/json.hpp>

#include "hybridmap/core/config.h"
#include "hybridmap/core/log.h"
#include "hybridmap/core/thread_pool.h"
#include "hybridmap/core/timing.h"
#include "hybridmap/io/gltf.h"
#include "hybridmap/io/json_io.h"
#include "hybridmap/mapping/depopulate.h"
#include "hybridmap/net/legacy_protocol.h"
#include "hybridmap/net/wire_frame.h"
#include "hybridmap/people/keypoint_set.h"
#include "hybridmap/server/map_outputs.h"
#include "hybridmap/server/map_people_masks.h"
#include "hybridmap/server/skeleton_output.h"

namespace hybridmap {

namespace native = net::native;
namespace legacy = net::legacy;
using Clock = std::chrono::steady_clock;
using net::DecodeWireFrame;
using net::WireFrame;
using std::chrono::milliseconds;

Status ServeConfig::Validate() const {
  for (int port : {native_port, legacy_port}) {
    if (port < -1 || port > 65535)
      return InvalidArgumentError(fmt::format("port {} must be in -1..65535", port));
  }
  if (native_port == -1 && legacy_port == -1)
    return InvalidArgumentError("both native_port and legacy_port are off (-1)");
  if (queue_capacity < 1 || queue_capacity > 1000) {
    return InvalidArgumentError(
        fmt::format("queue_capacity = {} must be in 1..1000", queue_capacity));
  }
  PoolFullStrategy s;
  if (!ParsePoolFullStrategy(pool_full_strategy, &s)) {
    return InvalidArgumentError("pool_full_strategy = '" + pool_full_strategy +
                                "' is not one of replace_random, discard, wait, grow");
  }
  if (read_timeout_ms < 10 || write_timeout_ms < 10) {
    return InvalidArgumentError(
        fmt::format("read_timeout_ms = {} and write_timeout_ms = {} must be >= 10", read_timeout_ms,
                    write_timeout_ms));
  }
  if (!(stats_interval_s > 0))
    return InvalidArgumentError(
        fmt::format("stats_interval_s = {} must be positive", stats_interval_s));
  if (mapping_threads < 1 || mapping_threads > 64) {
    return InvalidArgumentError(
        fmt::format("mapping_threads = {} must be in 1..64", mapping_threads));
  }
  if (max_clients < 1)
    return InvalidArgumentError(fmt::format("max_clients = {} must be >= 1", max_clients));
  if (max_message_mb < 1 || max_message_mb > 1024) {
    return InvalidArgumentError(
        fmt::format("max_message_mb = {} must be in 1..1024", max_message_mb));
  }
  if (output_dir.empty()) return InvalidArgumentError("output_dir is empty");
  if (depth != "auto" && depth != "sensor") {
    return InvalidArgumentError("depth = '" + depth + "' is not one of auto, sensor");
  }
  HM_RETURN_IF_ERROR(mvs.Validate());
  HM_RETURN_IF_ERROR(postprocess.Validate());
  if (skeleton_detector != "none" && skeleton_detector != "movenet" &&
      skeleton_detector != "movenet_blazepose" && skeleton_detector != "remote") {
    return InvalidArgumentError("skeleton_detector = '" + skeleton_detector +
                                "' is not one of none, movenet, movenet_blazepose, remote");
  }
  HM_RETURN_IF_ERROR(detection.Validate());
  if (skeleton_detector == "remote")
    HM_RETURN_IF_ERROR(remote_detector.Validate().WithContext("remote_detector"));
  HM_RETURN_IF_ERROR(tracking.Validate());
  HM_RETURN_IF_ERROR(bodies.Validate().WithContext("bodies"));
  if (people_masks != "none" && people_masks != "skeletons") {
    return InvalidArgumentError("people_masks = '" + people_masks +
                                "' is not one of none, skeletons");
  }
  if (people_masks == "skeletons" && skeleton_detector == "none") {
    return InvalidArgumentError("people_masks = skeletons needs a skeleton_detector");
  }
  HM_RETURN_IF_ERROR(masker.Validate().WithContext("masker"));
  if (!(mask_unseen_s >= 0.0 && mask_unseen_s <= 60.0)) {
    return InvalidArgumentError(
        fmt::format("mask_unseen_s = {} must be in [0, 60]", mask_unseen_s));
  }
  HM_RETURN_IF_ERROR(free_space.Validate());
  if (free_space.enabled && !maps.use_octree && free_space_map.empty()) {
    return InvalidArgumentError(
        "free_space.enabled needs the octree's free space (maps.use_octree = true, or a "
        "free_space_map)");
  }
  if (!free_space_map.empty() && !free_space.enabled) {
    return InvalidArgumentError("free_space_map = '" + free_space_map +
                                "' needs free_space.enabled = true");
  }
  HM_RETURN_IF_ERROR(maps.Validate());
  return picture.Validate();
}

/// The maps one or more sessions fuse into.
struct MapSink {
  std::filesystem::path directory;
  std::unique_ptr<ThreadPool> pool;
  std::mutex mutex;
  std::unique_ptr<MapSet> maps;  // guarded by mutex
  std::vector<Rigid3d> poses;    // guarded by mutex: of the fused frames
  StageStats stats;
  std::uint64_t fused = 0;  // guarded by mutex
  std::mutex people_mutex;  // apart from `mutex`: the skeleton workers must not wait on fusion
  PeopleHistory people;     // guarded by people_mutex: drawn in map.png
  const people::BodyFitter* fitter = nullptr;  // the server's; null: no bodies
};

namespace {

struct QueuedFrame {
  WireFrame wire;
  Clock::time_point received;
};

/// Copies `wire` into a pooled element, reusing its buffers.
void CopyInto(const WireFrame& wire, WireFrame* element) {
  element->index = wire.index;
  element->timestamp_s = wire.timestamp_s;
  element->world_from_camera = wire.world_from_camera;
  element->color_encoding = wire.color_encoding;
  element->color_bytes.assign(wire.color_bytes.begin(), wire.color_bytes.end());
  element->depth_encoding = wire.depth_encoding;
  element->depth_bytes.assign(wire.depth_bytes.begin(), wire.depth_bytes.end());
}

}  // namespace

/// One client's session: its queue and its static mapping worker.
class Session {
 public:
  Session(std::uint64_t id, std::string client, std::string protocol,
          net::SessionCalibration calibration, const ServeConfig& config, PoolFullStrategy strategy,
          std::shared_ptr<MapSink> sink, const people::SkeletonDetector* detector,
          const people::PeopleMasker* masker, const MapPeopleMasks* map_masks, bool floor_known)
      : id_(id),
        client_(std::move(client)),
        protocol_(std::move(protocol)),
        calibration_(std::move(calibration)),
        sink_(std::move(sink)),
        queue_(static_cast<size_t>(config.queue_capacity), strategy,
               static_cast<std::uint64_t>(config.seed)),
        use_mvs_(config.depth == "auto"),
        mvs_options_(config.mvs),
        mvs_threads_(config.mapping_threads),
        postprocessor_(config.postprocess),
        detector_(detector),
        floor_known_(floor_known),
        mask_people_(detector != nullptr && masker != nullptr &&
                     config.people_masks == "skeletons"),
        min_keypoint_score_(config.detection.min_keypoint_score),
        masker_(masker),
        mask_unseen_s_(config.mask_unseen_s),
        map_masks_(map_masks),
        mask_tracker_(config.tracking),
        tracker_(config.tracking),
        started_(Clock::now()) {
    worker_ = std::thread([this] { WorkerLoop(); });
    if (detector_ != nullptr) {
      const std::filesystem::path path =
          sink_->directory /
          (config.shared_map ? fmt::format("skeletons-session-{}.jsonl", id) : "skeletons.jsonl");
      std::error_code ec;
      std::filesystem::create_directories(sink_->directory, ec);
      skeletons_file_.open(path);
      if (!skeletons_file_) HM_LOG_ERROR("session {}: cannot write {}", id, path.string());
      skeleton_worker_ = std::thread([this] { SkeletonLoop(); });
    }
  }
  ~Session() { Finish(); }

  std::uint64_t id() const { return id_; }
  const std::shared_ptr<MapSink>& sink() const { return sink_; }

  native::FrameResult Submit(const WireFrame& wire) {
    received_++;
    auto handle = queue_.BeginPush();
    if (!handle) return native::FrameResult::kDropped;
    CopyInto(wire, &handle.element()->wire);
    handle.element()->received = Clock::now();
    if (detector_ != nullptr) {
      // The live slot keeps only the newest frame; the skeleton worker never sees one twice.
      {
        std::lock_guard<std::mutex> lock(latest_mutex_);
        CopyInto(wire, &latest_);
        ++latest_sequence_;
      }
      latest_cv_.notify_one();
    }
    return native::FrameResult::kQueued;
  }

  /// The newest skeleton result as JSON (empty before the first).
  std::string LatestSkeletonsJson() const {
    std::lock_guard<std::mutex> lock(latest_mutex_);
    return latest_skeletons_json_;
  }

  void MarkSaved() { saved_ = true; }

  /// Refuses further frames (a producer waiting for room is woken and drops its frame).
  void StopIntake() { queue_.Shutdown(); }

  /// No more frames: the worker fuses what is queued, then stops. Idempotent.
  void Finish() {
    queue_.Shutdown();
    {
      std::lock_guard<std::mutex> lock(latest_mutex_);
      stop_skeletons_ = true;
    }
    latest_cv_.notify_all();
    std::lock_guard<std::mutex> lock(finish_mutex_);
    if (worker_.joinable()) worker_.join();
    if (skeleton_worker_.joinable()) skeleton_worker_.join();
    if (!finished_) finished_at_ = Clock::now();
    finished_ = true;
  }

  SessionStats Stats() const {
    SessionStats s;
    s.id = id_;
    s.client = client_;
    s.protocol = protocol_;
    s.received = received_;
    s.rejected = rejected_;
    s.fused = fused_;
    s.without_depth = without_depth_;
    s.skeleton_frames = skeleton_frames_;
    s.depopulated_pixels = depopulated_;
    s.free_space_pixels = free_space_pixels_;
    s.occupied_veto_pixels = occupied_veto_pixels_;
    s.skeletons = skeletons_found_;
    s.bodies = bodies_fitted_;
    for (size_t i = 0; i < s.bodies_rejected.size(); ++i)
      s.bodies_rejected[i] = bodies_rejected_[i];
    s.queue = queue_.counters();
    Clock::time_point end = Clock::now();
    {
      std::lock_guard<std::mutex> lock(finish_mutex_);
      if (finished_) end = finished_at_;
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
    s.output_dir = sink_->directory.string();
    s.saved = saved_;
    {
      std::lock_guard<std::mutex> lock(finish_mutex_);
      s.finished = finished_;
    }
    return s;
  }

 private:
  void WorkerLoop() {
    RateLimiter rejected_log(std::chrono::seconds(2));
    while (auto item = queue_.Pop()) {
      StatusOr<Frame> frame = DecodeWireFrame(item->wire, calibration_);
      if (!frame.ok()) {
        rejected_++;
        if (rejected_log.Allow())
          HM_LOG_WARN("session {}: frame {} rejected: {}", id_, item->wire.index,
                      frame.status().ToString());
        continue;
      }
      std::optional<DepthImage> depth;
      PinholeCamera depth_camera;
      const bool sensor_depth = frame->depth.has_value();
      if (sensor_depth) {
        depth = std::move(frame->depth);
        depth_camera = frame->depth_camera;
      }
      // The people of this very frame (the live worker's result may belong to a newer frame)
      // are detected while its depth is estimated; the future joins before `frame` goes.
      std::future<StatusOr<std::vector<people::DetectedPerson>>> found_future;
      if (mask_people_) {
        const DepthImage* known_depth = depth && depth->width() == frame->color.width() &&
                                                depth->height() == frame->color.height()
                                            ? &*depth
                                            : nullptr;
        found_future = std::async(std::launch::async, [this, &frame, known_depth] {
          people::DetectorFrame in;
          in.color = &frame->color;
          in.camera = frame->color_camera;
          in.world_from_camera = frame->world_from_camera;
          in.floor_known = floor_known_;
          in.frame_index = frame->index, in.timestamp_s = frame->timestamp_s;
          in.depth = known_depth;
          return detector_->Detect(in);
        });
      }
      if (!sensor_depth && use_mvs_) {
        StatusOr<std::optional<DepthImage>> estimated = EstimateDepth(*frame, &depth_camera);
        if (!estimated.ok()) {
          rejected_++;
          if (rejected_log.Allow()) {
            HM_LOG_WARN("session {}: no depth for frame {}: {}", id_, frame->index,
                        estimated.status().ToString());
          }
          continue;
        }
        depth = std::move(*estimated);
      }
      if (!depth) {
        without_depth_++;
        continue;
      }
      if (found_future.valid()) {
        StatusOr<std::vector<people::DetectedPerson>> found = found_future.get();
        if (found.ok()) {
          const bool estimated_depth = !sensor_depth && depth->width() == frame->color.width() &&
                                       depth->height() == frame->color.height();
          for (people::DetectedPerson& p : *found) {
            // Detected before the estimated depth existed: placed again with it.
            if (estimated_depth && p.image.keypoint_set == people::KeypointSetId::kCoco17) {
              std::optional<people::Skeleton> placed =
                  people::PlaceCoco17(p.image, frame->color_camera, frame->world_from_camera,
                                      &*depth, floor_known_, min_keypoint_score_);
              if (placed) p.world = std::move(placed);
            }
          }
          // Tracked apart from the skeleton worker (which sees other frames), for the people
          // the detector loses in this frame (mask_unseen_s).
          std::vector<people::Skeleton> skeletons;
          people::TrackPeople(std::move(*found), frame->timestamp_s,
                              frame->world_from_camera.translation(), mask_unseen_s_,
                              &mask_tracker_, &skeletons);
          StatusOr<Mask> mask = people::MakeMaskWithDepth(*masker_, &*frame, &depth, depth_camera,
                                                          floor_known_, skeletons);
          if (mask.ok() && map_masks_ != nullptr && map_masks_->enabled()) {
            StatusOr<std::optional<Mask>> spared =
                map_masks_->Spared(&*frame, &depth, depth_camera, floor_known_, skeletons);
            if (spared.ok()) {
              // The octree is the sink's, which other sessions may be fusing into (a map
              // file's is read-only).
              std::unique_lock<std::mutex> lock(sink_->mutex, std::defer_lock);
              if (!map_masks_->map_alone() && sink_->maps->octree() != nullptr) lock.lock();
              const FreeSpaceChange change = map_masks_->Apply(
                  sink_->maps->octree(), *depth, depth_camera, frame->world_from_camera,
                  *spared ? &**spared : nullptr, &*mask);
              free_space_pixels_ += change.added;
              occupied_veto_pixels_ += change.removed;
            } else if (rejected_log.Allow()) {
              HM_LOG_WARN("session {}: frame {}: no free-space masks: {}", id_, frame->index,
                          spared.status().ToString());
            }
          }
          if (mask.ok()) {
            StatusOr<size_t> removed = DepopulateDepth(*mask, &*depth);
            if (removed.ok()) depopulated_ += *removed;
          }
        } else if (rejected_log.Allow()) {
          HM_LOG_WARN("session {}: people detection failed: {}", id_, found.status().ToString());
        }
      }
      {
        MapInput in;
        in.depth = &*depth;
        in.depth_camera = depth_camera;
        in.color = &frame->color;
        in.color_camera = frame->color_camera;
        in.world_from_camera = frame->world_from_camera;
        std::lock_guard<std::mutex> lock(sink_->mutex);
        if (Status s = sink_->maps->Integrate(in, &sink_->stats); !s.ok()) {
          rejected_++;
          HM_LOG_WARN("session {}: frame {} not fused: {}", id_, frame->index, s.ToString());
          continue;
        }
        sink_->poses.push_back(frame->world_from_camera);
        sink_->fused++;
      }
      fused_++;
      latency_.Add("latency", std::chrono::duration<double>(Clock::now() - item->received).count());
    }
  }

  void SkeletonLoop() {
    std::uint64_t seen = 0;
    WireFrame wire;
    RateLimiter error_log(std::chrono::seconds(2));
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(latest_mutex_);
        latest_cv_.wait(lock, [&] { return stop_skeletons_ || latest_sequence_ != seen; });
        if (stop_skeletons_) return;
        seen = latest_sequence_;
        std::swap(wire, latest_);
      }
      StatusOr<Frame> frame = DecodeWireFrame(wire, calibration_);
      if (!frame.ok()) continue;
      people::DetectorFrame in;
      in.color = &frame->color;
      in.camera = frame->color_camera;
      in.world_from_camera = frame->world_from_camera;
      in.floor_known = floor_known_;
      in.frame_index = frame->index, in.timestamp_s = frame->timestamp_s;
      if (frame->depth && frame->depth->width() == frame->color.width() &&
          frame->depth->height() == frame->color.height()) {
        in.depth = &*frame->depth;
      }
      StatusOr<std::vector<people::DetectedPerson>> found = detector_->Detect(in);
      if (!found.ok()) {
        if (error_log.Allow())
          HM_LOG_WARN("session {}: skeleton detection failed: {}", id_, found.status().ToString());
        continue;
      }
      // Mask-only people (too unsure to publish) are dropped here.
      std::vector<people::Skeleton> skeletons =
          people::TrackPeople(std::move(*found), frame->timestamp_s,
                              frame->world_from_camera.translation(), 0.0, &tracker_, nullptr);
      std::vector<std::optional<people::BodyPose>> bodies;
      if (sink_->fitter != nullptr) {
        const std::optional<Eigen::Vector3d> up =
            floor_known_ ? std::optional<Eigen::Vector3d>(Eigen::Vector3d::UnitZ()) : std::nullopt;
        for (const people::Skeleton& s : skeletons) {
          // An implausible skeleton (body_plausibility.h) gets no body; it is still published.
          const people::PlausibilityResult plausible = sink_->fitter->CheckPlausibility(s, up);
          if (!plausible.plausible()) {
            HM_LOG_DEBUG("session {}: frame {}: track {} gets no body: {} ({})", id_, frame->index,
                         s.track_id, people::ImplausibilityName(plausible.reason),
                         plausible.detail);
            bodies_rejected_[static_cast<size_t>(plausible.reason)]++;
            bodies.push_back(std::nullopt);
            continue;
          }
          StatusOr<people::FittedBody> body = sink_->fitter->Fit(s);
          bodies.push_back(body.ok() ? std::optional(body->pose) : std::nullopt);
          bodies_fitted_ += body.ok();
        }
      }
      {
        std::lock_guard<std::mutex> lock(sink_->people_mutex);
        sink_->people.Add(frame->timestamp_s, skeletons, static_cast<int>(id_), bodies);
      }
      const nlohmann::json line = {{"session", id_},
                                   {"frame", frame->index},
                                   {"timestamp_s", frame->timestamp_s},
                                   {"people", SkeletonsJson(skeletons, bodies)}};
      const std::string text = line.dump();
      if (skeletons_file_) skeletons_file_ << text << "\n" << std::flush;
      skeleton_frames_++;
      skeletons_found_ += skeletons.size();
      std::lock_guard<std::mutex> lock(latest_mutex_);
      latest_skeletons_json_ = text;
    }
  }

  /// Multi-view stereo against this session's keyframes, then the paper's post-processing;
  /// empty while there is no suitable keyframe yet.
  StatusOr<std::optional<DepthImage>> EstimateDepth(const Frame& frame, PinholeCamera* camera) {
    if (estimator_ == nullptr) {
      mvs_pool_ = std::make_unique<ThreadPool>(mvs_threads_);
      HM_ASSIGN_OR_RETURN(estimator_, MakeDepthEstimator(mvs_options_, mvs_pool_.get()));
    }
    HM_ASSIGN_OR_RETURN(std::optional<DepthEstimate> estimate, estimator_->Estimate(frame));
    if (!estimate) return std::optional<DepthImage>();
    *camera = estimate->camera;
    HM_ASSIGN_OR_RETURN(const bool kept,
                        postprocessor_.Process(frame.world_from_camera, *camera, &estimate->depth));
    if (!kept) return std::optional<DepthImage>();
    return std::optional<DepthImage>(std::move(estimate->depth));
  }

  const std::uint64_t id_;
  const std::string client_, protocol_;
  const net::SessionCalibration calibration_;
  const std::shared_ptr<MapSink> sink_;
  PooledQueue<QueuedFrame> queue_;
  const bool use_mvs_;
  const DepthEstimatorOptions mvs_options_;
  const int mvs_threads_;
  std::unique_ptr<ThreadPool> mvs_pool_;            // worker thread only
  std::unique_ptr<DepthEstimator> estimator_;       // worker thread only
  DepthPostProcessor postprocessor_;                // worker thread only
  const people::SkeletonDetector* const detector_;  // null: no live skeletons
  const bool floor_known_;
  const bool mask_people_;
  const double min_keypoint_score_;
  const people::PeopleMasker* const masker_;  // the server's; set when mask_people_
  const double mask_unseen_s_;
  const MapPeopleMasks* const map_masks_;  // the server's; null when not masking
  std::atomic<std::uint64_t> free_space_pixels_{0}, occupied_veto_pixels_{0};
  people::SkeletonTracker mask_tracker_;  // mapping worker only
  std::atomic<std::uint64_t> depopulated_{0};
  people::SkeletonTracker tracker_;  // skeleton worker only
  std::ofstream skeletons_file_;     // skeleton worker only (after construction)
  mutable std::mutex latest_mutex_;
  std::condition_variable latest_cv_;
  WireFrame latest_;                   // guarded by latest_mutex_
  std::uint64_t latest_sequence_ = 0;  // guarded by latest_mutex_
  bool stop_skeletons_ = false;        // guarded by latest_mutex_
  std::string latest_skeletons_json_;  // guarded by latest_mutex_
  std::atomic<std::uint64_t> skeleton_frames_{0}, skeletons_found_{0}, bodies_fitted_{0};
  std::array<std::atomic<std::uint64_t>, people::kImplausibilityCount> bodies_rejected_{};
  std::thread skeleton_worker_;
  const Clock::time_point started_;
  std::atomic<std::uint64_t> received_{0}, rejected_{0}, fused_{0}, without_depth_{0};
  std::atomic<bool> saved_{false};
  StageStats latency_;
  mutable std::mutex finish_mutex_;
  bool finished_ = false;            // guarded by finish_mutex_
  Clock::time_point finished_at_{};  // guarded by finish_mutex_
  std::thread worker_;
};

struct MappingServer::Connection {
  std::unique_ptr<net::TcpConnection> tcp;
  std::thread thread;
  std::atomic<bool> done{false};
};

MappingServer::MappingServer(const ServeConfig& config) : config_(config) {
  ParsePoolFullStrategy(config.pool_full_strategy, &strategy_);
  limits_.max_message_bytes = static_cast<std::uint32_t>(config.max_message_mb) << 20;
}

StatusOr<std::unique_ptr<MappingServer>> MappingServer::Start(const ServeConfig& config) {
  HM_RETURN_IF_ERROR(config.Validate());
  std::error_code ec;
  std::filesystem::create_directories(config.output_dir, ec);
  if (ec)
    return IoError("cannot create output directory '" + config.output_dir + "': " + ec.message());
  HM_RETURN_IF_ERROR(config::WriteFile(
      (std::filesystem::path(config.output_dir) / "config.yaml").string(), config));
  auto server = std::unique_ptr<MappingServer>(new MappingServer(config));
  if (config.skeleton_detector != "none") {
    people::SkeletonDetectorOptions detection = config.detection;
    detection.type = config.skeleton_detector;
    HM_ASSIGN_OR_RETURN(server->detector_,
                        net::MakeSkeletonDetector(detection, config.remote_detector));
    if (config.fit_bodies) {
      HM_ASSIGN_OR_RETURN(people::BodyFitter fitter, people::BodyFitter::Create(config.bodies));
      server->fitter_ = std::make_unique<people::BodyFitter>(std::move(fitter));
    }
    if (config.people_masks == "skeletons") {
      HM_ASSIGN_OR_RETURN(server->masker_, people::MakePeopleMasker(config.masker));
      HM_ASSIGN_OR_RETURN(
          MapPeopleMasks map_masks,
          MapPeopleMasks::Make(config.free_space, config.masker.depth_volumes,
                               config.free_space_map, config.free_space_map_with_live));
      server->map_masks_ = std::make_unique<MapPeopleMasks>(std::move(map_masks));
    }
  }
  if (config.native_port >= 0) {
    HM_ASSIGN_OR_RETURN(server->native_listener_,
                        net::TcpListener::Listen(config.listen_address, config.native_port));
  }
  if (config.legacy_port >= 0) {
    HM_ASSIGN_OR_RETURN(server->legacy_listener_,
                        net::TcpListener::Listen(config.listen_address, config.legacy_port));
    if (!config.access_token.empty()) {
      HM_LOG_WARN(
          "the original protocol (port {}) has no access token: anyone who can reach {} can stream "
          "to it",
          server->legacy_port(), config.listen_address);
    }
  }
  MappingServer* s = server.get();
  if (s->native_listener_)
    s->accept_threads_.emplace_back([s] { s->AcceptLoop(s->native_listener_.get(), false); });
  if (s->legacy_listener_)
    s->accept_threads_.emplace_back([s] { s->AcceptLoop(s->legacy_listener_.get(), true); });
  s->stats_thread_ = std::thread([s] { s->StatsLoop(); });
  HM_LOG_INFO("serving on {}: native protocol port {}, original protocol port {}; outputs in {}",
              config.listen_address, s->native_port(), s->legacy_port(), config.output_dir);
  return server;
}

MappingServer::~MappingServer() { Shutdown(); }

int MappingServer::native_port() const { return native_listener_ ? native_listener_->port() : -1; }
int MappingServer::legacy_port() const { return legacy_listener_ ? legacy_listener_->port() : -1; }

void MappingServer::AcceptLoop(net::TcpListener* listener, bool legacy) {
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stopping_) return;
    }
    ReapConnections(false);
    StatusOr<std::unique_ptr<net::TcpConnection>> tcp = listener->Accept(milliseconds(500));
    if (!tcp.ok()) {
      HM_LOG_WARN("accept failed: {}", tcp.status().ToString());
      continue;
    }
    if (*tcp == nullptr) continue;
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return;
    size_t open = 0;
    for (const auto& c : connections_) open += !c->done;
    if (static_cast<int>(open) >= config_.max_clients) {
      HM_LOG_WARN("refusing {}: {} clients already connected (max_clients)", (*tcp)->peer(), open);
      if (!legacy) {
        const auto e = native::EncodeMessage(
            native::MessageType::kError,
            native::EncodeError({native::ErrorCode::kServerShuttingDown, "too many clients"}));
        (void)(*tcp)->WriteAll(e, milliseconds(200));
      }
      continue;
    }
    auto c = std::make_unique<Connection>();
    c->tcp = std::move(*tcp);
    Connection* raw = c.get();
    HM_LOG_INFO("{} client connected from {}", legacy ? "original-protocol" : "native",
                raw->tcp->peer());
    c->thread = std::thread([this, raw, legacy] {
      if (legacy) {
        ServeLegacy(raw);
      } else {
        ServeNative(raw);
      }
      raw->done = true;
    });
    connections_.push_back(std::move(c));
  }
}

void MappingServer::ReapConnections(bool all) {
  std::list<std::unique_ptr<Connection>> finished;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = connections_.begin(); it != connections_.end();) {
      if (all || (*it)->done) {
        finished.push_back(std::move(*it));
        it = connections_.erase(it);
      } else {
        ++it;
      }
    }
  }
  for (auto& c : finished) {
    if (all) c->tcp->Shutdown();
  }
  for (auto& c : finished) {
    if (c->thread.joinable()) c->thread.join();
  }
}

std::shared_ptr<Session> MappingServer::OpenSession(const std::string& client,
                                                    const std::string& protocol,
                                                    const net::SessionCalibration& calibration,
                                                    bool gravity_aligned) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (stopping_) return nullptr;
  const std::uint64_t id = next_session_id_++;
  const std::string sink_name = config_.shared_map ? "shared" : fmt::format("session-{}", id);
  std::shared_ptr<MapSink>& sink = sinks_[sink_name];
  if (sink == nullptr) {
    sink = std::make_shared<MapSink>();
    sink->directory = std::filesystem::path(config_.output_dir) / sink_name;
    sink->pool = std::make_unique<ThreadPool>(config_.mapping_threads);
    auto maps = MapSet::Make(config_.maps, sink->pool.get());
    HM_CHECK(maps.ok()) << maps.status().ToString();  // options were validated at start
    sink->maps = std::move(*maps);
    sink->fitter = fitter_.get();
  }
  auto session =
      std::make_shared<Session>(id, client, protocol, calibration, config_, strategy_, sink,
                                detector_.get(), masker_.get(), map_masks_.get(), gravity_aligned);
  sessions_[id] = session;
  HM_LOG_INFO(
      "session {} opened for {} ({}), colour {}{}", id, client, protocol,
      calibration.color_camera.ToString(),
      calibration.depth_camera ? ", depth " + calibration.depth_camera->ToString() : ", no depth");
  return session;
}

namespace {

/// A session's figures as JSON (metrics.json, server_stats.json and the Stats channel).
nlohmann::json SessionJson(const SessionStats& s) {
  return {{"id", s.id},
          {"client", s.client},
          {"protocol", s.protocol},
          {"received", s.received},
          {"fused", s.fused},
          {"without_depth", s.without_depth},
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
          {"mean_latency_ms", s.mean_latency_ms},
          {"p95_latency_ms", s.p95_latency_ms},
          {"finished", s.finished},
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
  std::vector<std::string> outputs;
  HM_RETURN_IF_ERROR(
      WriteMapOutputs(*sink.maps, sink.poses, picture, sink.directory, &outputs, &people));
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
    list.push_back(SessionJson(s));
  }
  metrics["sessions"] = list;
  return WriteJsonFile(sink.directory / "metrics.json", metrics);
}

}  // namespace

void MappingServer::CloseSession(const std::shared_ptr<Session>& session) {
  if (session == nullptr) return;
  session->Finish();
  std::vector<SessionStats> using_sink;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [id, s] : sessions_) {
      if (s->sink() == session->sink()) using_sink.push_back(s->Stats());
    }
  }
  if (Status s = SaveSink(*session->sink(), config_.picture, using_sink); !s.ok()) {
    HM_LOG_ERROR("session {}: saving failed: {}", session->id(), s.ToString());
  }
  session->MarkSaved();
  const SessionStats st = session->Stats();
  HM_LOG_INFO(
      "session {} closed: {} frames received, {} fused, {} dropped, {} rejected; saved in {}",
      st.id, st.received, st.fused, st.queue.discarded + st.queue.replaced, st.rejected,
      st.output_dir);
}

void MappingServer::LogClientError(const Connection& c, const Status& status) {
  closed_for_errors_++;
  HM_LOG_WARN("closing {}: {}", c.tcp->peer(), status.ToString());
}

void MappingServer::ServeNative(Connection* c) {
  net::TcpConnection& tcp = *c->tcp;
  const milliseconds read_timeout(config_.read_timeout_ms), write_timeout(config_.write_timeout_ms);
  const milliseconds idle_timeout(config_.idle_timeout_ms);
  native::MessageFramer framer(limits_);
  std::shared_ptr<Session> session;
  std::uint32_t channels = 0;
  std::map<std::string, std::uint64_t> published;  // map name -> frames fused when last sent
  Clock::time_point next_stats = Clock::now();
  std::vector<std::uint8_t> buffer(1 << 16);
  auto send = [&](native::MessageType type, const std::vector<std::uint8_t>& payload) {
    return tcp.WriteAll(native::EncodeMessage(type, payload), write_timeout);
  };
  auto fail = [&](native::ErrorCode code, const Status& why) {
    LogClientError(*c, why);
    (void)send(native::MessageType::kError, native::EncodeError({code, why.message()}));
  };
  bool open = true;
  while (open) {
    // A subscriber that only listens is woken to send its statistics.
    // Mid-message the read timeout applies (a stalled client), between messages the idle one; a
    // subscriber that only listens is woken to send its statistics.
    milliseconds wait = framer.buffered() > 0 ? read_timeout : idle_timeout;
    if (channels != 0 && framer.buffered() == 0) {
      wait = milliseconds(static_cast<int>(1000 * config_.stats_interval_s));
    }
    StatusOr<size_t> n = tcp.ReadSome(buffer, wait);
    if (!n.ok()) {
      if (channels != 0 && n.status().code() == StatusCode::kFailedPrecondition) {
        n = size_t{0};
      } else {
        bool stopping;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          stopping = stopping_;
        }
        if (!stopping) {
          if (session != nullptr) {
            LogClientError(*c, n.status().WithContext("before end of stream"));
          } else if (n.status().code() != StatusCode::kDataLoss || framer.buffered() > 0) {
            LogClientError(*c, n.status());
          }
        }
        break;
      }
    }
    framer.Feed(std::span(buffer).first(*n));
    for (;;) {
      StatusOr<std::optional<native::Message>> next = framer.Next();
      if (!next.ok()) {
        fail(native::ErrorCode::kMalformed, next.status());
        open = false;
        break;
      }
      if (!next->has_value()) break;
      const native::Message& m = **next;
      if (session == nullptr && channels == 0 && m.type != native::MessageType::kHello &&
          m.type != native::MessageType::kSubscribe) {
        fail(native::ErrorCode::kProtocolViolation,
             InvalidArgumentError("the first message must be Hello or Subscribe"));
        open = false;
        break;
      }
      Status status;
      switch (m.type) {
        case native::MessageType::kHello: {
          if (session != nullptr) {
            fail(native::ErrorCode::kProtocolViolation, InvalidArgumentError("a second Hello"));
            open = false;
            break;
          }
          StatusOr<native::Hello> hello = native::DecodeHello(m.payload, limits_);
          if (!hello.ok()) {
            fail(native::ErrorCode::kMalformed, hello.status().WithContext("hello"));
            open = false;
            break;
          }
          if (hello->access_token != config_.access_token) {
            fail(native::ErrorCode::kUnauthorised,
                 InvalidArgumentError(hello->access_token.empty() ? "an access token is required"
                                                                  : "wrong access token"));
            open = false;
            break;
          }
          session = OpenSession(hello->client_name.empty() ? tcp.peer() : hello->client_name,
                                "native", hello->calibration, hello->gravity_aligned);
          if (session == nullptr) {
            (void)send(native::MessageType::kError,
                       native::EncodeError({native::ErrorCode::kServerShuttingDown,
                                            "the server is shutting down"}));
            open = false;
            break;
          }
          status = send(native::MessageType::kHelloAck,
                        native::EncodeHelloAck(
                            {session->id(), std::min<std::uint16_t>(hello->max_in_flight, 16)}));
          break;
        }
        case native::MessageType::kFrame: {
          if (session == nullptr) {
            fail(native::ErrorCode::kProtocolViolation,
                 InvalidArgumentError("a frame before Hello"));
            open = false;
            break;
          }
          StatusOr<native::FramePayload> frame = native::DecodeFrame(m.payload, limits_);
          if (!frame.ok()) {
            fail(native::ErrorCode::kMalformed, frame.status().WithContext("frame"));
            open = false;
            break;
          }
          const native::FrameResult result = session->Submit(frame->frame);
          status = send(native::MessageType::kFrameAck,
                        native::EncodeFrameAck({frame->sequence, result}));
          break;
        }
        case native::MessageType::kEndOfStream: {
          if (session == nullptr) {
            fail(native::ErrorCode::kProtocolViolation,
                 InvalidArgumentError("end of stream before Hello"));
            open = false;
            break;
          }
          CloseSession(session);
          const SessionStats st = session->Stats();
          (void)send(native::MessageType::kEndAck,
                     native::EncodeEndAck(
                         {st.received, st.fused, st.queue.discarded + st.queue.replaced}));
          session = nullptr;
          open = false;
          break;
        }
        case native::MessageType::kSave: {
          if (session == nullptr) {
            status = SaveAll();
            if (status.ok())
              status = send(native::MessageType::kSaveAck, native::EncodeText(config_.output_dir));
            break;
          }
          std::vector<SessionStats> one = {session->Stats()};
          status = SaveSink(*session->sink(), config_.picture, one);
          if (status.ok()) {
            status = send(native::MessageType::kSaveAck,
                          native::EncodeText(session->sink()->directory.string()));
          }
          break;
        }
        case native::MessageType::kSubscribe: {
          StatusOr<std::uint32_t> ch = native::DecodeSubscribe(m.payload);
          if (!ch.ok()) {
            fail(native::ErrorCode::kMalformed, ch.status());
            open = false;
            break;
          }
          if ((*ch & native::kChannelSkeletons) && detector_ == nullptr) {
            HM_LOG_WARN("{} subscribed to skeletons, but skeleton_detector is none", tcp.peer());
          }
          channels = *ch;
          next_stats = Clock::now();
          break;
        }
        default:
          fail(native::ErrorCode::kProtocolViolation,
               InvalidArgumentError(
                   fmt::format("message type {} is not for the server", static_cast<int>(m.type))));
          open = false;
          break;
      }
      if (!status.ok()) {
        LogClientError(*c, status);
        open = false;
      }
      if (!open) break;
    }
    if (open && channels != 0 && Clock::now() >= next_stats) {
      if (!Publish(channels, &published, send).ok()) break;
      next_stats = Clock::now() + milliseconds(static_cast<int>(1000 * config_.stats_interval_s));
    }
  }
  // A client that vanished without end of stream: fuse and save what it sent.
  if (session != nullptr) CloseSession(session);
}

Status MappingServer::Publish(
    std::uint32_t channels, std::map<std::string, std::uint64_t>* published,
    const std::function<Status(native::MessageType, const std::vector<std::uint8_t>&)>& send) {
  if (channels & native::kChannelStats) {
    nlohmann::json j = nlohmann::json::array();
    for (const SessionStats& s : Sessions()) {
      j.push_back(SessionJson(s));
    }
    HM_RETURN_IF_ERROR(send(native::MessageType::kStats, native::EncodeText(j.dump())));
  }
  if (channels & native::kChannelSkeletons) {
    std::vector<std::shared_ptr<Session>> sessions;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& [id, session] : sessions_) sessions.push_back(session);
    }
    for (const auto& session : sessions) {
      const std::string json = session->LatestSkeletonsJson();
      if (!json.empty())
        HM_RETURN_IF_ERROR(send(native::MessageType::kSkeletons, native::EncodeText(json)));
    }
  }
  if (channels & native::kChannelMesh) {
    std::vector<std::pair<std::string, std::shared_ptr<MapSink>>> sinks;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& [name, sink] : sinks_) sinks.emplace_back(name, sink);
    }
    for (const auto& [name, sink] : sinks) {
      native::MapUpdate update;
      update.map_name = name;
      {
        std::lock_guard<std::mutex> lock(sink->mutex);
        if (sink->maps->tsdf() == nullptr || sink->fused == 0) continue;
        const auto it = published->find(name);
        if (it != published->end() && it->second == sink->fused) continue;
        update.frames_fused = sink->fused;
        StatusOr<std::string> glb = EncodeGlb(sink->maps->tsdf()->ExtractMesh());
        if (!glb.ok()) continue;
        update.glb.assign(glb->begin(), glb->end());
      }
      if (update.glb.size() > limits_.max_message_bytes - 1024) {
        HM_LOG_WARN("map {} is too large to publish ({} bytes)", name, update.glb.size());
        continue;
      }
      HM_RETURN_IF_ERROR(send(native::MessageType::kMapUpdate, native::EncodeMapUpdate(update)));
      (*published)[name] = update.frames_fused;
    }
  }
  return Status::Ok();
}

void MappingServer::ServeLegacy(Connection* c) {
  net::TcpConnection& tcp = *c->tcp;
  const milliseconds read_timeout(config_.read_timeout_ms), write_timeout(config_.write_timeout_ms);
  std::array<std::uint8_t, legacy::kCalibrationBytes> calibration_bytes;
  if (Status s = tcp.ReadExact(calibration_bytes, read_timeout); !s.ok()) {
    LogClientError(*c, s.WithContext("reading the calibration"));
    return;
  }
  StatusOr<net::SessionCalibration> calibration =
      legacy::DecodeCalibration(calibration_bytes, limits_);
  if (!calibration.ok()) {
    LogClientError(*c, calibration.status());
    return;
  }
  std::shared_ptr<Session> session = OpenSession(tcp.peer(), "original", *calibration, false);
  if (session == nullptr) return;
  const auto ack = legacy::EncodeAck();
  Status status = tcp.WriteAll(ack, write_timeout);
  std::array<std::uint8_t, legacy::kFrameHeaderBytes> header_bytes;
  std::vector<std::uint8_t> frame_bytes;
  while (status.ok()) {
    // The original protocol has no end of stream: a close between frames ends the session.
    StatusOr<size_t> first = tcp.ReadSome(std::span(header_bytes).first(1), read_timeout);
    if (!first.ok()) {
      if (first.status().code() != StatusCode::kDataLoss) status = first.status();
      break;
    }
    status = tcp.ReadExact(std::span(header_bytes).subspan(1), read_timeout);
    if (!status.ok()) break;
    StatusOr<legacy::FrameHeader> header =
        legacy::DecodeFrameHeader(header_bytes, *calibration, config_.legacy_compressed, limits_);
    if (!header.ok()) {
      status = header.status();
      break;
    }
    frame_bytes.resize(header->FrameBytes());
    status = tcp.ReadExact(frame_bytes, read_timeout);
    if (!status.ok()) break;
    StatusOr<WireFrame> wire = legacy::DecodeFrame(frame_bytes, *header, config_.legacy_compressed);
    if (!wire.ok()) {
      status = wire.status();
      break;
    }
    session->Submit(*wire);
    status = tcp.WriteAll(ack, write_timeout);
  }
  if (!status.ok()) {
    bool stopping;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping = stopping_;
    }
    if (!stopping) LogClientError(*c, status);
  }
  CloseSession(session);
}

std::vector<SessionStats> MappingServer::Sessions() const {
  std::vector<std::shared_ptr<Session>> sessions;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [id, s] : sessions_) sessions.push_back(s);
  }
  std::vector<SessionStats> out;
  for (const auto& s : sessions) out.push_back(s->Stats());
  return out;
}

Status MappingServer::SaveAll() {
  std::vector<std::shared_ptr<MapSink>> sinks;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [name, sink] : sinks_) sinks.push_back(sink);
  }
  const std::vector<SessionStats> sessions = Sessions();
  for (const auto& sink : sinks) {
    std::vector<SessionStats> mine;
    for (const SessionStats& s : sessions) {
      if (s.output_dir == sink->directory.string()) mine.push_back(s);
    }
    HM_RETURN_IF_ERROR(SaveSink(*sink, config_.picture, mine));
  }
  return Status::Ok();
}

void MappingServer::StatsLoop() {
  const auto period = milliseconds(static_cast<int>(1000 * config_.stats_interval_s));
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_cv_.wait_for(lock, period, [&] { return stopping_; })) {
    lock.unlock();
    for (const SessionStats& s : Sessions()) {
      if (s.finished) continue;
      HM_LOG_INFO(
          "session {} ({}): input {:.1f} fps, mapping {:.1f} Hz, queue {}, dropped {}, latency "
          "{:.0f} ms",
          s.id, s.client, s.input_fps, s.mapping_hz, s.queue.queued,
          s.queue.discarded + s.queue.replaced, s.mean_latency_ms);
    }
    lock.lock();
  }
}

void MappingServer::Shutdown() {
  std::call_once(shutdown_once_, [this] {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stopping_ = true;
    }
    stop_cv_.notify_all();
    if (native_listener_) native_listener_->Shutdown();
    if (legacy_listener_) legacy_listener_->Shutdown();
    for (std::thread& t : accept_threads_) t.join();
    // Wake connection threads waiting for queue room, then close the connections, whose threads
    // finish and save their sessions.
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& [id, s] : sessions_) s->StopIntake();
    }
    ReapConnections(true);
    if (stats_thread_.joinable()) stats_thread_.join();
    std::vector<std::shared_ptr<Session>> sessions;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& [id, s] : sessions_) sessions.push_back(s);
    }
    for (const auto& s : sessions) s->Finish();
    if (Status st = SaveAll(); !st.ok())
      HM_LOG_ERROR("saving at shutdown failed: {}", st.ToString());
    nlohmann::json j = nlohmann::json::array();
    for (const SessionStats& s : Sessions()) {
      j.push_back(SessionJson(s));
    }
    nlohmann::json stats = {{"sessions", j},
                            {"connections_closed_for_errors", closed_for_errors_.load()}};
    if (Status st =
            WriteJsonFile(std::filesystem::path(config_.output_dir) / "server_stats.json", stats);
        !st.ok()) {
      HM_LOG_ERROR("{}", st.ToString());
    }
    HM_LOG_INFO("server stopped; outputs in {}", config_.output_dir);
  });
}

}  // namespace hybridmap
