// The mapping server over loopback: end to end against the offline run, both protocols,
// misbehaving clients, several clients at once, and saving at shutdown.

#include "hybridmap/server/mapping_server.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "hybridmap/client/replay.h"
#include "hybridmap/core/config.h"
#include "hybridmap/io/gltf.h"
#include "hybridmap/io/ply.h"
#include "hybridmap/net/wire_frame.h"
#include "hybridmap/people/skeleton_detector.h"
#include "hybridmap/server/offline_run.h"
#include "hybridmap/server/server_test_util.h"
#include "hybridmap/sim/simulator.h"

namespace hybridmap {
namespace {

using server_testing::ErrorIn;
using server_testing::ErrorReason;
using server_testing::SendRaw;
using server_testing::Source;
using server_testing::TempDir;
using server_testing::TestConfig;
using server_testing::TestHello;
using server_testing::WaitFor;
namespace fs = std::filesystem;
namespace native = net::native;
using std::chrono::milliseconds;

/// A 480x360 synthetic populated sequence's options, with the project's body and mocap data.
sim::SimOptions PopulatedSim(int people, int frames, const std::string& trajectory) {
  sim::SimOptions sim;
  sim.people = people;
  sim.frames = frames;
  sim.width = 480;
  sim.height = 360;
  sim.trajectory = trajectory;
  sim.body_model_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/body-model";
  sim.mocap_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/cmu-mocap";
  return sim;
}

// The same mesh as `run`: run_equals_serve_test.cc.

TEST(MappingServerTest, MonocularClientsAreMappedWithMultiViewStereo) {
  const auto source = Source();
  const fs::path out = TempDir("mono");
  auto server = MappingServer::Start(TestConfig(out));
  ASSERT_TRUE(server.ok());
  ReplayOptions options;
  options.port = (*server)->native_port();
  options.send_depth = false;
  options.max_frames = 14;
  auto result = Replay(*source, options);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->server_received, 14u);
  EXPECT_GE(result->server_fused, 8u) << "all but the first frames get an MVS depth";
  const SessionStats s = (*server)->Sessions().at(0);
  EXPECT_EQ(s.received, s.fused + s.without_depth + s.rejected);
  auto mesh = ReadPlyMesh(fs::path(s.output_dir) / "mesh.ply");
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  EXPECT_GT(mesh->triangles.size(), 1000u);
  (*server)->Shutdown();
  fs::remove_all(out);
}

TEST(MappingServerTest, OriginalProtocolClientsStreamUnchanged) {
  const auto source = Source();
  const fs::path out = TempDir("legacy");
  auto server = MappingServer::Start(TestConfig(out));
  ASSERT_TRUE(server.ok());
  ReplayOptions options;
  options.port = (*server)->legacy_port();
  options.protocol = "original";
  options.max_frames = 6;
  auto result = Replay(*source, options);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->frames_queued, 6);
  // The original protocol has no end of stream: the session ends when the client closes.
  ASSERT_TRUE(WaitFor([&] {
    const auto s = (*server)->Sessions();
    return s.size() == 1 && s[0].saved;
  }));
  const SessionStats s = (*server)->Sessions()[0];
  EXPECT_EQ(s.protocol, "original");
  EXPECT_EQ(s.fused, 6u);
  EXPECT_TRUE(fs::exists(fs::path(s.output_dir) / "mesh.ply"));
  (*server)->Shutdown();
  fs::remove_all(out);
}

