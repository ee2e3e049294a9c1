// The mapping server under attack and over time: finished sessions freed, the memory budget,
// clients that drip bytes, too many clients from one address, saves on a full disk, the acks'
// reasons and counts, and the Error a shutdown sends.

#include <gtest/gtest.h>

#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>

#include "hybridmap/client/replay.h"
#include "hybridmap/io/file_io.h"
#include "hybridmap/io/io_test_util.h"
#include "hybridmap/net/message_channel.h"
#include "hybridmap/net/wire_frame.h"
#include "hybridmap/server/mapping_server.h"
#include "hybridmap/server/offline_run.h"
#include "hybridmap/server/server_test_util.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;
namespace native = net::native;
using server_testing::ErrorIn;
using server_testing::Source;
using server_testing::TempDir;
using server_testing::TestConfig;
using server_testing::TestHello;
using server_testing::WaitFor;
using std::chrono::milliseconds;

// This process's threads, as the kernel counts them.
int ThreadCount() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("Threads:", 0) == 0) return std::stoi(line.substr(8));
  }
  return -1;
}

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A raw native conversation past its Hello and HelloAck (null, with a failure, when it fails).
std::unique_ptr<net::MessageChannel> OpenSession(const MappingServer& server,
                                                 const FrameSource& source) {
  auto tcp = net::TcpConnection::Connect("127.0.0.1", server.native_port(), milliseconds(2000));
  EXPECT_TRUE(tcp.ok()) << tcp.status().ToString();
  if (!tcp.ok()) return nullptr;
  auto channel = std::make_unique<net::MessageChannel>(std::move(*tcp), net::ProtocolLimits());
  const milliseconds timeout(10000);
  const Status sent = channel->Send(native::MessageType::kHello,
                                    native::EncodeHello(TestHello(source, "")), timeout);
  EXPECT_TRUE(sent.ok()) << sent.ToString();
  StatusOr<native::Message> ack = channel->Receive(timeout);
  EXPECT_TRUE(ack.ok() && ack->type == native::MessageType::kHelloAck);
  if (!sent.ok() || !ack.ok()) return nullptr;
  return channel;
}

StatusOr<ReplayResult> ReplayFrames(int port, const FrameSource& source, int first, int count) {
  ReplayOptions options;
  options.port = port;
  options.first_frame = first;
  options.max_frames = count;
  return Replay(source, options);
}

TEST(ServerReliabilityTest, FinishedSessionsFreeTheirMapsAndThreads) {
  const auto source = Source();
  const fs::path out = TempDir("free");
  ServeConfig config = TestConfig(out);
  config.threads = 2;
  auto server = MappingServer::Start(config);
  ASSERT_TRUE(server.ok());
  const int port = (*server)->native_port();
  ASSERT_TRUE(ReplayFrames(port, *source, 0, 3).ok());
  ASSERT_TRUE(WaitFor([&] { return (*server)->LiveSessions() == 0; }));
  const int threads = ThreadCount();
  for (int i = 1; i <= 6; ++i) {
    auto r = ReplayFrames(port, *source, i, 3);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_EQ(r->server_fused, 3u);
    ASSERT_TRUE(WaitFor([&] { return (*server)->LiveSessions() == 0; }));
    // The session's worker and map threads are gone, and its connection's once reaped (threads
    // a library starts once may go too: never more than after the first session).
    EXPECT_TRUE(WaitFor([&] { return ThreadCount() <= threads; }))
        << "session " << i + 1 << ": " << ThreadCount() << " threads, " << threads << " before";
    EXPECT_EQ((*server)->LiveMemoryBytes(), 0u) << "a finished session's maps were freed";
  }
  const std::vector<SessionStats> sessions = (*server)->Sessions();
  ASSERT_EQ(sessions.size(), 7u) << "finished sessions keep their figures";
  for (const SessionStats& s : sessions) {
    EXPECT_TRUE(s.finished);
    EXPECT_TRUE(s.saved) << s.id;
    EXPECT_EQ(s.fused, 3u);
    EXPECT_TRUE(fs::exists(fs::path(s.output_dir) / "mesh.ply"));
    EXPECT_TRUE(fs::exists(fs::path(s.output_dir) / OutputSet::kManifest));
  }
  (*server)->Shutdown();
  const nlohmann::json stats = nlohmann::json::parse(ReadAll(out / "server_stats.json"));
  EXPECT_EQ(stats["sessions"].size(), 7u);
  EXPECT_TRUE(stats["save_failures"].empty());
  fs::remove_all(out);
}

