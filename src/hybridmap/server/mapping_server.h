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
/// mapping worker (server/session.h; with multi-view stereo and people, its pipeline's one
/// people thread) and (with a skeleton detector) one live skeleton worker per session, one
/// statistics thread. They share state only through the pooled
/// queues, the map sinks (mutex) and the session table (mutex).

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

#include "hybridmap/core/config.h"
#include "hybridmap/core/pooled_queue.h"
#include "hybridmap/net/native_protocol.h"
#include "hybridmap/net/tcp.h"
#include "hybridmap/pipeline/frame_pipeline.h"
#include "hybridmap/pipeline/pipeline_options.h"
#include "hybridmap/server/map_outputs.h"
#include "hybridmap/server/session.h"

namespace hybridmap {

/// Everything `hybridmap serve` can be configured with: the server's own keys and the
/// pipeline's (PipelineOptions: the same keys as `run`'s), applied to every session.
struct ServeConfig : PipelineOptions {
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
  /// A message must arrive whole within this of its first byte, however slowly it drips.
  int read_timeout_ms = 10000;
  /// A native client silent between messages for longer than this is disconnected.
  int idle_timeout_ms = 60000;
  /// The same for original-protocol clients: long, since the original clients send their
  /// calibration at once and their first frame only once their tracker is ready, and the
  /// original server waits for them indefinitely.
  int legacy_idle_timeout_ms = 3600000;
  int write_timeout_ms = 10000;
  double stats_interval_s = 5.0;
  /// All sessions fuse into one map set instead of one each.
  bool shared_map = false;
  std::string output_dir = "out/serve";
  int max_clients = 16;
  /// Connections accepted at once from one remote address.
  int max_clients_per_address = 8;
  int max_message_mb = 64;
  /// Live sessions' maps and frames together: beyond it new sessions are refused and frames
  /// rejected (their sessions go on, their maps kept).
  int max_memory_mb = 4096;
  PictureOptions picture;

  template <typename V>
  void Visit(V& v) {
    v("listen_address", listen_address, "address to listen on (loopback by default)");
    v("native_port", native_port, "native protocol port (0 = any free, -1 = off)",
      config::Range{-1, 65535});
    v("legacy_port", legacy_port, "original system's protocol port (0 = any free, -1 = off)",
      config::Range{-1, 65535});
    v("legacy_compressed", legacy_compressed, "original-protocol clients send JPEG/PNG frames");
    v("access_token", access_token, "token native clients must send (empty = none)");
    v("queue_capacity", queue_capacity, "frames queued per session", config::Range{1, 1000});
    v("pool_full_strategy", pool_full_strategy, "replace_random, discard, wait or grow",
      config::OneOf{"replace_random, discard, wait, grow"});
    v("seed", seed, "seed of replace_random");
    v("read_timeout_ms", read_timeout_ms,
      "a message must arrive whole within this of its first byte (ms)", config::Range{10, 3600000});
    v("idle_timeout_ms", idle_timeout_ms,
      "drop a native client silent between messages this long (ms)", config::Range{10, 86400000});
    v("legacy_idle_timeout_ms", legacy_idle_timeout_ms,
      "drop an original-protocol client silent between frames this long (ms)",
      config::Range{10, 86400000});
    v("write_timeout_ms", write_timeout_ms, "drop a client that does not read for this long (ms)",
      config::Range{10, 3600000});
    v("stats_interval_s", stats_interval_s, "period of the statistics log (s)",
      config::Range{0.01, 3600.0});
    v("shared_map", shared_map, "fuse every session into one map set");
    v("output_dir", output_dir, "where sessions' outputs are saved");
    v("max_clients", max_clients, "connections accepted at once", config::Range{1, 4096});
    v("max_clients_per_address", max_clients_per_address,
      "connections accepted at once from one address", config::Range{1, 4096});
    v("max_message_mb", max_message_mb, "largest message accepted (MiB)", config::Range{1, 1024});
    v("max_memory_mb", max_memory_mb,
      "live sessions' maps and frames together (MiB): new sessions refused, frames rejected "
      "beyond it",
      config::Range{16, 1048576});
    PipelineOptions::Visit(v);
    v("picture", picture, "map.png");
  }
  Status Validate() const;
  /// The keys `serve` had before it shared `run`'s, and their names now (a config that uses
  /// one fails with an error naming the new key).
  static const std::vector<config::RenamedKey>& RenamedKeys();
};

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
  /// Saves every live map now (the server goes on; finished sessions were saved as they
  /// ended). A failure is logged, kept for server_stats.json and returned; the other maps are
  /// still saved.
  Status SaveAll();
  /// Every session's figures: the live ones' now, the finished ones' as they ended.
  std::vector<SessionStats> Sessions() const;
  /// The saves that failed ("session-3: ..."), in order; serve exits non-zero when any did.
  std::vector<std::string> SaveFailures() const;
  /// Live sessions' memory (their maps' and frames'), in bytes.
  std::uint64_t LiveMemoryBytes() const;
  /// Live sessions (their threads and maps are freed when they end).
  size_t LiveSessions() const;
  /// Number of connections closed because of a client's fault, with the last reason.
  std::uint64_t closed_for_errors() const { return closed_for_errors_; }

