#include "hybridmap/server/mapping_server.h"

#include <fmt/format.h>
#include <malloc.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "hybridmap/core/config.h"
#include "hybridmap/core/log.h"
#include "hybridmap/core/thread_pool.h"
#include "hybridmap/core/timing.h"
#include "hybridmap/io/json_io.h"
#include "hybridmap/net/remote_detector.h"
#include "hybridmap/server/map_outputs.h"

namespace hybridmap {

namespace native = net::native;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

namespace {

// A finished session's maps are tens of MiB in many small blocks: glibc keeps freed memory in
// its arenas (one per thread that allocated), so without this the process's memory would grow
// with every session served even though nothing is held.
void ReleaseFreedMemory() {
#ifdef __GLIBC__
  malloc_trim(0);
#endif
}

}  // namespace

Status ServeConfig::Validate() const {
  HM_RETURN_IF_ERROR(config::CheckDeclared(*this));
  if (native_port == -1 && legacy_port == -1)
    return InvalidArgumentError("both native_port and legacy_port are off (-1)");
  if (output_dir.empty()) return InvalidArgumentError("output_dir is empty");
  HM_RETURN_IF_ERROR(PipelineOptions::Validate(PipelineSide::kLive));
  return picture.Validate();
}

const std::vector<config::RenamedKey>& ServeConfig::RenamedKeys() {
  static const std::vector<config::RenamedKey> keys = {
      {"mapping_threads", "threads"},
      {"skeleton_detector", "people.detector"},
      {"detection", "people.detection"},
      {"remote_detector", "people.remote"},
      {"tracking", "people.tracking"},
      {"fit_bodies", "people.fit_bodies"},
      {"bodies", "people.bodies"},
      {"bounding_volumes", "people.bounding_volumes"},
      {"masker", "people.masker"},
      {"mask_unseen_s", "people.mask_unseen_s"},
      {"free_space_map_with_live", "people.free_space_map_with_live"},
      {"free_space_map", "people.free_space_map"},
      {"free_space", "people.free_space"},
  };
  return keys;
}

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
  std::shared_ptr<const people::SkeletonDetector> detector;
  if (config.people.detector != "none") {
    people::SkeletonDetectorOptions detection = config.people.detection;
    detection.type = config.people.detector;
    HM_ASSIGN_OR_RETURN(detector, net::MakeSkeletonDetector(detection, config.people.remote));
  }
  HM_ASSIGN_OR_RETURN(server->parts_, MakePipelineParts(config, std::move(detector)));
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
    const std::string address = (*tcp)->address();
    size_t open = 0, from_address = 0;
    for (const auto& c : connections_) {
      open += !c->done;
      from_address += !c->done && c->address == address;
    }
    std::string refusal;
    if (static_cast<int>(open) >= config_.max_clients) {
      refusal = fmt::format("too many clients: {} connected (max_clients = {})", open,
                            config_.max_clients);
    } else if (static_cast<int>(from_address) >= config_.max_clients_per_address) {
      refusal = fmt::format("too many clients from {}: {} connected (max_clients_per_address = {})",
                            address, from_address, config_.max_clients_per_address);
    }
    if (!refusal.empty()) {
      HM_LOG_WARN("refusing {}: {}", (*tcp)->peer(), refusal);
      if (!legacy) {
        const auto e = native::EncodeMessage(
            native::MessageType::kError, native::EncodeError({native::ErrorCode::kBusy, refusal}));
        (void)(*tcp)->WriteAll(e, milliseconds(200));
      }
      continue;
    }
    auto c = std::make_unique<Connection>();
    c->tcp = std::move(*tcp);
    c->address = address;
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

StatusOr<std::shared_ptr<Session>> MappingServer::OpenSession(
    const std::string& client, const std::string& protocol,
    const net::SessionCalibration& calibration, bool gravity_aligned) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (stopping_) return FailedPreconditionError("the server is shutting down");
  // Room for the new session's frames (its maps start empty).
  const std::uint64_t budget = static_cast<std::uint64_t>(config_.max_memory_mb) << 20;
  const std::uint64_t live = LiveMemoryBytesLocked();
  const std::uint64_t frames =
      SessionFrameMemoryBytes(calibration, static_cast<size_t>(config_.queue_capacity));
  if (live + frames > budget) {
    return ResourceExhaustedError(fmt::format(
        "the server's memory budget is spent: {} live sessions hold {} MiB, a new one needs {} "
        "MiB more, max_memory_mb = {}",
        sessions_.size(), live >> 20, (frames + (1 << 20) - 1) >> 20, config_.max_memory_mb));
  }
  const std::uint64_t id = next_session_id_++;
  const std::string sink_name = config_.shared_map ? "shared" : fmt::format("session-{}", id);
  std::shared_ptr<MapSink>& sink = sinks_[sink_name];
  if (sink == nullptr) {
    sink = std::make_shared<MapSink>();
    sink->directory = std::filesystem::path(config_.output_dir) / sink_name;
    sink->pool = std::make_unique<ThreadPool>(config_.threads);
    auto maps = MapSet::Make(config_.maps, sink->pool.get());
    HM_CHECK(maps.ok()) << maps.status().ToString();  // options were validated at start
    sink->maps = std::move(*maps);
    sink->fitter = parts_.fitter.get();
  }
  SessionSetup setup;
  setup.id = id;
  setup.client = client;
  setup.protocol = protocol;
  setup.calibration = calibration;
  setup.pipeline = config_;
  setup.pipeline.people.floor_known = config_.people.floor_known || gravity_aligned;
  setup.parts = parts_;
  setup.live_subscribers = &skeleton_subscribers_;
  setup.queue_capacity = static_cast<size_t>(config_.queue_capacity);
  setup.strategy = strategy_;
  setup.seed = static_cast<std::uint64_t>(config_.seed);
  if (parts_.detector != nullptr) {
    setup.skeletons_path =
        sink->directory /
        (config_.shared_map ? fmt::format("skeletons-session-{}.jsonl", id) : "skeletons.jsonl");
  }
  auto session = std::make_shared<Session>(std::move(setup), sink);
  sessions_[id] = session;
  HM_LOG_INFO(
      "session {} opened for {} ({}), colour {}{}", id, client, protocol,
      calibration.color_camera.ToString(),
      calibration.depth_camera ? ", depth " + calibration.depth_camera->ToString() : ", no depth");
  return session;
}

