#pragma once
/// `hybridmap serve`: the mapping server of the paper's Fig. 2, made robust. Clients connect in
/// the native protocol or the original system's; each connection is a session with its own
/// calibration, pooled queue and static mapping worker, fusing into its own map set (or one
/// shared map set). A misbehaving client (malformed, truncated or oversized messages, a wrong
/// token, a stall, an abrupt disconnect) gets its connection closed with a logged reason; every
/// other session and every map carries on. Shutdown (and each session's end) saves what was
/// fused: nothing queued is dropped at the end.
///
/// Threads: one accept thread per protocol, one thread per connection (reading, acking), one
/// mapping worker and (with a skeleton detector) one live skeleton worker per session, one
/// statistics thread. They share state only through the pooled
/// queues, the map sinks (mutex) and the session table (mutex).

#include <array>
#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "hybridmap/depth/depth_estimator.h"
#include "hybridmap/depth/postprocess.h"
#include "hybridmap/mapping/free_space.h"
#include "hybridmap/mapping/map_set.h"
#include "hybridmap/net/native_protocol.h"
#include "hybridmap/net/remote_detector.h"
#include "hybridmap/net/tcp.h"
#include "hybridmap/people/body_fitting.h"
#include "hybridmap/people/masker_options.h"
#include "hybridmap/people/people_masker.h"
#include "hybridmap/people/skeleton_detector.h"
#include "hybridmap/people/tracker.h"
#include "hybridmap/server/offline_run.h"
#include "hybridmap/server/pooled_queue.h"

namespace hybridmap {

struct ServeConfig {
  /// Loopback unless told otherwise.
  std::string listen_address = "127.0.0.1";
  /// Ports; 0 picks a free one, -1 turns the protocol off.
  int native_port = net::native::kDefaultPort;
  int legacy_port = 7851;
  /// Whether clients of the original protocol compress frames (they all do).
  bool legacy_compressed = true;
  /// Required from native clients when not empty.
  std::string access_token;
  int queue_capacity = 5;
  /// replace_random (the paper's), discard, wait (lossless back-pressure) or grow.
  std::string pool_full_strategy = "replace_random";
  int seed = 12345;
  /// A client that stops in the middle of a message for longer than this is disconnected.
  int read_timeout_ms = 10000;
  /// A client silent between messages for longer than this is disconnected.
  int idle_timeout_ms = 60000;
  int write_timeout_ms = 10000;
  double stats_interval_s = 5.0;
  /// All sessions fuse into one map set instead of one each.
  bool shared_map = false;
  std::string output_dir = "out/serve";
  /// Thread budget of each map set's fusion.
  int mapping_threads = 2;
  int max_clients = 16;
  int max_message_mb = 64;
  /// Depth of each frame: "auto" (the client's sensor depth when the frame has it, otherwise
  /// multi-view stereo against the session's keyframes) or "sensor" (frames without depth are
  /// counted but not fused).
  std::string depth = "auto";
  DepthEstimatorOptions mvs;
  PostProcessOptions postprocess;
  /// Live skeletons: "none", "movenet", "movenet_blazepose" or "remote" (remote_detector). A
  /// skeleton worker per session takes the newest frame (never the same frame twice), detects,
  /// tracks and writes skeletons.jsonl; subscribers of the skeleton channel get every result.
  std::string skeleton_detector = "none";
  people::SkeletonDetectorOptions detection;
  net::RemoteDetectorOptions remote_detector;
  people::SkeletonTrackerOptions tracking;
  /// The live worker fits a body to every skeleton: "body" in skeletons.jsonl and the Skeletons
  /// channel, and the bodies of the people still seen in map.png; not to a skeleton that fails
  /// bodies.plausibility (the up axis +z where the session's floor is known), counted in
  /// metrics.json's sessions' "bodies_rejected".
  bool fit_bodies = true;
  people::BodyFittingOptions bodies;
  /// "none", or "skeletons": the mapping worker detects the people of the frame it fuses and
  /// removes the bounding volumes of their skeletons from its depth (needs skeleton_detector).
  std::string people_masks = "none";
  /// people_masks = skeletons: the masker (as `run`'s people.masker: bounding_volumes,
  /// body_silhouettes, segmentation or union); its volumes are the section `bounding_volumes`.
  people::PeopleMaskerOptions masker;
  /// people_masks = skeletons: the mapping worker also masks the people it tracked and the
  /// detector lost in the frame, where they are expected, for this long (s; 0 = off), as
  /// `run`'s people.mask_unseen_s.
  double mask_unseen_s = 2.0;
  /// people_masks = skeletons: also mask the depth points lying in the space the session's
  /// octree has seen free (as `run`'s people.free_space; needs maps.use_octree).
  FreeSpaceOptions free_space;
  /// An OctoMap file (.ot) that free_space reads beside the sessions' octrees: a map of the
  /// room made before (`run`'s people.free_space_map). Empty: each session's live octree.
  std::string free_space_map;
  /// The map file's log-odds add to the session's octree's (independent evidence); false: the
  /// map file alone.
  bool free_space_map_with_live = true;
  MapSetOptions maps;
  PictureOptions picture;