TEST(MappingServerTest, MisbehavingClientsAreClosedAndOthersCarryOn) {
  const auto source = Source();
  const fs::path out = TempDir("robust");
  ServeConfig config = TestConfig(out);
  config.access_token = "s3cret";
  config.read_timeout_ms = 300;
  config.max_message_mb = 4;
  auto server = MappingServer::Start(config);
  ASSERT_TRUE(server.ok());
  const int port = (*server)->native_port();

  // A good client opens a session and sends two frames, then waits while others misbehave.
  auto good =
      NativeClient::Connect("127.0.0.1", port, TestHello(*source, "s3cret"), milliseconds(5000));
  ASSERT_TRUE(good.ok()) << good.status().ToString();
  for (int i = 0; i < 2; ++i)
    ASSERT_TRUE((*good)->Send(*net::EncodeWireFrame(*source->Read(i))).ok());

  // Garbage instead of a header.
  EXPECT_NE(ErrorReason(SendRaw(port, std::vector<std::uint8_t>(64, 'x'))).find("magic"),
            std::string::npos);
  // Another protocol version: Error code 3, as docs/protocol.md says.
  auto other_version = native::EncodeMessage(native::MessageType::kHello, {});
  other_version[4] = 9;
  const native::ErrorMessage version_error = ErrorIn(SendRaw(port, other_version));
  EXPECT_EQ(version_error.code, native::ErrorCode::kUnsupportedVersion) << version_error.reason;
  EXPECT_NE(version_error.reason.find("version 9"), std::string::npos) << version_error.reason;
  // An oversized announced length.
  auto oversized = native::EncodeMessage(native::MessageType::kHello, {});
  const std::uint32_t huge = 1u << 30;
  std::memcpy(oversized.data() + 8, &huge, 4);
  EXPECT_NE(ErrorReason(SendRaw(port, oversized)).find("limit"), std::string::npos);
  // A wrong and a missing token.
  auto hello = TestHello(*source, "wrong");
  EXPECT_EQ(ErrorReason(SendRaw(port, native::EncodeMessage(native::MessageType::kHello,
                                                            native::EncodeHello(hello)))),
            "wrong access token");
  hello.access_token.clear();
  EXPECT_EQ(ErrorReason(SendRaw(port, native::EncodeMessage(native::MessageType::kHello,
                                                            native::EncodeHello(hello)))),
            "an access token is required");
  // A frame before Hello, and a malformed frame after a good Hello.
  EXPECT_NE(ErrorReason(SendRaw(port, native::EncodeMessage(native::MessageType::kFrame,
                                                            std::vector<std::uint8_t>{1, 2, 3})))
                .find("Hello"),
            std::string::npos);
  hello.access_token = "s3cret";
  auto bad_frame = native::EncodeMessage(native::MessageType::kHello, native::EncodeHello(hello));
  const auto junk =
      native::EncodeMessage(native::MessageType::kFrame, std::vector<std::uint8_t>(40, 7));
  bad_frame.insert(bad_frame.end(), junk.begin(), junk.end());
  EXPECT_NE(ErrorReason(SendRaw(port, bad_frame)).find("frame"), std::string::npos);
  // A stalled client (half a header, then silence) is told and dropped after read_timeout_ms.
  {
    const auto h = native::EncodeMessage(native::MessageType::kHello, native::EncodeHello(hello));
    const native::ErrorMessage e =
        ErrorIn(SendRaw(port, std::vector<std::uint8_t>(h.begin(), h.begin() + 6)));
    EXPECT_EQ(e.code, native::ErrorCode::kProtocolViolation);
    EXPECT_NE(e.reason.find("read_timeout_ms (300 ms)"), std::string::npos) << e.reason;
  }
  // A client that disconnects mid-frame, after a Hello and one whole frame, without end of stream.
  {
    auto vanishing = NativeClient::Connect("127.0.0.1", port, hello, milliseconds(5000));
    ASSERT_TRUE(vanishing.ok());
    ASSERT_TRUE((*vanishing)->Send(*net::EncodeWireFrame(*source->Read(5))).ok());
    ASSERT_TRUE(WaitFor([&] {
      for (const SessionStats& s : (*server)->Sessions()) {
        if (s.client == "test" && s.id != (*good)->session_id() && s.received == 1) return true;
      }
      return false;
    }));
    native::FramePayload p;
    p.frame = *net::EncodeWireFrame(*source->Read(6));
    const auto frame = native::EncodeMessage(native::MessageType::kFrame, native::EncodeFrame(p));
    ASSERT_TRUE((*vanishing)->SendRawForTest(std::span(frame).first(frame.size() / 2)).ok());
  }  // closed here, mid-frame
  ASSERT_TRUE(WaitFor([&] {
    for (const SessionStats& s : (*server)->Sessions()) {
      if (s.saved && s.fused == 1) return true;
    }
    return false;
  })) << "the vanished client's whole frame was still fused and saved";

  // The good session is untouched: it finishes normally.
  for (int i = 2; i < 4; ++i)
    ASSERT_TRUE((*good)->Send(*net::EncodeWireFrame(*source->Read(i))).ok());
  auto end = (*good)->Finish();
  ASSERT_TRUE(end.ok()) << end.status().ToString();
  EXPECT_EQ(end->frames_received, 4u);
  EXPECT_EQ(end->frames_fused, 4u);
  EXPECT_GE((*server)->closed_for_errors(), 8u);
  (*server)->Shutdown();
  fs::remove_all(out);
}

