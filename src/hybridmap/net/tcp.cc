#include "hybridmap/net/tcp.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace hybridmap::net {

namespace {

std::string ErrnoText() { return std::strerror(errno); }

std::string PeerName(const sockaddr_storage& addr) {
  char host[NI_MAXHOST] = "?", port[NI_MAXSERV] = "?";
  getnameinfo(reinterpret_cast<const sockaddr*>(&addr), sizeof(addr), host, sizeof(host), port,
              sizeof(port), NI_NUMERICHOST | NI_NUMERICSERV);
  return std::string(host) + ":" + port;
}

}  // namespace

TcpConnection::TcpConnection(int fd, std::string peer) : fd_(fd), peer_(std::move(peer)) {
  const int one = 1;
  setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
}

TcpConnection::~TcpConnection() {
  if (fd_ >= 0) close(fd_);
}

StatusOr<std::unique_ptr<TcpConnection>> TcpConnection::Connect(const std::string& host, int port,
                                                                std::chrono::milliseconds timeout) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* result = nullptr;
  const std::string port_text = std::to_string(port);
  if (const int rc = getaddrinfo(host.c_str(), port_text.c_str(), &hints, &result); rc != 0) {
    return InvalidArgumentError(fmt::format("cannot resolve '{}': {}", host, gai_strerror(rc)));
  }
  std::string last_error = "no address";
  for (addrinfo* ai = result; ai != nullptr; ai = ai->ai_next) {
    const int fd = socket(ai->ai_family, ai->ai_socktype | SOCK_CLOEXEC, ai->ai_protocol);
    if (fd < 0) continue;
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    int rc = connect(fd, ai->ai_addr, ai->ai_addrlen);
    if (rc != 0 && errno == EINPROGRESS) {
      pollfd p{fd, POLLOUT, 0};
      rc = poll(&p, 1, static_cast<int>(timeout.count()));
      int err = 0;
      socklen_t len = sizeof(err);
      if (rc == 1 && getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) == 0 && err == 0) {
        rc = 0;
      } else {
        errno = rc == 0 ? ETIMEDOUT : (err != 0 ? err : errno);
        rc = -1;
      }
    }
    if (rc == 0) {
      freeaddrinfo(result);
      return std::make_unique<TcpConnection>(fd, fmt::format("{}:{}", host, port));
    }
    last_error = ErrnoText();
    close(fd);
  }
  freeaddrinfo(result);
  return IoError(fmt::format("cannot connect to {}:{}: {}", host, port, last_error));
}

Status TcpConnection::Wait(short events, std::chrono::milliseconds timeout, const char* what) {
  pollfd p{fd_, events, 0};
  for (;;) {
    const int rc = poll(&p, 1, static_cast<int>(timeout.count()));
    if (rc > 0) return Status::Ok();
    if (rc == 0) {
      return FailedPreconditionError(
          fmt::format("{} {} timed out after {} ms", what, peer_, timeout.count()));
    }
    if (errno != EINTR) return IoError(fmt::format("{} {}: {}", what, peer_, ErrnoText()));
  }
}

Status TcpConnection::ReadExact(std::span<std::uint8_t> bytes, std::chrono::milliseconds timeout) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point deadline = Clock::now() + timeout;
  size_t done = 0;
  while (done < bytes.size()) {
    const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now());
    StatusOr<size_t> n = left.count() > 0 ? ReadSome(bytes.subspan(done), left)
                                          : StatusOr<size_t>(FailedPreconditionError(""));
    if (!n.ok()) {
      if (n.status().code() != StatusCode::kFailedPrecondition) return n.status();
      return FailedPreconditionError(fmt::format(
          "reading from {}: {} of {} bytes arrived within {} ms (a stalled or dripping peer)",
          peer_, done, bytes.size(), timeout.count()));
    }
    done += *n;
  }
  return Status::Ok();
}

StatusOr<size_t> TcpConnection::ReadSome(std::span<std::uint8_t> bytes,
                                         std::chrono::milliseconds timeout) {
  if (bytes.empty()) return size_t{0};
  for (;;) {
    HM_RETURN_IF_ERROR(Wait(POLLIN, timeout, "reading from"));
    const ssize_t n = recv(fd_, bytes.data(), bytes.size(), MSG_DONTWAIT);
    if (n > 0) return static_cast<size_t>(n);
    if (n == 0) return DataLossError(fmt::format("connection closed by peer {}", peer_));
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
    return IoError(fmt::format("reading from {}: {}", peer_, ErrnoText()));
  }
}