TEST(ServerReliabilityTest, TheMemoryBudgetRefusesSessionsAndRejectsFramesButKeepsTheMap) {
  const auto source = Source();
  const fs::path out = TempDir("budget");
  ServeConfig config = TestConfig(out);
  config.max_memory_mb = 16;
  config.queue_capacity = 1;
  config.maps.use_octree = false;
  config.maps.tsdf.voxel_size_m = 0.005;  // a map that outgrows the budget within a few frames
  auto server = MappingServer::Start(config);
  ASSERT_TRUE(server.ok());
  const int port = (*server)->native_port();

  // A session whose frames alone would not fit is refused at once, with the reason.
  native::Hello huge = TestHello(*source, "");
  huge.calibration.color_camera.width = 1920;
  huge.calibration.color_camera.height = 1080;
  huge.calibration.depth_camera = huge.calibration.color_camera;
  auto refused = NativeClient::Connect("127.0.0.1", port, huge, milliseconds(5000));
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("max_memory_mb = 16"), std::string::npos)
      << refused.status().ToString();

  // A session that fits streams until its map fills the budget; later frames are rejected, the
  // session goes on and its map is saved.
  auto client =
      NativeClient::Connect("127.0.0.1", port, TestHello(*source, ""), milliseconds(5000));
  ASSERT_TRUE(client.ok()) << client.status().ToString();
  const int frames = static_cast<int>(source->size());
  for (int i = 0; i < frames; ++i)
    ASSERT_TRUE((*client)->Send(*net::EncodeWireFrame(*source->Read(i))).ok());
  auto end = (*client)->Finish();
  ASSERT_TRUE(end.ok()) << end.status().ToString();
  EXPECT_GT(end->frames_fused, 0u);
  EXPECT_GT(end->frames_rejected, 0u) << "the budget was reached";
  EXPECT_EQ(end->frames_received, end->frames_fused + end->frames_rejected);
  EXPECT_EQ((*client)->rejected(), static_cast<int>(end->frames_rejected));
  const SessionStats s = (*server)->Sessions().back();
  EXPECT_TRUE(s.saved);
  EXPECT_TRUE(fs::exists(fs::path(s.output_dir) / "mesh.ply"));
  (*server)->Shutdown();
  fs::remove_all(out);
}

TEST(ServerReliabilityTest, ClientsThatDripBytesAreDroppedAndFreeTheirSlots) {
  const auto source = Source();
  const fs::path out = TempDir("drip");
  ServeConfig config = TestConfig(out);
  config.max_clients = 2;
  config.read_timeout_ms = 500;
  auto server = MappingServer::Start(config);
  ASSERT_TRUE(server.ok());
  const int port = (*server)->native_port();
  const std::vector<std::uint8_t> hello = native::EncodeMessage(
      native::MessageType::kHello, native::EncodeHello(TestHello(*source, "")));
  // Two clients take both slots and send their Hello a byte every 100 ms: each byte comes well
  // within any per-read timeout, the whole message never within read_timeout_ms.
  std::vector<std::thread> drippers;
  std::vector<native::ErrorMessage> told(2);
  std::vector<double> held_s(2, 0);
  for (int d = 0; d < 2; ++d) {
    drippers.emplace_back([&, d] {
      auto tcp = net::TcpConnection::Connect("127.0.0.1", port, milliseconds(2000));
      ASSERT_TRUE(tcp.ok());
      const auto start = std::chrono::steady_clock::now();
      std::vector<std::uint8_t> reply, buf(256);
      for (const std::uint8_t byte : hello) {
        if (!(*tcp)->WriteAll(std::span(&byte, 1), milliseconds(500)).ok()) break;
        auto n = (*tcp)->ReadSome(buf, milliseconds(100));
        if (n.ok()) {
          reply.insert(reply.end(), buf.begin(), buf.begin() + *n);
          continue;
        }
        if (n.status().code() != StatusCode::kFailedPrecondition) break;  // closed
      }
      held_s[d] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      told[d] = ErrorIn(reply);
    });
  }
  for (auto& t : drippers) t.join();
  for (int d = 0; d < 2; ++d) {
    EXPECT_LT(held_s[d], 3.0) << "dripper " << d << " held its slot";
    EXPECT_EQ(told[d].code, native::ErrorCode::kProtocolViolation);
    EXPECT_NE(told[d].reason.find("read_timeout_ms"), std::string::npos) << told[d].reason;
  }
  // Their slots are free again.
  auto r = ReplayFrames(port, *source, 0, 2);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->server_fused, 2u);
  (*server)->Shutdown();
  fs::remove_all(out);
}

