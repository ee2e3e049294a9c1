#pragma once
/// `hybridmap detect-serve`: serves a skeleton detector of this process to other processes over
/// the remote detector conversation (net/detector_protocol.h, docs/protocol.md "Remote
/// detectors"). Each client is served on its own thread, one request at a time; a client that
/// misbehaves (malformed or oversized message, wrong token, stall) gets an Error and is closed,
/// and the others carry on.

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "hybridmap/net/remote_detector.h"
#include "hybridmap/net/tcp.h"
#include "hybridmap/people/skeleton_detector.h"

namespace hybridmap {

struct DetectorServiceConfig {
  std::string listen_address = "127.0.0.1";
  int port = 7870;
  std::string access_token;
  int max_clients = 8;
  /// Mid-message read timeout and the idle timeout between requests (ms).
  int read_timeout_ms = 10000;
  int idle_timeout_ms = 600000;
  int write_timeout_ms = 10000;
  int max_message_mb = 64;
  /// The detector served (any type but "remote").
  people::SkeletonDetectorOptions detector;

  template <typename V>
  void Visit(V& v) {
    v("listen_address", listen_address, "address to listen on (loopback unless told)");
    v("port", port, "port (0 = any free)");
    v("access_token", access_token, "token clients must send in Hello (empty: none)");
    v("max_clients", max_clients, "clients served at once");
    v("read_timeout_ms", read_timeout_ms, "a client stalled mid-message is closed after (ms)");
    v("idle_timeout_ms", idle_timeout_ms, "a client silent between requests is closed after (ms)");
    v("write_timeout_ms", write_timeout_ms, "a client that does not read is closed after (ms)");
    v("max_message_mb", max_message_mb, "largest request accepted (MiB)");
    v("detector", detector, "the skeleton detector served");
  }
  Status Validate() const;
  /// Validate() less the detector's options (for a service given its detector).
  Status ValidateService() const;
};

struct DetectorServiceStats {
  std::uint64_t clients = 0, requests = 0, people = 0, closed_for_errors = 0;
};

class DetectorService {
 public:
  /// Makes the detector of `config` and starts listening.
  static StatusOr<std::unique_ptr<DetectorService>> Start(const DetectorServiceConfig& config);
  /// Serves `detector` (not owned; must outlive the service).
  static StatusOr<std::unique_ptr<DetectorService>> Start(const DetectorServiceConfig& config,
                                                          const people::SkeletonDetector* detector);
  ~DetectorService();
  int port() const { return listener_->port(); }
  DetectorServiceStats Stats() const;
  /// Closes every connection and stops; idempotent.
  void Shutdown();

 private:
  struct Connection;
  explicit DetectorService(const DetectorServiceConfig& config);
  void AcceptLoop();
  void Serve(Connection* c);

  DetectorServiceConfig config_;
  std::unique_ptr<people::SkeletonDetector> owned_detector_;
  const people::SkeletonDetector* detector_ = nullptr;
  std::unique_ptr<net::TcpListener> listener_;
  std::thread accept_thread_;
  mutable std::mutex mutex_;
  std::vector<std::unique_ptr<Connection>> connections_;  // guarded by mutex_
  bool stopping_ = false;                                 // guarded by mutex_
  std::atomic<std::uint64_t> clients_{0}, requests_{0}, people_{0}, closed_for_errors_{0};
};

}  // namespace hybridmap
