#include "hybridmap/net/udp.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace hybridmap::net {

namespace {

std::string ErrnoText() { return std::strerror(errno); }

StatusOr<sockaddr_in> ToSockaddr(const UdpEndpoint& e) {
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  if (e.port < 0 || e.port > 65535)
    return InvalidArgumentError(fmt::format("UDP port {} is outside [0, 65535]", e.port));
  addr.sin_port = htons(static_cast<std::uint16_t>(e.port));
  const std::string host = e.address == "localhost" ? "127.0.0.1" : e.address;
  if (inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1)
    return InvalidArgumentError(fmt::format("'{}' is not a numeric IPv4 address", e.address));
  return addr;
}

}  // namespace

UdpSocket::~UdpSocket() {
  close(fd_);
  close(wake_read_);
  close(wake_write_);
}

StatusOr<std::unique_ptr<UdpSocket>> UdpSocket::Bind(const std::string& address, int port) {
  HM_ASSIGN_OR_RETURN(const sockaddr_in addr, ToSockaddr({address, port}));
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return IoError("socket: " + ErrnoText());
  const int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  // Room for a burst of video datagrams (a key frame is some 25 of them).
  const int buffer = 4 << 20;
  setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &buffer, sizeof(buffer));
  if (bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    const std::string why = ErrnoText();
    close(fd);
    return IoError(fmt::format("cannot bind UDP {}:{}: {}", address, port, why));
  }
  sockaddr_in bound{};
  socklen_t len = sizeof(bound);
  getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &len);
  int pipe_fds[2];
  if (pipe2(pipe_fds, O_CLOEXEC | O_NONBLOCK) != 0) {
    close(fd);
    return IoError("pipe: " + ErrnoText());
  }
  return std::unique_ptr<UdpSocket>(
      new UdpSocket(fd, ntohs(bound.sin_port), pipe_fds[0], pipe_fds[1]));
}

Status UdpSocket::SendTo(std::span<const std::uint8_t> bytes, const UdpEndpoint& to) {
  HM_ASSIGN_OR_RETURN(const sockaddr_in addr, ToSockaddr(to));
  const ssize_t n = sendto(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL,
                           reinterpret_cast<const sockaddr*>(&addr), sizeof(addr));
  if (n < 0) return IoError(fmt::format("UDP send to {}: {}", to.ToString(), ErrnoText()));
  if (static_cast<size_t>(n) != bytes.size())
    return IoError(
        fmt::format("UDP send to {}: {} of {} bytes sent", to.ToString(), n, bytes.size()));
  return Status::Ok();
}

Status UdpSocket::SendTo(const std::string& text, const UdpEndpoint& to) {
  return SendTo(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(text.data()),
                                              text.size()),
                to);
}

StatusOr<std::optional<UdpSocket::Datagram>> UdpSocket::Receive(std::span<std::uint8_t> buffer,
                                                                std::chrono::milliseconds timeout) {
  pollfd p[2] = {{fd_, POLLIN, 0}, {wake_read_, POLLIN, 0}};
  const int rc = poll(p, 2, static_cast<int>(timeout.count()));
  if (rc < 0) {
    if (errno == EINTR) return std::optional<Datagram>();
    return IoError("poll: " + ErrnoText());
  }
  if (rc == 0 || (p[1].revents & POLLIN) || !(p[0].revents & POLLIN))
    return std::optional<Datagram>();
  sockaddr_in from{};
  socklen_t len = sizeof(from);
  const ssize_t n = recvfrom(fd_, buffer.data(), buffer.size(), MSG_TRUNC,
                             reinterpret_cast<sockaddr*>(&from), &len);
  if (n < 0) {
    if (errno == EAGAIN || errno == EINTR) return std::optional<Datagram>();
    return IoError("UDP receive: " + ErrnoText());
  }
  char host[INET_ADDRSTRLEN] = "?";
  inet_ntop(AF_INET, &from.sin_addr, host, sizeof(host));
  Datagram d;
  d.truncated = static_cast<size_t>(n) > buffer.size();
  d.size = d.truncated ? buffer.size() : static_cast<size_t>(n);
  d.from = {host, ntohs(from.sin_port)};
  return std::optional<Datagram>(d);
}

void UdpSocket::Close() {
  const char c = 1;
  (void)!write(wake_write_, &c, 1);
}

}  // namespace hybridmap::net
