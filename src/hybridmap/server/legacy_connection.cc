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
  const milliseconds idle_timeout(config_.legacy_idle_timeout_ms);
  std::array<std::uint8_t, legacy::kCalibrationBytes> calibration_bytes;
  // The calibration comes at once; then frames, each whole within read_timeout_ms of its first
  // byte, with pauses of up to legacy_idle_timeout_ms between them (the original clients send
  // their first frame only once their tracker is ready).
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
  StatusOr<std::shared_ptr<Session>> opened =
      OpenSession(tcp.peer(), "original", *calibration, false);
  if (!opened.ok()) {
    // The original protocol has no error message: the connection closes.
    HM_LOG_WARN("refusing {}: {}", tcp.peer(), opened.status().message());
    return;
  }
  const std::shared_ptr<Session> session = std::move(*opened);
  const auto ack = legacy::EncodeAck();
  Status status = tcp.WriteAll(ack, write_timeout);
  std::array<std::uint8_t, legacy::kFrameHeaderBytes> header_bytes;
  std::vector<std::uint8_t> frame_bytes;
  RateLimiter rejected_log(std::chrono::seconds(2));
  while (status.ok()) {
    // The original protocol has no end of stream: a close between frames ends the session.
    StatusOr<size_t> first = tcp.ReadSome(std::span(header_bytes).first(1), idle_timeout);
    if (!first.ok()) {
      if (first.status().code() != StatusCode::kDataLoss) {
        status = first.status().WithContext(
            fmt::format("silent between frames past legacy_idle_timeout_ms ({} ms)",
                        config_.legacy_idle_timeout_ms));
      }
      break;
    }
    const auto deadline = std::chrono::steady_clock::now() + read_timeout;
    const auto left = [&] {
      return std::max(milliseconds(1),
                      std::chrono::ceil<milliseconds>(deadline - std::chrono::steady_clock::now()));
    };
    const auto whole = [&](const Status& s) {
      if (s.code() != StatusCode::kFailedPrecondition) return s;
      return FailedPreconditionError(
          fmt::format("a frame did not arrive whole within read_timeout_ms ({} ms) of its first "
                      "byte: {}",
                      config_.read_timeout_ms, s.message()));
    };
    status = whole(tcp.ReadExact(std::span(header_bytes).subspan(1), left()));
    if (!status.ok()) break;
    StatusOr<legacy::FrameHeader> header =
        legacy::DecodeFrameHeader(header_bytes, *calibration, config_.legacy_compressed, limits_);
    if (!header.ok()) {
      status = header.status();
      break;
    }
    frame_bytes.resize(header->FrameBytes());
    status = whole(tcp.ReadExact(frame_bytes, left()));
    if (!status.ok()) break;
    StatusOr<WireFrame> wire = legacy::DecodeFrame(frame_bytes, *header, config_.legacy_compressed);
    if (!wire.ok()) {
      status = wire.status();
      break;
    }
    std::string why;
    native::FrameResult result = native::FrameResult::kRejected;
    if (MemoryBudgetSpent(&why)) {
      session->CountRejected();
    } else {
      result = session->Submit(*wire, &why);
    }
    if (result == native::FrameResult::kRejected && rejected_log.Allow())
      HM_LOG_WARN("session {}: frame {} rejected: {}", session->id(), wire->index, why);
    status = tcp.WriteAll(ack, write_timeout);
  }
  if (!status.ok() && !stopping()) LogClientError(*c, status);
  CloseSession(session);
}

}  // namespace hybridmap