  template <typename V>
  void Visit(V& v) {
    v("listen_address", listen_address, "address to listen on (loopback by default)");
    v("native_port", native_port, "native protocol port (0 = any free, -1 = off)");
    v("legacy_port", legacy_port, "original system's protocol port (0 = any free, -1 = off)");
    v("legacy_compressed", legacy_compressed, "original-protocol clients send JPEG/PNG frames");
    v("access_token", access_token, "token native clients must send (empty = none)");
    v("queue_capacity", queue_capacity, "frames queued per session");
    v("pool_full_strategy", pool_full_strategy, "replace_random, discard, wait or grow");
    v("seed", seed, "seed of replace_random");
    v("read_timeout_ms", read_timeout_ms, "drop a client stalled mid-message this long (ms)");
    v("idle_timeout_ms", idle_timeout_ms, "drop a client silent between messages this long (ms)");
    v("write_timeout_ms", write_timeout_ms, "drop a client that does not read for this long (ms)");
    v("stats_interval_s", stats_interval_s, "period of the statistics log (s)");
    v("shared_map", shared_map, "fuse every session into one map set");
    v("output_dir", output_dir, "where sessions' outputs are saved");
    v("mapping_threads", mapping_threads, "fusion thread budget per map set");
    v("max_clients", max_clients, "connections accepted at once");
    v("max_message_mb", max_message_mb, "largest message accepted (MiB)");
    v("depth", depth, "auto (sensor depth, else multi-view stereo) or sensor");
    v("mvs", mvs, "multi-view stereo for frames without depth");
    v("postprocess", postprocess, "post-processing of estimated depth");
    v("skeleton_detector", skeleton_detector,
      "live skeletons: none, movenet, movenet_blazepose or remote");
    v("detection", detection, "skeleton detector options");
    v("remote_detector", remote_detector, "skeleton_detector = remote: the detector service");
    v("tracking", tracking, "skeleton tracker options");
    v("fit_bodies", fit_bodies, "fit bodies to the live skeletons (skeletons.jsonl, map.png)");
    v("bodies", bodies, "body fitting options");
    v("people_masks", people_masks, "depopulate fused depth: none or skeletons");
    v("bounding_volumes", masker.bounding_volumes, "people_masks = skeletons: the volumes");
    people::PeopleMaskerSelection selection{&masker};
    v("masker", selection, "people_masks = skeletons: bounding_volumes, segmentation or union");
    v("mask_unseen_s", mask_unseen_s,
      "people_masks = skeletons: also mask tracked people unseen up to this long (s; 0 = off)");
    v("free_space", free_space, "people_masks = skeletons: also mask what lies in free space");
    v("free_space_map", free_space_map,
      "free_space also reads this octree file (.ot): a map of the room made before");
    v("free_space_map_with_live", free_space_map_with_live,
      "free_space_map's log-odds add to the session's octree's (false: the file alone)");
    v("maps", maps, "static maps");
    v("picture", picture, "map.png");
  }
  Status Validate() const;
};

/// Counts of one session, for logs, EndAck and metrics.
struct SessionStats {
  std::uint64_t id = 0;
  std::string client;
  std::string protocol;
  std::uint64_t received = 0;  // frames decoded off the wire
  std::uint64_t rejected = 0;  // frames whose images could not be decoded
  std::uint64_t fused = 0;
  std::uint64_t without_depth = 0;  // decoded, but no depth to fuse (sensor mode, MVS not ready)
  PooledQueueCounters queue;
  double input_fps = 0;
  double mapping_hz = 0;
  std::uint64_t depopulated_pixels = 0;    // depth pixels removed by people masks
  std::uint64_t free_space_pixels = 0;     // mask pixels added by free_space
  std::uint64_t occupied_veto_pixels = 0;  // mask pixels free_space's veto removed
  std::uint64_t skeleton_frames = 0;       // frames the skeleton worker detected people in
  std::uint64_t skeletons = 0;             // skeletons found, summed over those frames
  std::uint64_t bodies = 0;                // skeletons a body was fitted to (fit_bodies)
  // Skeletons that got no body for being implausible (bodies.plausibility), per
  // people::Implausibility (index 0 stays 0).
  std::array<std::uint64_t, people::kImplausibilityCount> bodies_rejected{};
  double skeleton_hz = 0;
  double mean_latency_ms = 0;  // receipt to fused
  double p95_latency_ms = 0;
  bool finished = false;  // the worker has fused everything queued
  bool saved = false;     // and the outputs were written since
  std::string output_dir;
};

class Session;
struct MapSink;
class MapPeopleMasks;

class MappingServer {
 public:
  /// Binds the listeners and starts serving.
  static StatusOr<std::unique_ptr<MappingServer>> Start(const ServeConfig& config);
  ~MappingServer();
  MappingServer(const MappingServer&) = delete;
  MappingServer& operator=(const MappingServer&) = delete;