std::uint64_t MappingServer::LiveMemoryBytesLocked() const {
  std::uint64_t bytes = 0;
  for (const auto& [name, sink] : sinks_) bytes += sink->memory_bytes;
  for (const auto& [id, session] : sessions_) bytes += session->FrameMemoryBytes();
  return bytes;
}

std::uint64_t MappingServer::LiveMemoryBytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return LiveMemoryBytesLocked();
}

size_t MappingServer::LiveSessions() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return sessions_.size();
}

bool MappingServer::MemoryBudgetSpent(std::string* why) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::uint64_t live = LiveMemoryBytesLocked();
  if (live <= static_cast<std::uint64_t>(config_.max_memory_mb) << 20) return false;
  *why = fmt::format(
      "the server's memory budget is spent: {} live sessions hold {} MiB, max_memory_mb = {}",
      sessions_.size(), live >> 20, config_.max_memory_mb);
  return true;
}

bool MappingServer::stopping() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stopping_;
}

Status MappingServer::SaveSinkAndRecord(const std::shared_ptr<MapSink>& sink,
                                        const std::string& name) {
  std::vector<SessionStats> using_sink;
  for (const SessionStats& s : Sessions()) {
    if (s.output_dir == sink->directory.string()) using_sink.push_back(s);
  }
  Status status = SaveSink(*sink, config_.picture, using_sink);
  if (!status.ok()) {
    HM_LOG_ERROR("{}: saving failed, the previous outputs in {} are kept: {}", name,
                 sink->directory.string(), status.ToString());
    std::lock_guard<std::mutex> lock(mutex_);
    save_failures_.push_back(name + ": " + status.ToString());
  }
  return status;
}

