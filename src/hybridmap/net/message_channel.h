#pragma once
/// A native-protocol connection: framed messages out and in, with timeouts. An Error message from
/// the peer becomes a FailedPrecondition status carrying its reason. Not thread-safe.

#include <chrono>
#include <memory>
#include <span>
#include <vector>

#include "hybridmap/net/native_protocol.h"
#include "hybridmap/net/tcp.h"

namespace hybridmap::net {

class MessageChannel {
 public:
  MessageChannel(std::unique_ptr<TcpConnection> tcp, const ProtocolLimits& limits);

  Status Send(native::MessageType type, std::span<const std::uint8_t> payload,
              std::chrono::milliseconds timeout);
  /// The next message, waiting at most `timeout` for its first byte and as long again for the
  /// rest.
  StatusOr<native::Message> Receive(std::chrono::milliseconds timeout) {
    return Receive(timeout, timeout);
  }
  /// The next message, waiting at most `idle_timeout` for its first byte; the whole message must
  /// arrive within `read_timeout` of its first byte (a peer stalled mid-message, or one that
  /// drips bytes to hold the connection, fails).
  StatusOr<native::Message> Receive(std::chrono::milliseconds idle_timeout,
                                    std::chrono::milliseconds read_timeout);
  /// Sends an Error message (best effort: a failure to send is ignored, the caller closes).
  void SendError(native::ErrorCode code, const std::string& reason,
                 std::chrono::milliseconds timeout);

  TcpConnection& tcp() { return *tcp_; }
  const ProtocolLimits& limits() const { return limits_; }

 private:
  std::unique_ptr<TcpConnection> tcp_;
  ProtocolLimits limits_;
  native::MessageFramer framer_;
  std::vector<std::uint8_t> buffer_;  // for reads, kept between calls
};

}  // namespace hybridmap::net