  int native_port() const;
  int legacy_port() const;

  /// Stops accepting, closes every connection, lets every session fuse what it queued, saves
  /// every map and writes server_stats.json. Idempotent; thread-safe.
  void Shutdown();
  /// Saves every map now (the server goes on).
  Status SaveAll();
  std::vector<SessionStats> Sessions() const;
  /// Number of connections closed because of a client's fault, with the last reason.
  std::uint64_t closed_for_errors() const { return closed_for_errors_; }

 private:
  explicit MappingServer(const ServeConfig& config);
  struct Connection;
  void AcceptLoop(net::TcpListener* listener, bool legacy);
  void ServeNative(Connection* c);
  void ServeLegacy(Connection* c);
  std::shared_ptr<Session> OpenSession(const std::string& client, const std::string& protocol,
                                       const net::SessionCalibration& calibration,
                                       bool gravity_aligned);
  void CloseSession(const std::shared_ptr<Session>& session);
  void StatsLoop();
  /// Sends the subscribed channels' updates (statistics; meshes of maps that changed since
  /// `published`).
  Status Publish(std::uint32_t channels, std::map<std::string, std::uint64_t>* published,
                 const std::function<Status(net::native::MessageType,
                                            const std::vector<std::uint8_t>&)>& send);
  void ReapConnections(bool all);
  void LogClientError(const Connection& c, const Status& status);

  ServeConfig config_;
  PoolFullStrategy strategy_ = PoolFullStrategy::kReplaceRandom;
  net::ProtocolLimits limits_;
  std::unique_ptr<net::TcpListener> native_listener_, legacy_listener_;
  std::unique_ptr<people::SkeletonDetector> detector_;  // shared by sessions; thread-safe
  std::unique_ptr<people::BodyFitter> fitter_;          // shared; const and thread-safe
  std::unique_ptr<people::PeopleMasker> masker_;        // shared; thread-safe
  std::unique_ptr<MapPeopleMasks> map_masks_;           // shared; thread-safe
  std::vector<std::thread> accept_threads_;
  std::thread stats_thread_;

  mutable std::mutex mutex_;
  std::condition_variable stop_cv_;
  bool stopping_ = false;                                       // guarded by mutex_
  std::list<std::unique_ptr<Connection>> connections_;          // guarded by mutex_
  std::map<std::uint64_t, std::shared_ptr<Session>> sessions_;  // guarded by mutex_
  std::map<std::string, std::shared_ptr<MapSink>> sinks_;       // guarded by mutex_
  std::uint64_t next_session_id_ = 1;                           // guarded by mutex_
  std::atomic<std::uint64_t> closed_for_errors_{0};
  std::once_flag shutdown_once_;
};

}  // namespace hybridmap