void MappingServer::CloseSession(const std::shared_ptr<Session>& session) {
  if (session == nullptr) return;
  session->Finish();
  const std::shared_ptr<MapSink>& sink = session->sink();
  bool sink_used = false;  // by a frame of this session or another
  {
    std::lock_guard<std::mutex> lock(sink->mutex);
    sink_used = sink->fused > 0;
  }
  const SessionStats before = session->Stats();
  std::string outcome;
  if (before.received == 0 && !sink_used) {
    outcome = "nothing saved (no frames)";
  } else {
    const Status saved = SaveSinkAndRecord(sink, sink->directory.filename().string());
    session->MarkSaved(saved);
    outcome = saved.ok() ? "saved in " + before.output_dir
                         : "saving failed, previous outputs kept in " + before.output_dir;
  }
  const SessionStats st = session->Stats();
  {
    // The session ends here: its figures stay, its threads are joined and its maps go with it
    // (a shared map stays for the next session).
    std::lock_guard<std::mutex> lock(mutex_);
    if (sessions_.erase(st.id) > 0) finished_.push_back(st);
    if (!config_.shared_map) {
      for (auto it = sinks_.begin(); it != sinks_.end(); ++it) {
        if (it->second == sink) {
          sinks_.erase(it);
          break;
        }
      }
    }
  }
  ReleaseFreedMemory();
  HM_LOG_INFO("session {} closed: {} frames received, {} fused, {} dropped, {} rejected; {}", st.id,
              st.received, st.fused, st.queue.discarded + st.queue.replaced, st.rejected, outcome);
}

void MappingServer::LogClientError(const Connection& c, const Status& status) {
  closed_for_errors_++;
  HM_LOG_WARN("closing {}: {}", c.tcp->peer(), status.ToString());
}

std::vector<SessionStats> MappingServer::Sessions() const {
  std::vector<std::shared_ptr<Session>> sessions;
  std::vector<SessionStats> out;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    out = finished_;
    for (const auto& [id, s] : sessions_) sessions.push_back(s);
  }
  for (const auto& s : sessions) out.push_back(s->Stats());
  std::sort(out.begin(), out.end(),
            [](const SessionStats& a, const SessionStats& b) { return a.id < b.id; });
  return out;
}

std::vector<std::string> MappingServer::SaveFailures() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return save_failures_;
}

Status MappingServer::SaveAll() {
  std::vector<std::pair<std::string, std::shared_ptr<MapSink>>> sinks;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [name, sink] : sinks_) sinks.emplace_back(name, sink);
  }
  Status first = Status::Ok();
  for (const auto& [name, sink] : sinks) {
    {
      std::lock_guard<std::mutex> lock(sink->mutex);
      if (sink->fused == 0) continue;  // nothing to save yet
    }
    Status s = SaveSinkAndRecord(sink, name);
    if (first.ok() && !s.ok()) first = s;
  }
  return first;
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
    // Wake connection threads waiting for queue room, and end every connection's reading: each
    // thread tells its native client the server is shutting down, then fuses and saves its
    // session. After a grace period for those Errors to go out, the sockets close.
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& [id, s] : sessions_) s->StopIntake();
      for (const auto& c : connections_) c->tcp->ShutdownRead();
    }
    const auto grace = Clock::now() + milliseconds(std::min(config_.write_timeout_ms, 2000));
    for (;;) {
      bool all_done = true;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        for (const auto& c : connections_) all_done = all_done && c->done;
      }
      if (all_done || Clock::now() >= grace) break;
      std::this_thread::sleep_for(milliseconds(10));
    }
    ReapConnections(true);
    if (stats_thread_.joinable()) stats_thread_.join();
    // Sessions no connection closes (none, normally), then the maps still live (a shared one).
    std::vector<std::shared_ptr<Session>> sessions;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (const auto& [id, s] : sessions_) sessions.push_back(s);
    }
    for (const auto& s : sessions) CloseSession(s);
    (void)SaveAll();
    nlohmann::json j = nlohmann::json::array();
    for (const SessionStats& s : Sessions()) {
      j.push_back(SessionStatsJson(s));
    }
    const std::vector<std::string> failures = SaveFailures();
    nlohmann::json stats = {{"sessions", j},
                            {"connections_closed_for_errors", closed_for_errors_.load()},
                            {"save_failures", failures}};
    if (Status st =
            WriteJsonFile(std::filesystem::path(config_.output_dir) / "server_stats.json", stats);
        !st.ok()) {
      HM_LOG_ERROR("{}", st.ToString());
      std::lock_guard<std::mutex> lock(mutex_);
      save_failures_.push_back("server_stats.json: " + st.ToString());
    }
    if (SaveFailures().empty()) {
      HM_LOG_INFO("server stopped; outputs in {}", config_.output_dir);
    } else {
      HM_LOG_ERROR("server stopped; {} saves failed (server_stats.json lists them); outputs in {}",
                   SaveFailures().size(), config_.output_dir);
    }
  });
}

}  // namespace hybridmap