TEST(MappingServerTest, SoakSeveralClientsLoseNothingInWaitModeAndCountEveryDropOtherwise) {
  const auto source = Source();
  for (const std::string strategy : {"wait", "discard", "replace_random"}) {
    SCOPED_TRACE(strategy);
    const fs::path out = TempDir("soak_" + strategy);
    ServeConfig config = TestConfig(out);
    config.pool_full_strategy = strategy;
    config.queue_capacity = strategy == "wait" ? 2 : 1;
    config.maps.use_octree = false;
    config.threads = 1;
    auto server = MappingServer::Start(config);
    ASSERT_TRUE(server.ok());
    std::vector<std::thread> clients;
    std::vector<StatusOr<ReplayResult>> results(3, InternalError("not run"));
    for (int c = 0; c < 3; ++c) {
      clients.emplace_back([&, c] {
        ReplayOptions options;
        options.port = (*server)->native_port();
        options.first_frame = c;
        options.max_frames = 8;
        options.frame_stride = 3;
        options.client_name = "soak-" + std::to_string(c);
        results[c] = Replay(*source, options);
      });
    }
    for (auto& t : clients) t.join();
    for (const auto& r : results) {
      ASSERT_TRUE(r.ok()) << r.status().ToString();
      EXPECT_EQ(r->frames_sent, 8);
      EXPECT_EQ(r->server_received, 8u);
      EXPECT_EQ(static_cast<std::uint64_t>(r->frames_queued),
                8u - static_cast<std::uint64_t>(r->frames_dropped));
      if (strategy == "wait") {
        EXPECT_EQ(r->server_fused, 8u) << "nothing lost in wait mode";
      } else {
        EXPECT_LE(r->server_fused, 8u);
      }
    }
    for (const SessionStats& s : (*server)->Sessions()) {
      EXPECT_EQ(s.received,
                s.fused + s.without_depth + s.queue.discarded + s.queue.replaced + s.rejected)
          << "every frame accounted for";
    }
    (*server)->Shutdown();
    fs::remove_all(out);
  }
}

TEST(MappingServerTest, ShutdownSavesWhatWasFusedWithoutEndOfStream) {
  const auto source = Source();
  const fs::path out = TempDir("shutdown");
  auto server = MappingServer::Start(TestConfig(out));
  ASSERT_TRUE(server.ok());
  auto client = NativeClient::Connect("127.0.0.1", (*server)->native_port(), TestHello(*source, ""),
                                      milliseconds(5000));
  ASSERT_TRUE(client.ok());
  for (int i = 0; i < 3; ++i)
    ASSERT_TRUE((*client)->Send(*net::EncodeWireFrame(*source->Read(i))).ok());
  ASSERT_TRUE(WaitFor([&] {
    const auto s = (*server)->Sessions();
    return s.size() == 1 && s[0].received == 3;
  }));
  (*server)->Shutdown();  // as on SIGINT
  const SessionStats s = (*server)->Sessions()[0];
  EXPECT_EQ(s.fused, 3u);
  auto mesh = ReadPlyMesh(fs::path(s.output_dir) / "mesh.ply");
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  EXPECT_GT(mesh->triangles.size(), 1000u);
  EXPECT_TRUE(fs::exists(out / "server_stats.json"));
  fs::remove_all(out);
}

