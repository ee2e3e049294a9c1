#include "hybridmap/server/mapping_server.h"

#include <fmt/format.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "hybridmap/core/config.h"
#include "hybridmap/core/log.h"
#include "hybridmap/core/thread_pool.h"
#include "hybridmap/core/timing.h"
#include "hybridmap/io/gltf.h"
#include "hybridmap/io/json_io.h"
#include "hybridmap/net/legacy_protocol.h"
#include "hybridmap/net/wire_frame.h"
#include "hybridmap/core/keypoint_set.h"
#include "hybridmap/server/map_outputs.h"
#include "hybridmap/net/remote_detector.h"
#include "hybridmap/server/skeleton_output.h"

namespace hybridmap {

namespace native = net::native;
namespace legacy = net::legacy;
using Clock = std::chrono::steady_clock;
using net::DecodeWireFrame;
using net::WireFrame;
using std::chrono::milliseconds;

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

namespace {

/// A session's figures as JSON (metrics.json, server_stats.json and the Stats channel).
nlohmann::json SessionJson(const SessionStats& s) {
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
  RateLimiter rejected_log(std::chrono::seconds(2));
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
          std::string why;
          const native::FrameResult result = session->Submit(frame->frame, &why);
          if (result == native::FrameResult::kRejected && rejected_log.Allow()) {
            HM_LOG_WARN("session {}: frame {} rejected: {}", session->id(), frame->frame.index,
                        why);
          }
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
          if ((*ch & native::kChannelSkeletons) && parts_.detector == nullptr) {
            HM_LOG_WARN("{} subscribed to skeletons, but people.detector is none", tcp.peer());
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
  RateLimiter rejected_log(std::chrono::seconds(2));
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
    std::string why;
    if (session->Submit(*wire, &why) == native::FrameResult::kRejected && rejected_log.Allow())
      HM_LOG_WARN("session {}: frame {} rejected: {}", session->id(), wire->index, why);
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
