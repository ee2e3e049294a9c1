#include "hybridmap/net/message_channel.h"

#include <fmt/format.h>

#include <optional>
#include <vector>

namespace hybridmap::net {

MessageChannel::MessageChannel(std::unique_ptr<TcpConnection> tcp, const ProtocolLimits& limits)
    : tcp_(std::move(tcp)), limits_(limits), framer_(limits), buffer_(1 << 16) {}

Status MessageChannel::Send(native::MessageType type, std::span<const std::uint8_t> payload,
                            std::chrono::milliseconds timeout) {
  return tcp_->WriteAll(native::EncodeMessage(type, payload), timeout);
}

StatusOr<native::Message> MessageChannel::Receive(std::chrono::milliseconds idle_timeout,
                                                  std::chrono::milliseconds read_timeout) {
  using Clock = std::chrono::steady_clock;
  std::optional<Clock::time_point> deadline;  // once the message's first byte is here
  for (;;) {
    HM_ASSIGN_OR_RETURN(std::optional<native::Message> m, framer_.Next());
    if (m.has_value()) {
      if (m->type == native::MessageType::kError) {
        StatusOr<native::ErrorMessage> e = native::DecodeError(m->payload, limits_);
        return FailedPreconditionError("peer error: " +
                                       (e.ok() ? e->reason : e.status().ToString()));
      }
      return std::move(*m);
    }
    std::chrono::milliseconds wait = idle_timeout;
    if (framer_.buffered() > 0) {
      if (!deadline) deadline = Clock::now() + read_timeout;
      wait = std::chrono::ceil<std::chrono::milliseconds>(*deadline - Clock::now());
    }
    StatusOr<size_t> n = wait.count() > 0 ? tcp_->ReadSome(buffer_, wait)
                                          : StatusOr<size_t>(FailedPreconditionError(""));
    if (!n.ok()) {
      if (framer_.buffered() == 0 || n.status().code() != StatusCode::kFailedPrecondition)
        return n.status();
      return FailedPreconditionError(
          fmt::format("reading from {}: a message did not complete within {} ms of its first "
                      "byte (a stalled or dripping peer)",
                      tcp_->peer(), read_timeout.count()));
    }
    framer_.Feed(std::span(buffer_).first(*n));
  }
}

void MessageChannel::SendError(native::ErrorCode code, const std::string& reason,
                               std::chrono::milliseconds timeout) {
  native::ErrorMessage e;
  e.code = code;
  e.reason = reason;
  (void)Send(native::MessageType::kError, native::EncodeError(e), timeout);
}

}  // namespace hybridmap::net