TEST(MappingServerTest, SubscribersReceiveStatisticsAndMeshUpdates) {
  const auto source = Source();
  const fs::path out = TempDir("subscribe");
  ServeConfig config = TestConfig(out);
  config.stats_interval_s = 0.2;
  config.shared_map = true;
  auto server = MappingServer::Start(config);
  ASSERT_TRUE(server.ok());
  auto viewer =
      net::TcpConnection::Connect("127.0.0.1", (*server)->native_port(), milliseconds(2000));
  ASSERT_TRUE(viewer.ok());
  ASSERT_TRUE((*viewer)
                  ->WriteAll(native::EncodeMessage(native::MessageType::kSubscribe,
                                                   native::EncodeSubscribe(native::kChannelMesh |
                                                                           native::kChannelStats)),
                             milliseconds(1000))
                  .ok());
  // Two clients into the one shared map.
  for (int c = 0; c < 2; ++c) {
    ReplayOptions options;
    options.port = (*server)->native_port();
    options.first_frame = 4 * c;
    options.max_frames = 4;
    auto r = Replay(*source, options);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
  }
  native::MessageFramer framer{net::ProtocolLimits()};
  std::vector<std::uint8_t> buf(1 << 16);
  bool got_stats = false;
  std::optional<native::MapUpdate> last_update;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < until &&
         !(got_stats && last_update && last_update->frames_fused == 8)) {
    auto n = (*viewer)->ReadSome(buf, milliseconds(2000));
    ASSERT_TRUE(n.ok()) << n.status().ToString();
    framer.Feed(std::span(buf).first(*n));
    for (;;) {
      auto m = framer.Next();
      ASSERT_TRUE(m.ok());
      if (!m->has_value()) break;
      if ((*m)->type == native::MessageType::kStats) got_stats = true;
      if ((*m)->type == native::MessageType::kMapUpdate) {
        auto u = native::DecodeMapUpdate((*m)->payload, net::ProtocolLimits());
        ASSERT_TRUE(u.ok());
        last_update = *u;
      }
    }
  }
  EXPECT_TRUE(got_stats);
  ASSERT_TRUE(last_update.has_value());
  EXPECT_EQ(last_update->map_name, "shared");
  EXPECT_EQ(last_update->frames_fused, 8u) << "both sessions fused into the shared map";
  const fs::path glb = out / "update.glb";
  std::FILE* f = std::fopen(glb.c_str(), "wb");
  std::fwrite(last_update->glb.data(), 1, last_update->glb.size(), f);
  std::fclose(f);
  auto mesh = ReadGlb(glb);
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  EXPECT_GT(mesh->triangles.size(), 1000u);
  (*server)->Shutdown();
  fs::remove_all(out);
}

