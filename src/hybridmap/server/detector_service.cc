#include "hybridmap/server/detector_service.h"

#include <fmt/format.h>

#include <list>

#include "hybridmap/core/log.h"
#include "hybridmap/net/detector_protocol.h"
#include "hybridmap/net/message_channel.h"
#include "hybridmap/net/native_protocol.h"
#include "hybridmap/net/wire_frame.h"

namespace hybridmap {

using std::chrono::milliseconds;
namespace native = net::native;

struct DetectorService::Connection {
  std::unique_ptr<net::MessageChannel> channel;
  net::TcpConnection* tcp = nullptr;  // the channel's, for Shutdown from another thread
  std::thread thread;
  std::atomic<bool> done{false};
};

Status DetectorServiceConfig::Validate() const {
  HM_RETURN_IF_ERROR(ValidateService());
  if (detector.type == "remote")
    return InvalidArgumentError("detector.type: a detector service cannot serve a remote one");
  return detector.Validate().WithContext("detector");
}

Status DetectorServiceConfig::ValidateService() const {
  if (port < 0 || port > 65535)
    return InvalidArgumentError(fmt::format("port must be in [0, 65535], got {}", port));
  if (max_clients < 1) return InvalidArgumentError("max_clients must be at least 1");
  if (read_timeout_ms < 1 || idle_timeout_ms < 1 || write_timeout_ms < 1)
    return InvalidArgumentError("the timeouts must be positive");
  if (max_message_mb < 1 || max_message_mb > 1024)
    return InvalidArgumentError(
        fmt::format("max_message_mb must be in [1, 1024], got {}", max_message_mb));
  return Status::Ok();
}

DetectorService::DetectorService(const DetectorServiceConfig& config) : config_(config) {}

StatusOr<std::unique_ptr<DetectorService>> DetectorService::Start(
    const DetectorServiceConfig& config) {
  HM_RETURN_IF_ERROR(config.Validate());
  HM_ASSIGN_OR_RETURN(std::unique_ptr<people::SkeletonDetector> detector,
                      people::MakeSkeletonDetector(config.detector));
  HM_ASSIGN_OR_RETURN(std::unique_ptr<DetectorService> service, Start(config, detector.get()));
  service->owned_detector_ = std::move(detector);
  return service;
}

StatusOr<std::unique_ptr<DetectorService>> DetectorService::Start(
    const DetectorServiceConfig& config, const people::SkeletonDetector* detector) {
  if (detector == nullptr) return InvalidArgumentError("no detector to serve");
  HM_RETURN_IF_ERROR(config.ValidateService());
  auto service = std::unique_ptr<DetectorService>(new DetectorService(config));
  service->detector_ = detector;
  HM_ASSIGN_OR_RETURN(service->listener_,
                      net::TcpListener::Listen(config.listen_address, config.port));
  if (config.listen_address != "127.0.0.1" && config.listen_address != "::1" &&
      config.access_token.empty()) {
    HM_LOG_WARN(
        "detector service on {} without an access token: anyone who can reach it can use it",
        config.listen_address);
  }
  DetectorService* raw = service.get();
  service->accept_thread_ = std::thread([raw] { raw->AcceptLoop(); });
  return service;
}

DetectorService::~DetectorService() { Shutdown(); }

DetectorServiceStats DetectorService::Stats() const {
  DetectorServiceStats s;
  s.clients = clients_;
  s.requests = requests_;
  s.people = people_;
  s.closed_for_errors = closed_for_errors_;
  return s;
}

void DetectorService::Shutdown() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_ && !accept_thread_.joinable()) return;
    stopping_ = true;
    for (const auto& c : connections_) c->tcp->Shutdown();
  }
  if (listener_) listener_->Shutdown();
  if (accept_thread_.joinable()) accept_thread_.join();
  std::vector<std::unique_ptr<Connection>> all;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    all.swap(connections_);
  }
  for (auto& c : all) {
    c->tcp->Shutdown();
    if (c->thread.joinable()) c->thread.join();
  }
}

void DetectorService::AcceptLoop() {
  for (;;) {
    std::list<std::unique_ptr<Connection>> finished;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stopping_) return;
      for (auto it = connections_.begin(); it != connections_.end();) {
        if ((*it)->done) {
          finished.push_back(std::move(*it));
          it = connections_.erase(it);
        } else {
          ++it;
        }
      }
    }
    for (auto& c : finished) c->thread.join();
    StatusOr<std::unique_ptr<net::TcpConnection>> tcp = listener_->Accept(milliseconds(500));
    if (!tcp.ok()) {
      HM_LOG_WARN("detector service: accept failed: {}", tcp.status().ToString());
      continue;
    }
    if (*tcp == nullptr) continue;
    net::ProtocolLimits limits;
    limits.max_message_bytes = static_cast<std::uint32_t>(config_.max_message_mb) << 20;
    auto c = std::make_unique<Connection>();
    c->channel = std::make_unique<net::MessageChannel>(std::move(*tcp), limits);
    c->tcp = &c->channel->tcp();
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return;
    if (static_cast<int>(connections_.size()) >= config_.max_clients) {
      HM_LOG_WARN("detector service: refusing {}: {} clients already connected (max_clients)",
                  c->tcp->peer(), connections_.size());
      c->channel->SendError(native::ErrorCode::kServerShuttingDown, "too many clients",
                            milliseconds(200));
      continue;
    }
    clients_++;
    Connection* raw = c.get();
    c->thread = std::thread([this, raw] {
      Serve(raw);
      raw->done = true;
    });
    connections_.push_back(std::move(c));
  }
}

