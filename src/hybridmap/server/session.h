#pragma once
/// One client's session of `hybridmap serve`: its pooled queue of decoded frames, its mapping
/// worker (a thin loop around the frame pipeline, pipeline/frame_pipeline.h, fusing into the
/// session's map sink) and, with a skeleton detector, its live skeleton worker (the newest
/// frame only, for the Skeletons channel).
///
/// Detection happens once per frame: the live worker and the mapping worker share their
/// detections through a small cache keyed by the frame's place in the stream. skeletons.jsonl
/// holds the mapping pipeline's skeletons, every fused frame's, so that it equals `run`'s;
/// the Skeletons channel the live worker's (its own track ids), as fresh as detection allows.

#include <array>
#include <atomic>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "hybridmap/core/latest_slot.h"
#include "hybridmap/core/pooled_queue.h"
#include "hybridmap/core/timing.h"
#include "hybridmap/mapping/map_set.h"
#include "hybridmap/net/native_protocol.h"
#include "hybridmap/net/wire_frame.h"
#include "hybridmap/pipeline/frame_pipeline.h"
#include "hybridmap/server/map_outputs.h"

namespace hybridmap {

/// Counts of one session, for logs, EndAck and metrics.
struct SessionStats {
  std::uint64_t id = 0;
  std::string client;
  std::string protocol;
  std::uint64_t received = 0;  // frames off the wire
  std::uint64_t rejected = 0;  // frames whose images could not be decoded, or that failed
  std::uint64_t fused = 0;
  std::uint64_t without_depth = 0;  // no depth to fuse (sensor mode, MVS not ready)
  /// Frames not fused, per NotFused reason (index 0 stays 0).
  std::array<std::uint64_t, kNotFusedCount> not_fused{};
  PooledQueueCounters queue;
  double input_fps = 0;
  double mapping_hz = 0;
  std::uint64_t depopulated_pixels = 0;    // depth pixels removed by people masks
  std::uint64_t free_space_pixels = 0;     // mask pixels added by free_space
  std::uint64_t occupied_veto_pixels = 0;  // mask pixels free_space's veto removed
  std::uint64_t skeleton_frames = 0;       // frames the live skeleton worker published
  std::uint64_t skeletons = 0;             // skeletons of skeletons.jsonl, summed over frames
  std::uint64_t bodies = 0;                // of them, those a body was fitted to
  // Skeletons that got no body for being implausible (bodies.plausibility), per
  // people::Implausibility (index 0 stays 0).
  std::array<std::uint64_t, people::kImplausibilityCount> bodies_rejected{};
  std::uint64_t detections_shared = 0;  // frames whose detections one worker took from the other
  double skeleton_hz = 0;
  double mean_latency_ms = 0;  // receipt to fused
  double p95_latency_ms = 0;
  /// Capture to fused, for frames whose time stamps are on the system clock (within 300 s of
  /// now: a live client's capture times, as the drone client sends): across both processes.
  std::size_t capture_latency_frames = 0;
  double median_capture_latency_ms = 0, p95_capture_latency_ms = 0;
  bool finished = false;   // the worker has fused everything queued
  bool saved = false;      // and the outputs were written since
  std::string save_error;  // why the last save failed (empty: it did not)
  std::string output_dir;
};

/// The maps one or more sessions fuse into.
struct MapSink {
  std::filesystem::path directory;
  std::unique_ptr<ThreadPool> pool;
  std::mutex mutex;
  std::unique_ptr<MapSet> maps;  // guarded by mutex
  std::vector<Rigid3d> poses;    // guarded by mutex: of the fused frames
  StageStats stats;
  std::uint64_t fused = 0;  // guarded by mutex
  /// The maps' memory after the last fused frame (MapSet::MemoryBytes), for the server's budget.
  std::atomic<std::uint64_t> memory_bytes{0};
  std::mutex people_mutex;  // apart from `mutex`: the skeleton workers must not wait on fusion
  PeopleHistory people;     // guarded by people_mutex: drawn in map.png
  const people::BodyFitter* fitter = nullptr;  // the server's; null: no bodies
};

/// A session's figures as JSON (metrics.json, server_stats.json and the Stats channel).
nlohmann::json SessionStatsJson(const SessionStats& stats);

/// Writes the sink's maps, map.png (with its people) and metrics.json (its frames, maps,
/// timings and `sessions`' figures) into its directory, as one OutputSet (io/file_io.h): a
/// failed save leaves the previous set whole.
Status SaveSink(MapSink& sink, const PictureOptions& picture,
                const std::vector<SessionStats>& sessions);

/// The memory a session's frames take (an estimate from the calibration): the queue's, the one
/// being processed and the live worker's copy, a colour and a depth image each.
std::uint64_t SessionFrameMemoryBytes(const net::SessionCalibration& calibration,
                                      size_t queue_capacity);

/// What a session is made with (the server's shared, thread-safe parts and settings).
struct SessionSetup {
  std::uint64_t id = 0;
  std::string client, protocol;
  net::SessionCalibration calibration;
  /// The pipeline's options (the server's, with people.floor_known set for a gravity-aligned
  /// client).
  PipelineOptions pipeline;
  PipelineParts parts;
  size_t queue_capacity = 5;
  PoolFullStrategy strategy = PoolFullStrategy::kReplaceRandom;
  std::uint64_t seed = 12345;
  /// skeletons.jsonl's path (empty: none).
  std::filesystem::path skeletons_path;
  /// How many connections listen to the Skeletons channel (null: always someone): the live
  /// worker fits bodies only while one does (its skeletons are for them alone).
  const std::atomic<int>* live_subscribers = nullptr;
};

class Session {
 public:
  Session(SessionSetup setup, std::shared_ptr<MapSink> sink);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  std::uint64_t id() const { return setup_.id; }
  const std::shared_ptr<MapSink>& sink() const { return sink_; }