TEST(MappingServerTest, LiveSkeletonsAreDetectedTrackedAndPublished) {
  if (!people::MakeSkeletonDetector(people::SkeletonDetectorOptions()).ok()) {
    GTEST_SKIP() << "no skeleton detector (models not set up)";
  }
  const fs::path out = TempDir("skeletons");
  const sim::SimOptions sim = PopulatedSim(2, 24, "orbit");
  ASSERT_TRUE(sim::WriteSimSequence(sim, out / "seq").ok());
  auto source = OpenSequence(out / "seq");
  ASSERT_TRUE(source.ok());
  ServeConfig config = TestConfig(out / "serve");
  config.people.detector = "movenet";
  config.people_masks = "skeletons";
  config.stats_interval_s = 0.1;
  // The session's octree lends its free space to the masks (people the detector missed).
  config.people.free_space.enabled = true;
  auto server = MappingServer::Start(config);
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  auto viewer =
      net::TcpConnection::Connect("127.0.0.1", (*server)->native_port(), milliseconds(2000));
  ASSERT_TRUE(viewer.ok());
  ASSERT_TRUE(
      (*viewer)
          ->WriteAll(native::EncodeMessage(native::MessageType::kSubscribe,
                                           native::EncodeSubscribe(native::kChannelSkeletons)),
                     milliseconds(1000))
          .ok());
  ReplayOptions options;
  options.port = (*server)->native_port();
  options.rate = "fps";
  options.fps = 15;
  options.gravity_aligned = true;
  auto result = Replay(**source, options);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  // The viewer got skeleton messages while the client streamed.
  native::MessageFramer framer{net::ProtocolLimits()};
  std::vector<std::uint8_t> buf(1 << 16);
  int skeleton_messages = 0, bodies_published = 0;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (bodies_published == 0 && std::chrono::steady_clock::now() < until) {
    auto n = (*viewer)->ReadSome(buf, milliseconds(2000));
    if (!n.ok()) break;
    framer.Feed(std::span(buf).first(*n));
    for (;;) {
      auto m = framer.Next();
      ASSERT_TRUE(m.ok());
      if (!m->has_value()) break;
      if ((*m)->type != native::MessageType::kSkeletons) continue;
      ++skeleton_messages;
      // A client listens: the live worker fits the bodies of the people it publishes.
      auto text = native::DecodeText((*m)->payload, 1u << 26);
      ASSERT_TRUE(text.ok());
      const nlohmann::json j = nlohmann::json::parse(*text);
      for (const auto& p : j["people"]) bodies_published += p.contains("body");
    }
  }
  EXPECT_GT(skeleton_messages, 0);
  EXPECT_GT(bodies_published, 0);
  const SessionStats s = (*server)->Sessions().at(0);
  (*server)->Shutdown();
  EXPECT_GT(s.skeleton_frames, 5u);
  EXPECT_GT(s.skeletons, 0u);
  EXPECT_LE(s.skeleton_frames, s.received) << "never the same frame twice";
  EXPECT_GT(s.depopulated_pixels, 1000u) << "the mapping worker masked the people out";
  EXPECT_GT(s.free_space_pixels, 0u) << "and the free space more of them";
  EXPECT_GT(s.occupied_veto_pixels, 0u) << "and the occupied space took the room off the masks";
  std::printf("free space: %llu mask pixels added, %llu vetoed\n",
              static_cast<unsigned long long>(s.free_space_pixels),
              static_cast<unsigned long long>(s.occupied_veto_pixels));
  std::ifstream file(fs::path(s.output_dir) / "skeletons.jsonl");
  std::string line;
  std::set<int> tracks;
  size_t lines = 0;
  while (std::getline(file, line)) {
    const nlohmann::json j = nlohmann::json::parse(line);
    for (const auto& p : j["people"]) tracks.insert(p["track_id"].get<int>());
    ++lines;
  }
  // skeletons.jsonl holds the mapping pipeline's skeletons: a line for every frame (wait mode).
  EXPECT_EQ(lines, s.received);
  EXPECT_GE(tracks.size(), 1u);
  EXPECT_FALSE(tracks.count(-1));
  std::printf("live skeletons: %llu of %llu frames detected, %llu skeletons, %zu tracks, %.1f Hz\n",
              static_cast<unsigned long long>(s.skeleton_frames),
              static_cast<unsigned long long>(s.received),
              static_cast<unsigned long long>(s.skeletons), tracks.size(), s.skeleton_hz);
  // The saved octree as a map of the room made before (free_space_map): the sessions' masks
  // read it, not their own octree (here there is none).
  const fs::path saved = fs::path(s.output_dir) / "octree.ot";
  ASSERT_TRUE(fs::exists(saved));
  config.output_dir = (out / "serve-with-map").string();
  config.people.free_space_map = saved.string();
  config.maps.use_octree = false;
  auto second = MappingServer::Start(config);
  ASSERT_TRUE(second.ok()) << second.status().ToString();
  options.port = (*second)->native_port();
  ASSERT_TRUE(Replay(**source, options).ok());
  const SessionStats with_map = (*second)->Sessions().at(0);
  (*second)->Shutdown();
  std::printf("free space with the map made before: %llu mask pixels added, %llu vetoed\n",
              static_cast<unsigned long long>(with_map.free_space_pixels),
              static_cast<unsigned long long>(with_map.occupied_veto_pixels));
  EXPECT_GT(with_map.free_space_pixels, 0u);
  EXPECT_GT(with_map.occupied_veto_pixels, 0u);
  config.people.free_space_map = (out / "no-such.ot").string();
  auto missing = MappingServer::Start(config);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("no-such.ot"), std::string::npos);
  fs::remove_all(out);
}