void DetectorService::Serve(Connection* c) {
  net::MessageChannel& channel = *c->channel;
  const milliseconds write_timeout(config_.write_timeout_ms);
  const std::string peer = c->tcp->peer();
  auto fail = [&](native::ErrorCode code, const Status& why) {
    closed_for_errors_++;
    HM_LOG_WARN("detector service: closing {}: {}", peer, why.ToString());
    channel.SendError(code, why.message(), write_timeout);
  };
  // The first message must come soon: a connection that says nothing is closed.
  StatusOr<native::Message> first = channel.Receive(milliseconds(config_.read_timeout_ms));
  if (!first.ok()) {
    if (first.status().code() != StatusCode::kDataLoss)
      fail(native::ErrorCode::kMalformed, first.status());
    return;
  }
  if (first->type != native::MessageType::kHello) {
    fail(native::ErrorCode::kProtocolViolation,
         InvalidArgumentError("the first message must be Hello"));
    return;
  }
  StatusOr<native::Hello> hello = native::DecodeHello(first->payload, channel.limits());
  if (!hello.ok()) {
    fail(native::ErrorCode::kMalformed, hello.status().WithContext("hello"));
    return;
  }
  if (hello->access_token != config_.access_token) {
    fail(native::ErrorCode::kUnauthorised,
         InvalidArgumentError(hello->access_token.empty() ? "an access token is required"
                                                          : "wrong access token"));
    return;
  }
  native::HelloAck ack;
  ack.max_in_flight = 1;
  if (!channel.Send(native::MessageType::kHelloAck, native::EncodeHelloAck(ack), write_timeout)
           .ok()) {
    return;
  }
  HM_LOG_INFO("detector service: {} ('{}') connected", peer, hello->client_name);
  for (;;) {
    // Receive waits read_timeout for each piece of a message once it has started, idle_timeout
    // for the first byte of the next.
    StatusOr<native::Message> m = channel.Receive(milliseconds(config_.idle_timeout_ms),
                                                  milliseconds(config_.read_timeout_ms));
    if (!m.ok()) {
      bool stopping;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        stopping = stopping_;
      }
      if (!stopping && m.status().code() != StatusCode::kDataLoss)
        fail(native::ErrorCode::kMalformed, m.status());
      return;
    }
    if (m->type == native::MessageType::kEndOfStream) return;
    if (m->type != native::MessageType::kDetect) {
      fail(native::ErrorCode::kProtocolViolation,
           InvalidArgumentError(
               fmt::format("expected Detect, got message type {}", static_cast<int>(m->type))));
      return;
    }
    StatusOr<native::FramePayload> request = native::DecodeFrame(m->payload, channel.limits());
    if (!request.ok()) {
      fail(native::ErrorCode::kMalformed, request.status().WithContext("detect"));
      return;
    }
    StatusOr<Frame> frame = net::DecodeWireFrame(request->frame, hello->calibration);
    if (!frame.ok()) {
      fail(native::ErrorCode::kMalformed, frame.status().WithContext("detect"));
      return;
    }
    people::DetectorFrame in;
    in.color = &frame->color;
    in.camera = frame->color_camera;
    in.world_from_camera = frame->world_from_camera;
    in.floor_known = hello->gravity_aligned;
    in.frame_index = frame->index, in.timestamp_s = frame->timestamp_s;
    if (frame->depth && frame->depth->width() == frame->color.width() &&
        frame->depth->height() == frame->color.height()) {
      in.depth = &*frame->depth;
    }
    StatusOr<std::vector<people::DetectedPerson>> found = detector_->Detect(in);
    if (!found.ok()) {
      fail(native::ErrorCode::kInternal, found.status().WithContext("detector"));
      return;
    }
    requests_++;
    people_ += found->size();
    net::Detections answer;
    answer.sequence = request->sequence;
    answer.people = std::move(*found);
    if (!channel
             .Send(native::MessageType::kDetections, net::EncodeDetections(answer), write_timeout)
             .ok()) {
      return;
    }
  }
}

}  // namespace hybridmap