TEST(ServerReliabilityTest, ConnectionsFromOneAddressAreLimited) {
  const auto source = Source();
  const fs::path out = TempDir("per_address");
  ServeConfig config = TestConfig(out);
  config.max_clients_per_address = 1;
  auto server = MappingServer::Start(config);
  ASSERT_TRUE(server.ok());
  auto first = NativeClient::Connect("127.0.0.1", (*server)->native_port(), TestHello(*source, ""),
                                     milliseconds(5000));
  ASSERT_TRUE(first.ok());
  const native::ErrorMessage e = ErrorIn(
      server_testing::SendRaw((*server)->native_port(),
                              native::EncodeMessage(native::MessageType::kHello,
                                                    native::EncodeHello(TestHello(*source, "")))));
  EXPECT_EQ(e.code, native::ErrorCode::kBusy);
  EXPECT_NE(e.reason.find("max_clients_per_address = 1"), std::string::npos) << e.reason;
  ASSERT_TRUE((*first)->Finish().ok());
  (*server)->Shutdown();
  fs::remove_all(out);
}

TEST(ServerReliabilityTest, RejectedFramesAreAckedWithTheirReasonAndCountedInTheEndAck) {
  const auto source = Source();
  const fs::path out = TempDir("rejected");
  auto server = MappingServer::Start(TestConfig(out));
  ASSERT_TRUE(server.ok());
  const milliseconds timeout(10000);
  std::unique_ptr<net::MessageChannel> channel_ptr = OpenSession(**server, *source);
  ASSERT_NE(channel_ptr, nullptr);
  net::MessageChannel& channel = *channel_ptr;
  native::FramePayload good{0, *net::EncodeWireFrame(*source->Read(0))};
  native::FramePayload bad{1, good.frame};
  bad.frame.color_bytes.assign(500, 0x42);  // not an image
  for (const native::FramePayload* p : {&good, &bad}) {
    ASSERT_TRUE(channel.Send(native::MessageType::kFrame, native::EncodeFrame(*p), timeout).ok());
  }
  for (int i = 0; i < 2; ++i) {
    auto m = channel.Receive(timeout);
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    auto ack = native::DecodeFrameAck(m->payload);
    ASSERT_TRUE(ack.ok()) << ack.status().ToString();
    if (ack->sequence == 0) {
      EXPECT_EQ(ack->result, native::FrameResult::kQueued);
      EXPECT_TRUE(ack->reason.empty());
    } else {
      EXPECT_EQ(ack->result, native::FrameResult::kRejected);
      EXPECT_NE(ack->reason.find("colour image"), std::string::npos) << ack->reason;
    }
  }
  ASSERT_TRUE(channel.Send(native::MessageType::kEndOfStream, {}, timeout).ok());
  auto m = channel.Receive(timeout);
  ASSERT_TRUE(m.ok());
  auto end = native::DecodeEndAck(m->payload);
  ASSERT_TRUE(end.ok());
  EXPECT_EQ(end->frames_received, 2u);
  EXPECT_EQ(end->frames_fused, 1u);
  EXPECT_EQ(end->frames_rejected, 1u);
  (*server)->Shutdown();
  fs::remove_all(out);
}

TEST(ServerReliabilityTest, ClientsWithoutFramesLeaveNoFolder) {
  const auto source = Source();
  const fs::path out = TempDir("no_folder");
  ServeConfig config = TestConfig(out);
  config.access_token = "t";
  auto server = MappingServer::Start(config);
  ASSERT_TRUE(server.ok());
  // One refused for its token, one that says goodbye without a frame.
  EXPECT_FALSE(NativeClient::Connect("127.0.0.1", (*server)->native_port(),
                                     TestHello(*source, "wrong"), milliseconds(5000))
                   .ok());
  auto empty = NativeClient::Connect("127.0.0.1", (*server)->native_port(), TestHello(*source, "t"),
                                     milliseconds(5000));
  ASSERT_TRUE(empty.ok());
  auto end = (*empty)->Finish();
  ASSERT_TRUE(end.ok());
  EXPECT_EQ(end->frames_received, 0u);
  (*server)->Shutdown();
  for (const fs::directory_entry& e : fs::directory_iterator(out))
    EXPECT_FALSE(e.is_directory()) << e.path() << " was left for a client without frames";
  fs::remove_all(out);
}

TEST(ServerReliabilityTest, NativeClientsAreToldOfAShutdownAndTheirFramesAreSaved) {
  const auto source = Source();
  const fs::path out = TempDir("told");
  auto server = MappingServer::Start(TestConfig(out));
  ASSERT_TRUE(server.ok());
  const milliseconds timeout(10000);
  std::unique_ptr<net::MessageChannel> channel_ptr = OpenSession(**server, *source);
  ASSERT_NE(channel_ptr, nullptr);
  net::MessageChannel& channel = *channel_ptr;
  for (std::uint64_t i = 0; i < 2; ++i) {
    native::FramePayload p{i, *net::EncodeWireFrame(*source->Read(static_cast<int>(i)))};
    ASSERT_TRUE(channel.Send(native::MessageType::kFrame, native::EncodeFrame(p), timeout).ok());
    ASSERT_TRUE(channel.Receive(timeout).ok());
  }
  std::thread stop([&] { (*server)->Shutdown(); });
  auto m = channel.Receive(timeout);
  stop.join();
  ASSERT_FALSE(m.ok()) << "an Error, not another message";
  EXPECT_NE(m.status().message().find("shutting down"), std::string::npos) << m.status().ToString();
  const SessionStats s = (*server)->Sessions().at(0);
  EXPECT_EQ(s.fused, 2u);
  EXPECT_TRUE(s.saved);
  fs::remove_all(out);
}