/// Per ground-truth person of a sim sequence seen well (at least 8 visible COCO-17 keypoints)
/// in a frame that `skeletons_jsonl` has: in how many such frames, how many of them had a
/// detection within 0.5 m (mid-hip, horizontally), and the most frames one track id covered.
struct PersonTracking {
  int seen = 0, matched = 0, longest_track = 0;
};
std::map<int, PersonTracking> TrackEveryPerson(const fs::path& truth, const fs::path& skeletons) {
  std::map<int, std::vector<nlohmann::json>> detected;  // frame -> people
  std::ifstream lines(skeletons);
  std::string line;
  while (std::getline(lines, line)) {
    const nlohmann::json j = nlohmann::json::parse(line);
    detected[j["frame"].get<int>()] = j["people"].get<std::vector<nlohmann::json>>();
  }
  std::ifstream in(truth);
  const nlohmann::json gt = nlohmann::json::parse(in);
  std::map<int, PersonTracking> out;
  std::map<int, std::map<int, int>> track_frames;  // person -> track -> frames
  auto mid_hip = [](const nlohmann::json& points) {
    return Eigen::Vector2d((points[11][0].get<double>() + points[12][0].get<double>()) / 2,
                           (points[11][1].get<double>() + points[12][1].get<double>()) / 2);
  };
  for (const auto& f : gt["frames"]) {
    const auto d = detected.find(f["index"].get<int>());
    if (d == detected.end()) continue;
    for (const auto& p : f["people"]) {
      int visible = 0;
      for (const auto& v : p["coco17_visible"]) visible += v.get<bool>();
      if (visible < 8) continue;
      PersonTracking& t = out[p["id"].get<int>()];
      t.seen++;
      const Eigen::Vector2d truth_hip = mid_hip(p["coco17"]);
      double best = 1e9;
      int best_track = -1;
      for (const auto& q : d->second) {
        const double e = (mid_hip(q["keypoints"]) - truth_hip).norm();
        if (e < best) {
          best = e;
          best_track = q["track_id"].get<int>();
        }
      }
      if (best < 0.5) {
        t.matched++;
        int& n = track_frames[p["id"].get<int>()][best_track];
        t.longest_track = std::max(t.longest_track, ++n);
      }
    }
  }
  return out;
}

