// One original-protocol connection of the mapping server: the original system's byte layout
// (net/legacy_protocol.h), a calibration then frames, each acked.

#include <fmt/format.h>

#include "hybridmap/core/log.h"
#include "hybridmap/net/legacy_protocol.h"
#include "hybridmap/server/mapping_server.h"

namespace hybridmap {

namespace legacy = net::legacy;
namespace native = net::native;
using net::WireFrame;
using std::chrono::milliseconds;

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

}  // namespace hybridmap
