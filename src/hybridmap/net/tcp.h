#pragma once
/// Blocking TCP over POSIX sockets, with timeouts, for the server's connection threads and the
/// replay client. Every call returns a Status; nothing throws, SIGPIPE is never raised.
/// Listeners bind to loopback unless told otherwise.

#include <chrono>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "hybridmap/core/status.h"

namespace hybridmap::net {

/// One connected socket. Not thread-safe, except Shutdown(), which may be called from any thread
/// to make blocked reads and writes return.
class TcpConnection {
 public:
  explicit TcpConnection(int fd, std::string peer);
  ~TcpConnection();
  TcpConnection(const TcpConnection&) = delete;
  TcpConnection& operator=(const TcpConnection&) = delete;

  /// Connects to host:port (numeric IPv4/IPv6 address or "localhost").
  static StatusOr<std::unique_ptr<TcpConnection>> Connect(const std::string& host, int port,
                                                          std::chrono::milliseconds timeout);

  /// Reads exactly bytes.size() bytes, all of them within `timeout` (a deadline for the whole
  /// read, however slowly the bytes drip). Fails with DataLoss on end of stream ("connection
  /// closed by peer") and FailedPrecondition when the deadline passes.
  Status ReadExact(std::span<std::uint8_t> bytes, std::chrono::milliseconds timeout);
  /// Reads whatever is available (at least 1 byte), up to bytes.size(); returns the count.
  StatusOr<size_t> ReadSome(std::span<std::uint8_t> bytes, std::chrono::milliseconds timeout);
  Status WriteAll(std::span<const std::uint8_t> bytes, std::chrono::milliseconds timeout);
  /// Wakes blocked calls (they fail) and stops further traffic.
  void Shutdown();
  /// Wakes blocked reads (they see the end of the stream); writes still go out.
  void ShutdownRead();
  /// "address:port" of the other end.
  const std::string& peer() const { return peer_; }
  /// The other end's address without the port.
  std::string address() const;

 private:
  Status Wait(short events, std::chrono::milliseconds timeout, const char* what);
  int fd_;
  std::string peer_;
};

class TcpListener {
 public:
  ~TcpListener();
  /// Listens on address:port ("127.0.0.1" by default; port 0 picks a free port).
  static StatusOr<std::unique_ptr<TcpListener>> Listen(const std::string& address, int port);
  /// Waits up to `timeout` for a client; an empty pointer when none came (or after Shutdown()).
  StatusOr<std::unique_ptr<TcpConnection>> Accept(std::chrono::milliseconds timeout);
  int port() const { return port_; }
  /// Makes Accept return at once from now on.
  void Shutdown();

 private:
  TcpListener(int fd, int port, int wake_read, int wake_write);
  int fd_;
  int port_;
  int wake_read_, wake_write_;  // a self-pipe that Shutdown() writes to
};

}  // namespace hybridmap::net