// The end-to-end check: a populated synthetic sequence served in wait mode (lossless
// colour on the wire) gives the offline run's mesh, people masked out by the same detector, and
// a track for every person in view, live as offline.
TEST(MappingServerTest, PopulatedSequenceServedMatchesTheOfflineRunWithATrackPerPerson) {
  if (!people::MakeSkeletonDetector(people::SkeletonDetectorOptions()).ok()) {
    GTEST_SKIP() << "no skeleton detector (models not set up)";
  }
  const fs::path out = TempDir("populated");
  sim::SimOptions sim = PopulatedSim(3, 60, "handheld");
  sim.seed = 1;
  sim.fps = 10;
  ASSERT_TRUE(sim::WriteSimSequence(sim, out / "seq").ok());
  auto source = OpenSequence(out / "seq");
  ASSERT_TRUE(source.ok());

  RunConfig run;
  run.people.detector = "movenet";
  run.people.floor_known = true;
  run.people_masks = "skeletons";
  // A learned masker and the depth inside the volumes, in both: the mapping worker lends the
  // masker the session's depth and floor as `run` does, or the meshes would differ.
  run.people.masker.type = "union";
  run.people.masker.union_of = "segmentation,depth_volumes";
  run.maps.use_octree = false;
  run.picture.width_px = 320;
  run.picture.height_px = 240;
  const auto offline = RunOffline(**source, run, out / "offline");
  ASSERT_TRUE(offline.ok()) << offline.status().ToString();

  ServeConfig config = TestConfig(out / "serve");
  config.people.detector = "movenet";
  config.people_masks = "skeletons";
  config.people.masker.type = "union";
  config.people.masker.union_of = "segmentation,depth_volumes";
  config.maps.use_octree = false;
  auto server = MappingServer::Start(config);
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  ReplayOptions options;
  options.port = (*server)->native_port();
  options.gravity_aligned = true;
  options.jpeg_quality = 0;  // raw colour: the detector sees exactly the offline run's pixels
  auto result = Replay(**source, options);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->server_fused, 60u);
  const SessionStats stats = (*server)->Sessions().at(0);
  (*server)->Shutdown();
  EXPECT_GT(stats.depopulated_pixels, 10000u);
  // Every published skeleton got a body, or was counted rejected (or, rarely, failed to fit).
  std::uint64_t rejected = 0;
  for (std::uint64_t r : stats.bodies_rejected) rejected += r;
  EXPECT_EQ(stats.bodies_rejected[0], 0u) << "index 0 is 'plausible'";
  EXPECT_GT(stats.skeletons, 0u);
  EXPECT_LE(stats.bodies + rejected, stats.skeletons);
  EXPECT_GE(stats.bodies + rejected, stats.skeletons * 95 / 100);

  const fs::path session_dir = out / "serve" / ("session-" + std::to_string(result->session_id));
  {
    std::ifstream file(session_dir / "metrics.json");
    ASSERT_TRUE(file) << "no metrics.json in " << session_dir;
    const nlohmann::json metrics = nlohmann::json::parse(file);
    ASSERT_EQ(metrics["sessions"].size(), 1u);
    EXPECT_EQ(metrics["sessions"][0]["bodies_rejected"]["total"].get<std::uint64_t>(), rejected);
    EXPECT_EQ(metrics["sessions"][0]["bodies"].get<std::uint64_t>(), stats.bodies);
  }
  auto a = ReadPlyMesh(out / "offline" / "mesh.ply");
  auto b = ReadPlyMesh(session_dir / "mesh.ply");
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->vertices.size(), b->vertices.size());
  ASSERT_EQ(a->triangles.size(), b->triangles.size());
  double max_error = 0;
  for (size_t i = 0; i < a->vertices.size(); ++i)
    max_error = std::max(max_error, double((a->vertices[i] - b->vertices[i]).norm()));
  EXPECT_LT(max_error, 1e-5);

  for (const auto& [where, file] : {std::pair{"offline", out / "offline" / "skeletons.jsonl"},
                                    std::pair{"served", session_dir / "skeletons.jsonl"}}) {
    const std::map<int, PersonTracking> tracking =
        TrackEveryPerson(out / "seq" / "skeletons.json", file);
    EXPECT_EQ(tracking.size(), 3u) << where << ": every person is in view at some point";
    for (const auto& [person, t] : tracking) {
      std::printf("%s: person %d seen in %d frames, detected in %d, longest track %d frames\n",
                  where, person, t.seen, t.matched, t.longest_track);
      EXPECT_GE(t.matched, 0.7 * t.seen) << where << ": person " << person;
      EXPECT_GE(t.longest_track, 0.6 * t.seen)
          << where << ": person " << person << " keeps a track";
    }
  }
  fs::remove_all(out);
}