 private:
  explicit MappingServer(const ServeConfig& config);
  struct Connection {
    std::unique_ptr<net::TcpConnection> tcp;
    std::string address;  // the peer's, for max_clients_per_address
    std::thread thread;
    std::atomic<bool> done{false};
  };
  struct NativeState;  // one native connection's (native_connection.cc)
  void AcceptLoop(net::TcpListener* listener, bool legacy);
  void ServeNative(Connection* c);  // native_connection.cc
  // Its handlers, one per message type: false when the connection is to close.
  bool OnMessage(NativeState& st, const net::native::Message& m);
  bool OnHello(NativeState& st, const net::native::Message& m);
  bool OnFrame(NativeState& st, const net::native::Message& m);
  bool OnEndOfStream(NativeState& st);
  bool OnSave(NativeState& st);
  bool OnSubscribe(NativeState& st, const net::native::Message& m);
  bool Refuse(NativeState& st, net::native::ErrorCode code, const Status& why);
  bool Sent(NativeState& st, const Status& status);
  void TellShuttingDown(NativeState& st);
  void ServeLegacy(Connection* c);  // legacy_connection.cc
  /// A new session; FailedPrecondition while shutting down, ResourceExhausted when the memory
  /// budget has no room for it.
  StatusOr<std::shared_ptr<Session>> OpenSession(const std::string& client,
                                                 const std::string& protocol,
                                                 const net::SessionCalibration& calibration,
                                                 bool gravity_aligned);
  /// Fuses what the session queued, saves its sink (unless it received nothing), then frees
  /// the session (and its sink, unless shared_map).
  void CloseSession(const std::shared_ptr<Session>& session);
  /// Whether the live sessions' memory is past max_memory_mb (with the reason for the client).
  bool MemoryBudgetSpent(std::string* why) const;
  std::uint64_t LiveMemoryBytesLocked() const;  // mutex_ held
  bool stopping() const;
  /// Saves a sink with the figures of the sessions that use it, recording a failure.
  Status SaveSinkAndRecord(const std::shared_ptr<MapSink>& sink, const std::string& name);
  void StatsLoop();
  /// Sends the subscribed channels' updates (publisher.cc) (statistics; meshes of maps that changed
  /// since `published`).
  Status Publish(std::uint32_t channels, std::map<std::string, std::uint64_t>* published,
                 const std::function<Status(net::native::MessageType,
                                            const std::vector<std::uint8_t>&)>& send);
  void ReapConnections(bool all);
  void LogClientError(const Connection& c, const Status& status);

  ServeConfig config_;
  PoolFullStrategy strategy_ = PoolFullStrategy::kReplaceRandom;
  net::ProtocolLimits limits_;
  std::unique_ptr<net::TcpListener> native_listener_, legacy_listener_;
  PipelineParts parts_;  // shared by the sessions; each part thread-safe
  std::vector<std::thread> accept_threads_;
  std::thread stats_thread_;

  mutable std::mutex mutex_;
  std::condition_variable stop_cv_;
  bool stopping_ = false;                                       // guarded by mutex_
  std::list<std::unique_ptr<Connection>> connections_;          // guarded by mutex_
  std::map<std::uint64_t, std::shared_ptr<Session>> sessions_;  // guarded by mutex_: live ones
  std::vector<SessionStats> finished_;                          // guarded by mutex_
  std::map<std::string, std::shared_ptr<MapSink>> sinks_;       // guarded by mutex_: live ones
  std::vector<std::string> save_failures_;                      // guarded by mutex_
  std::uint64_t next_session_id_ = 1;                           // guarded by mutex_
  std::atomic<std::uint64_t> closed_for_errors_{0};
  std::atomic<int> skeleton_subscribers_{0};  // connections subscribed to the skeletons
  std::once_flag shutdown_once_;
};

}  // namespace hybridmap
