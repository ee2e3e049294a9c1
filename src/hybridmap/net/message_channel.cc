#include "hybridmap/net/message_channel.h"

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
    HM_ASSIGN_OR_RETURN(
        const size_t n,
        tcp_->ReadSome(buffer_, framer_.buffered() > 0 ? read_timeout : idle_timeout));
    framer_.Feed(std::span(buffer_).first(n));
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