Status TcpConnection::WriteAll(std::span<const std::uint8_t> bytes,
                               std::chrono::milliseconds timeout) {
  size_t done = 0;
  while (done < bytes.size()) {
    HM_RETURN_IF_ERROR(Wait(POLLOUT, timeout, "writing to"));
    const ssize_t n =
        send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      done += static_cast<size_t>(n);
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) continue;
    return IoError(fmt::format("writing to {}: {}", peer_, ErrnoText()));
  }
  return Status::Ok();
}

void TcpConnection::Shutdown() { shutdown(fd_, SHUT_RDWR); }

void TcpConnection::ShutdownRead() { shutdown(fd_, SHUT_RD); }

std::string TcpConnection::address() const {
  const size_t colon = peer_.rfind(':');
  return colon == std::string::npos ? peer_ : peer_.substr(0, colon);
}

TcpListener::TcpListener(int fd, int port, int wake_read, int wake_write)
    : fd_(fd), port_(port), wake_read_(wake_read), wake_write_(wake_write) {}

TcpListener::~TcpListener() {
  close(fd_);
  close(wake_read_);
  close(wake_write_);
}

StatusOr<std::unique_ptr<TcpListener>> TcpListener::Listen(const std::string& address, int port) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICHOST;
  addrinfo* result = nullptr;
  const std::string port_text = std::to_string(port);
  if (const int rc = getaddrinfo(address.c_str(), port_text.c_str(), &hints, &result); rc != 0) {
    return InvalidArgumentError(
        fmt::format("cannot listen on '{}': {}", address, gai_strerror(rc)));
  }
  const int fd = socket(result->ai_family, result->ai_socktype | SOCK_CLOEXEC, result->ai_protocol);
  if (fd < 0) {
    freeaddrinfo(result);
    return IoError("socket: " + ErrnoText());
  }
  const int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  if (bind(fd, result->ai_addr, result->ai_addrlen) != 0 || listen(fd, 16) != 0) {
    const std::string err = ErrnoText();
    freeaddrinfo(result);
    close(fd);
    return IoError(fmt::format("cannot listen on {}:{}: {}", address, port, err));
  }
  freeaddrinfo(result);
  sockaddr_storage bound{};
  socklen_t len = sizeof(bound);
  getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &len);
  const int actual = bound.ss_family == AF_INET6
                         ? ntohs(reinterpret_cast<sockaddr_in6*>(&bound)->sin6_port)
                         : ntohs(reinterpret_cast<sockaddr_in*>(&bound)->sin_port);
  int pipe_fds[2];
  if (pipe2(pipe_fds, O_CLOEXEC | O_NONBLOCK) != 0) {
    close(fd);
    return IoError("pipe: " + ErrnoText());
  }
  return std::unique_ptr<TcpListener>(new TcpListener(fd, actual, pipe_fds[0], pipe_fds[1]));
}

StatusOr<std::unique_ptr<TcpConnection>> TcpListener::Accept(std::chrono::milliseconds timeout) {
  pollfd p[2] = {{fd_, POLLIN, 0}, {wake_read_, POLLIN, 0}};
  const int rc = poll(p, 2, static_cast<int>(timeout.count()));
  if (rc < 0 && errno != EINTR) return IoError("accept: " + ErrnoText());
  if (rc <= 0 || (p[1].revents & POLLIN) || !(p[0].revents & POLLIN))
    return std::unique_ptr<TcpConnection>();
  sockaddr_storage addr{};
  socklen_t len = sizeof(addr);
  const int fd = accept4(fd_, reinterpret_cast<sockaddr*>(&addr), &len, SOCK_CLOEXEC);
  if (fd < 0) {
    if (errno == EAGAIN || errno == EINTR || errno == ECONNABORTED)
      return std::unique_ptr<TcpConnection>();
    return IoError("accept: " + ErrnoText());
  }
  return std::make_unique<TcpConnection>(fd, PeerName(addr));
}

void TcpListener::Shutdown() {
  const char c = 1;
  (void)!write(wake_write_, &c, 1);
}

}  // namespace hybridmap::net
