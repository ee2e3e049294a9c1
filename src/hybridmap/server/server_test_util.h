#pragma once
// Helpers of the mapping server's tests (mapping_server_test.cc, server_reliability_test.cc):
// temporary folders, a small server configuration, raw clients and what the server said.

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "hybridmap/io/sequence.h"
#include "hybridmap/net/native_protocol.h"
#include "hybridmap/net/tcp.h"
#include "hybridmap/server/mapping_server.h"

namespace hybridmap::server_testing {

namespace fs = std::filesystem;
namespace native = net::native;
using std::chrono::milliseconds;

inline const std::string kData = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/hololens-000-subset";

inline fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("hybridmap_server_test_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(dir);
  return dir;
}

inline ServeConfig TestConfig(const fs::path& out) {
  ServeConfig c;
  c.native_port = 0;
  c.legacy_port = 0;
  c.output_dir = out.string();
  c.pool_full_strategy = "wait";
  c.read_timeout_ms = 2000;
  c.stats_interval_s = 0.5;
  c.maps.octree.pixel_stride = 2;
  c.picture.width_px = 320;
  c.picture.height_px = 240;
  return c;
}

inline std::unique_ptr<FrameSource> Source() {
  auto s = OpenSequence(kData);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return std::move(*s);
}

inline bool WaitFor(const std::function<bool()>& done, milliseconds limit = milliseconds(20000)) {
  const auto until = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < until) {
    if (done()) return true;
    std::this_thread::sleep_for(milliseconds(20));
  }
  return done();
}

// Raw bytes from a misbehaving client; returns what the server said before closing.
inline std::vector<std::uint8_t> SendRaw(int port, const std::vector<std::uint8_t>& bytes,
                                         bool close_early = false) {
  auto tcp = net::TcpConnection::Connect("127.0.0.1", port, milliseconds(2000));
  EXPECT_TRUE(tcp.ok());
  EXPECT_TRUE((*tcp)->WriteAll(bytes, milliseconds(2000)).ok());
  std::vector<std::uint8_t> reply;
  if (close_early) return reply;
  std::vector<std::uint8_t> buf(4096);
  for (;;) {
    auto n = (*tcp)->ReadSome(buf, milliseconds(5000));
    if (!n.ok()) break;  // closed by the server (or timed out, which fails the caller's checks)
    reply.insert(reply.end(), buf.begin(), buf.begin() + *n);
  }
  return reply;
}

// The Error message in `reply` (code 0 and an empty reason when there is none).
inline native::ErrorMessage ErrorIn(const std::vector<std::uint8_t>& reply) {
  native::MessageFramer framer{net::ProtocolLimits()};
  framer.Feed(reply);
  for (;;) {
    auto m = framer.Next();
    if (!m.ok() || !m->has_value()) return {static_cast<native::ErrorCode>(0), ""};
    if ((*m)->type == native::MessageType::kError)
      return *native::DecodeError((*m)->payload, net::ProtocolLimits());
  }
}

inline std::string ErrorReason(const std::vector<std::uint8_t>& reply) {
  return ErrorIn(reply).reason;
}

inline native::Hello TestHello(const FrameSource& source, const std::string& token) {
  native::Hello hello;
  const Frame f = *source.Read(0);
  hello.client_name = "test";
  hello.access_token = token;
  hello.calibration.color_camera = f.color_camera;
  hello.calibration.depth_camera = f.depth_camera;
  return hello;
}

}  // namespace hybridmap::server_testing