TEST(MappingServerTest, ConfigIsValidated) {
  ServeConfig c;
  c.pool_full_strategy = "drop";
  EXPECT_NE(c.Validate().message().find("pool_full_strategy"), std::string::npos);
  c = ServeConfig();
  c.native_port = c.legacy_port = -1;
  EXPECT_FALSE(c.Validate().ok());
  c = ServeConfig();
  c.queue_capacity = 0;
  EXPECT_FALSE(c.Validate().ok());
  c = ServeConfig();
  c.people.masker.type = "mask_rcnn";
  EXPECT_NE(c.Validate().message().find("masker"), std::string::npos) << c.Validate().ToString();
  c = ServeConfig();
  c.people.mask_unseen_s = -1;
  EXPECT_NE(c.Validate().message().find("mask_unseen_s"), std::string::npos);
  c = ServeConfig();
  c.people.detector = "movenet";
  c.people_masks = "skeletons";
  c.people.free_space.enabled = true;
  c.maps.use_octree = false;
  EXPECT_NE(c.Validate().message().find("maps.use_octree"), std::string::npos);
  c.people.free_space_map = "room.ot";
  EXPECT_TRUE(c.Validate().ok()) << "a map file stands in for the octree";
  c.people.free_space_map.clear();
  c.maps.use_octree = true;
  c.people.free_space.grow_m = -1;
  EXPECT_NE(c.Validate().message().find("free_space.grow_m"), std::string::npos);
  c = ServeConfig();
  c.people.free_space_map = "room.ot";
  EXPECT_NE(c.Validate().message().find("free_space.enabled"), std::string::npos);
  // The masker is configured like run's: the same keys.
  c = ServeConfig();
  ASSERT_TRUE(config::ApplyOverride("people.masker.type=union", &c).ok());
  ASSERT_TRUE(config::ApplyOverride("people.bounding_volumes.torso_radius_m=0.3", &c).ok());
  EXPECT_EQ(c.people.masker.type, "union");
  EXPECT_DOUBLE_EQ(c.people.masker.bounding_volumes.torso_radius_m, 0.3);
  EXPECT_TRUE(c.Validate().ok()) << c.Validate().ToString();
  // serve's keys from before it shared run's: the error names the new key.
  Status renamed = config::ApplyOverride("skeleton_detector=movenet", &c);
  EXPECT_NE(renamed.message().find("is now 'people.detector'"), std::string::npos)
      << renamed.ToString();
  renamed = config::ApplyOverride("masker.type=union", &c);
  EXPECT_NE(renamed.message().find("is now 'people.masker.type'"), std::string::npos)
      << renamed.ToString();
  renamed = config::FromYaml(YAML::Load("mapping_threads: 1\nfree_space: {enabled: true}"), &c,
                             "serve.yaml");
  EXPECT_NE(renamed.message().find("serve.yaml"), std::string::npos) << renamed.ToString();
  EXPECT_NE(renamed.message().find("is now 'threads'"), std::string::npos) << renamed.ToString();
  // What needs the whole sequence is refused by name.
  c = ServeConfig();
  c.people_masks = "sequence";
  EXPECT_NE(c.Validate().message().find("people_masks = sequence is for `hybridmap run` only"),
            std::string::npos)
      << c.Validate().ToString();
  c = ServeConfig();
  c.people.detector = "ground_truth";
  EXPECT_NE(c.Validate().message().find("run` only"), std::string::npos);
  c = ServeConfig();
  c.people.write_masks = true;
  EXPECT_NE(c.Validate().message().find("people.write_masks"), std::string::npos);
}

}  // namespace
}  // namespace hybridmap