  /// Decodes the frame's images (once: both workers take the decoded frame) and queues it:
  /// kRejected (with `why`) when they do not decode or do not match the calibration.
  net::native::FrameResult Submit(const net::WireFrame& wire, std::string* why = nullptr);

  /// The newest live skeleton result as JSON (empty before the first).
  std::string LatestSkeletonsJson() const;

  /// The outcome of the last save (ok: saved).
  void MarkSaved(const Status& outcome);
  /// Counts a frame the server refused before decoding it (its memory budget spent).
  void CountRejected() {
    rejected_++;
    received_++;
  }
  /// The memory this session holds besides its maps (SessionFrameMemoryBytes).
  std::uint64_t FrameMemoryBytes() const { return frame_memory_bytes_; }
  /// Refuses further frames (a producer waiting for room is woken and drops its frame).
  void StopIntake() { queue_.Shutdown(); }
  /// No more frames: the worker fuses what is queued, then stops. Idempotent.
  void Finish();
  SessionStats Stats() const;

 private:
  using Clock = std::chrono::steady_clock;
  struct QueuedFrame {
    Frame frame;
    Clock::time_point received;
    std::uint64_t sequence = 0;
  };
  using Detections = std::shared_ptr<const std::vector<people::DetectedPerson>>;

  void WorkerLoop();
  void SkeletonLoop();
  Detections FindDetections(std::uint64_t sequence) const;
  void ShareDetections(std::uint64_t sequence, Detections detections);

  const SessionSetup setup_;
  const std::shared_ptr<MapSink> sink_;
  PooledQueue<QueuedFrame> queue_;
  FramePipeline pipeline_;         // mapping worker only
  std::ofstream skeletons_file_;   // mapping worker only
  bool skeletons_failed_ = false;  // mapping worker only
  mutable std::mutex stats_mutex_;
  PipelineStats pipeline_stats_;  // guarded by stats_mutex_: the pipeline's, after each frame

  // The live worker: the newest frame, its own tracker.
  people::SkeletonTracker live_tracker_;  // skeleton worker only
  /// The newest frame (its sequence number and its own copy) for the live worker.
  LatestSlot<std::pair<std::uint64_t, std::shared_ptr<const Frame>>> latest_frame_;
  mutable std::mutex latest_mutex_;
  std::string latest_skeletons_json_;  // guarded by latest_mutex_

  // Detections of recent frames, by sequence, shared by the two workers.
  mutable std::mutex shared_mutex_;
  std::deque<std::pair<std::uint64_t, Detections>> shared_;  // guarded by shared_mutex_

  std::uint64_t next_sequence_ = 0;  // the connection's thread only
  std::atomic<std::uint64_t> skeleton_frames_{0}, detections_shared_{0};
  const Clock::time_point started_;
  std::atomic<std::uint64_t> received_{0}, rejected_{0};
  std::atomic<bool> saved_{false};
  mutable std::mutex save_mutex_;
  std::string save_error_;  // guarded by save_mutex_
  std::uint64_t frame_memory_bytes_ = 0;
  /// Opens skeletons.jsonl on the first line (a session without frames leaves no folder).
  void WriteSkeletonsLine(const nlohmann::json& line);
  StageStats latency_;
  mutable std::mutex finish_mutex_;
  bool finished_ = false;            // guarded by finish_mutex_
  Clock::time_point finished_at_{};  // guarded by finish_mutex_
  std::thread worker_, skeleton_worker_;
};

}  // namespace hybridmap
