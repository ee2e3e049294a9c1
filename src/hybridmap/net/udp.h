#pragma once
/// Blocking UDP over POSIX sockets (IPv4), with timeouts, for the Tello SDK link and its
/// emulator: commands and replies, the state stream, the video datagrams. Every call returns a
/// Status; nothing throws.

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "hybridmap/core/status.h"

namespace hybridmap::net {

/// An IPv4 address and port.
struct UdpEndpoint {
  std::string address;  // numeric, e.g. "127.0.0.1"
  int port = 0;
  std::string ToString() const { return address + ":" + std::to_string(port); }
  bool operator==(const UdpEndpoint&) const = default;
};

/// One bound socket. Send and Receive may be called from different threads; Close() from any
/// thread makes a blocked Receive return.
class UdpSocket {
 public:
  ~UdpSocket();
  UdpSocket(const UdpSocket&) = delete;
  UdpSocket& operator=(const UdpSocket&) = delete;

  /// Binds address:port ("0.0.0.0" for every interface; port 0 picks a free one).
  static StatusOr<std::unique_ptr<UdpSocket>> Bind(const std::string& address, int port);

  /// The port bound (the one picked when 0 was asked for).
  int port() const { return port_; }
  Status SendTo(std::span<const std::uint8_t> bytes, const UdpEndpoint& to);
  Status SendTo(const std::string& text, const UdpEndpoint& to);

  struct Datagram {
    size_t size = 0;  // bytes written to the buffer (a longer datagram is cut: `truncated`)
    bool truncated = false;
    UdpEndpoint from;
  };
  /// Waits up to `timeout` for a datagram; nothing when none came (or after Close()).
  StatusOr<std::optional<Datagram>> Receive(std::span<std::uint8_t> buffer,
                                            std::chrono::milliseconds timeout);
  /// Wakes a blocked Receive and refuses further traffic.
  void Close();

 private:
  UdpSocket(int fd, int port, int wake_read, int wake_write)
      : fd_(fd), port_(port), wake_read_(wake_read), wake_write_(wake_write) {}
  int fd_;
  int port_;
  int wake_read_, wake_write_;  // a self-pipe that Close() writes to
};

}  // namespace hybridmap::net