TEST(ServerReliabilityTest, AFailedSaveKeepsThePreviousSetIsReportedAndTheNextSaveWorks) {
  const auto source = Source();
  const fs::path out = TempDir("full_disk");
  auto server = MappingServer::Start(TestConfig(out));
  ASSERT_TRUE(server.ok());
  auto client = NativeClient::Connect("127.0.0.1", (*server)->native_port(), TestHello(*source, ""),
                                      milliseconds(5000));
  ASSERT_TRUE(client.ok());
  const auto fused = [&](std::uint64_t n) {
    return WaitFor([&] { return (*server)->Sessions().at(0).fused == n; });
  };
  for (int i = 0; i < 3; ++i)
    ASSERT_TRUE((*client)->Send(*net::EncodeWireFrame(*source->Read(i))).ok());
  ASSERT_TRUE(fused(3));
  ASSERT_TRUE((*server)->SaveAll().ok());
  const fs::path dir = (*server)->Sessions().at(0).output_dir;
  std::map<std::string, std::string> before;
  for (const char* f : {"mesh.ply", "mesh.glb", "octree.bt", "octree.ot", "map.png", "metrics.json",
                        OutputSet::kManifest})
    before[f] = ReadAll(dir / f);

  for (int i = 3; i < 8; ++i)
    ASSERT_TRUE((*client)->Send(*net::EncodeWireFrame(*source->Read(i))).ok());
  ASSERT_TRUE(fused(8));
  {
    // The disk fills: no file may grow past 64 KiB (the mesh is larger).
    testing::ScopedFileSizeLimit full(64 << 10);
    const Status failed = (*server)->SaveAll();
    EXPECT_FALSE(failed.ok());
    EXPECT_NE(failed.message().find("File too large"), std::string::npos) << failed.ToString();
  }
  for (const auto& [name, bytes] : before)
    EXPECT_EQ(ReadAll(dir / name), bytes) << name << " changed by a failed save";
  ASSERT_EQ((*server)->SaveFailures().size(), 1u);
  EXPECT_NE((*server)->SaveFailures()[0].find("session-1"), std::string::npos);

  // With room again, the session's end saves all 8 frames.
  auto end = (*client)->Finish();
  ASSERT_TRUE(end.ok());
  EXPECT_NE(ReadAll(dir / "mesh.ply"), before["mesh.ply"]);
  const nlohmann::json metrics = nlohmann::json::parse(ReadAll(dir / "metrics.json"));
  EXPECT_EQ(metrics["frames_fused"], 8);
  (*server)->Shutdown();
  const nlohmann::json stats = nlohmann::json::parse(ReadAll(out / "server_stats.json"));
  ASSERT_EQ(stats["save_failures"].size(), 1u) << "the failure is named at shutdown";
  fs::remove_all(out);
}

// `run` saves the same way: a run that cannot write its maps fails, and leaves the previous
// run's set in the folder whole.
TEST(ServerReliabilityTest, ARunThatCannotSaveFailsAndKeepsThePreviousSet) {
  const auto source = Source();
  const fs::path out = TempDir("run_full_disk");
  RunConfig run;
  run.max_frames = 3;
  run.picture.width_px = 320;
  run.picture.height_px = 240;
  ASSERT_TRUE(RunOffline(*source, run, out).ok());
  const std::string mesh = ReadAll(out / "mesh.ply"),
                    manifest = ReadAll(out / OutputSet::kManifest);
  run.max_frames = 6;
  StatusOr<RunResult> failed = InternalError("not run");
  {
    testing::ScopedFileSizeLimit full(64 << 10);
    failed = RunOffline(*source, run, out);
  }
  ASSERT_FALSE(failed.ok());
  EXPECT_NE(failed.status().message().find("File too large"), std::string::npos)
      << failed.status().ToString();
  EXPECT_EQ(ReadAll(out / "mesh.ply"), mesh);
  EXPECT_EQ(ReadAll(out / OutputSet::kManifest), manifest);
  for (const fs::directory_entry& e : fs::directory_iterator(out))
    EXPECT_FALSE(e.path().filename().string().starts_with(".saving")) << "staging left behind";
  fs::remove_all(out);
}

}  // namespace
}  // namespace hybridmap
