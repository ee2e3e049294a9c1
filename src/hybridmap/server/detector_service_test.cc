// The remote detector conversation end to end on loopback: DetectorService (hybridmap
// detect-serve) serving a detector, RemoteSkeletonDetector asking it.

#include "hybridmap/server/detector_service.h"

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "hybridmap/core/keypoint_set.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/net/native_protocol.h"
#include "hybridmap/net/remote_detector.h"
#include "hybridmap/net/tcp.h"

namespace hybridmap {
namespace {

using std::chrono::milliseconds;

/// Two people: one with a world skeleton, one 2D only (which the client places by depth). It
/// checks what it was sent: the image size and that depth arrived.
class FakeDetector final : public people::SkeletonDetector {
 public:
  StatusOr<std::vector<people::DetectedPerson>> Detect(
      const people::DetectorFrame& frame) const override {
    calls++;
    saw_depth = frame.depth != nullptr;
    saw_floor = frame.floor_known;
    saw_width = frame.color->width();
    saw_x = frame.world_from_camera.translation().x();
    std::vector<people::DetectedPerson> out(2);
    for (int i = 0; i < 2; ++i) {
      people::Skeleton2d& s = out[i].image;
      for (int k = 0; k < 17; ++k) {
        s.points_px.emplace_back(20 + i * 20 + (k % 3), 10 + k);
        s.scores.push_back(0.9f);
      }
      s.box_px = {static_cast<double>(18 + 20 * i), 8, static_cast<double>(26 + 20 * i), 30};
      s.score = 0.8f - 0.1f * i;
    }
    people::Skeleton w;
    for (int k = 0; k < 17; ++k) {
      w.points_world.emplace_back(1, 2, 0.1 * k);
      w.scores.push_back(0.9f);
    }
    out[0].world = w;
    return out;
  }
  people::KeypointSetId keypoint_set() const override { return people::KeypointSetId::kCoco17; }
  mutable std::atomic<int> calls{0};
  mutable std::atomic<bool> saw_depth{false}, saw_floor{false};
  mutable std::atomic<int> saw_width{0};
  mutable std::atomic<double> saw_x{0};
};

struct TestFrame {
  ColorImage color{64, 48, Rgb8{90, 120, 150}};
  DepthImage depth{64, 48, 2.0f};
  people::DetectorFrame frame;
  TestFrame() {
    frame.color = &color;
    frame.depth = &depth;
    frame.camera = {64, 48, 50.0, 50.0, 31.5, 23.5};
    frame.world_from_camera = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.5, 0, 0));
    frame.floor_known = true;
  }
};

DetectorServiceConfig Config() {
  DetectorServiceConfig c;
  c.port = 0;
  c.read_timeout_ms = 500;
  return c;
}

net::RemoteDetectorOptions Remote(int port) {
  net::RemoteDetectorOptions o;
  o.port = port;
  o.timeout_ms = 3000;
  return o;
}

TEST(DetectorServiceTest, RemoteDetectorGetsThePeopleAndPlaces2dOnes) {
  FakeDetector fake;
  auto service = DetectorService::Start(Config(), &fake);
  ASSERT_TRUE(service.ok()) << service.status().ToString();
  net::RemoteSkeletonDetector remote(Remote((*service)->port()));
  TestFrame t;
  for (int round = 0; round < 3; ++round) {
    auto people = remote.Detect(t.frame);
    ASSERT_TRUE(people.ok()) << people.status().ToString();
    ASSERT_EQ(people->size(), 2u);
    const people::DetectedPerson& a = (*people)[0];
    EXPECT_NEAR(a.image.points_px[4].x(), 21, 1e-9);
    EXPECT_NEAR(a.image.points_px[4].y(), 14, 1e-9);
    EXPECT_NEAR(a.image.score, 0.8f, 1e-6);
    ASSERT_TRUE(a.world.has_value());
    EXPECT_NEAR(a.world->points_world[16].z(), 1.6, 1e-9);
    // The second came without world keypoints: placed here at the depth image's 2 m.
    const people::DetectedPerson& b = (*people)[1];
    ASSERT_TRUE(b.world.has_value());
    const Eigen::Vector3d camera =
        t.frame.world_from_camera.Inverse() * b.world->points_world[people::coco17::kLeftHip];
    EXPECT_GT(camera.z(), 2.0);
    EXPECT_LT(camera.z(), 2.5);
  }
  EXPECT_EQ(fake.calls, 3);
  EXPECT_TRUE(fake.saw_depth);
  EXPECT_TRUE(fake.saw_floor);
  EXPECT_EQ(fake.saw_width, 64);
  EXPECT_NEAR(fake.saw_x, 0.5, 1e-9);
  // A new camera means a new Hello on a new connection.
  ColorImage larger(80, 60, Rgb8{1, 2, 3});
  t.frame.color = &larger;
  t.frame.camera = {80, 60, 60.0, 60.0, 39.5, 29.5};
  t.frame.depth = nullptr;
  auto people = remote.Detect(t.frame);
  ASSERT_TRUE(people.ok()) << people.status().ToString();
  EXPECT_EQ(fake.saw_width, 80);
  EXPECT_FALSE(fake.saw_depth);
  const DetectorServiceStats s = (*service)->Stats();
  EXPECT_EQ(s.requests, 4u);
  EXPECT_EQ(s.clients, 2u);
  EXPECT_EQ(s.closed_for_errors, 0u);
}

TEST(DetectorServiceTest, MisbehavingClientsAreClosedAndOthersCarryOn) {
  FakeDetector fake;
  DetectorServiceConfig config = Config();
  config.access_token = "secret";
  auto service = DetectorService::Start(config, &fake);
  ASSERT_TRUE(service.ok());
  const int port = (*service)->port();
  TestFrame t;
  // A wrong token: the client's error carries the service's reason.
  net::RemoteDetectorOptions wrong = Remote(port);
  wrong.access_token = "guess";
  auto refused = net::RemoteSkeletonDetector(wrong).Detect(t.frame);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("wrong access token"), std::string::npos)
      << refused.status().ToString();
  // Garbage, a truncated message that then stalls, and an oversized announcement.
  for (int kind = 0; kind < 3; ++kind) {
    auto tcp = net::TcpConnection::Connect("127.0.0.1", port, milliseconds(1000));
    ASSERT_TRUE(tcp.ok());
    std::vector<std::uint8_t> bytes;
    if (kind == 0) bytes = {'G', 'E', 'T', ' ', '/', ' ', 'H', 'T', 'T', 'P', '/', '1'};
    if (kind == 1) {
      bytes = net::native::EncodeMessage(net::native::MessageType::kHello,
                                         std::vector<std::uint8_t>(100, 0));
      bytes.resize(30);
    }
    if (kind == 2) {
      bytes = net::native::EncodeMessage(net::native::MessageType::kDetect, {});
      bytes[8] = bytes[9] = bytes[10] = bytes[11] = 0xff;
    }
    ASSERT_TRUE((*tcp)->WriteAll(bytes, milliseconds(1000)).ok());
    std::vector<std::uint8_t> reply(4096);
    // The service answers with an Error and closes: reading ends (with data, then closed).
    bool closed = false;
    for (int i = 0; i < 10 && !closed; ++i) {
      auto n = (*tcp)->ReadSome(reply, milliseconds(2000));
      if (!n.ok()) closed = n.status().code() == StatusCode::kDataLoss;
    }
    EXPECT_TRUE(closed) << "kind " << kind;
  }
  // A good client is still served.
  net::RemoteDetectorOptions good = Remote(port);
  good.access_token = "secret";
  auto people = net::RemoteSkeletonDetector(good).Detect(t.frame);
  ASSERT_TRUE(people.ok()) << people.status().ToString();
  EXPECT_EQ(people->size(), 2u);
  EXPECT_GE((*service)->Stats().closed_for_errors, 4u);
}

TEST(DetectorServiceTest, UnreachableServiceFailsClearlyAndIsRetried) {
  FakeDetector fake;
  auto probe = DetectorService::Start(Config(), &fake);
  ASSERT_TRUE(probe.ok());
  const int port = (*probe)->port();
  (*probe)->Shutdown();
  probe->reset();
  net::RemoteDetectorOptions o = Remote(port);
  o.retry_after_ms = 300;
  net::RemoteSkeletonDetector remote(o);
  TestFrame t;
  auto first = remote.Detect(t.frame);
  ASSERT_FALSE(first.ok());
  EXPECT_NE(first.status().message().find("127.0.0.1:" + std::to_string(port)), std::string::npos)
      << first.status().ToString();
  auto again = remote.Detect(t.frame);
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.status().message().find("not reachable"), std::string::npos);
  // The service comes back on the same port: the client reconnects after retry_after_ms.
  DetectorServiceConfig config = Config();
  config.port = port;
  auto service = DetectorService::Start(config, &fake);
  ASSERT_TRUE(service.ok()) << service.status().ToString();
  std::this_thread::sleep_for(milliseconds(350));
  auto people = remote.Detect(t.frame);
  ASSERT_TRUE(people.ok()) << people.status().ToString();
  EXPECT_EQ(people->size(), 2u);
  // The service stops while the client is connected: the next call fails, then reconnects.
  (*service)->Shutdown();
  EXPECT_FALSE(remote.Detect(t.frame).ok());
}

// The real MoveNet served remotely gives exactly what it gives in process (raw images: nothing
// lost on the way).
TEST(DetectorServiceTest, RealDetectorServedRemotelyMatchesInProcess) {
  DetectorServiceConfig config = Config();
  config.detector.type = "movenet";
  auto service = DetectorService::Start(config);
  if (!service.ok()) GTEST_SKIP() << "no skeleton detector: " << service.status().ToString();
  auto local = people::MakeSkeletonDetector(config.detector);
  ASSERT_TRUE(local.ok());
  const std::filesystem::path data =
      std::filesystem::path(HYBRIDMAP_SOURCE_DIR) / "data/people-sim-frames";
  auto image = ReadColorImage(data / "frame-000035.jpg");
  ASSERT_TRUE(image.ok()) << image.status().ToString();
  std::ifstream in(data / "people.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  const auto& c = j["camera"];
  people::DetectorFrame frame;
  frame.color = &*image;
  frame.camera = {c["width"], c["height"], c["fx"], c["fy"], c["cx"], c["cy"]};
  for (const auto& f : j["frames"]) {
    if (f["index"] != 35) continue;
    Eigen::Matrix4d m;
    for (int row = 0; row < 4; ++row) {
      for (int col = 0; col < 4; ++col) m(row, col) = f["world_from_camera"][row][col];
    }
    frame.world_from_camera = *Rigid3d::FromMatrix(m);
  }
  frame.floor_known = true;
  net::RemoteDetectorOptions o = Remote((*service)->port());
  o.image_encoding = "raw";
  auto remote = net::RemoteSkeletonDetector(o).Detect(frame);
  ASSERT_TRUE(remote.ok()) << remote.status().ToString();
  auto direct = (*local)->Detect(frame);
  ASSERT_TRUE(direct.ok());
  ASSERT_GE(direct->size(), 1u);
  ASSERT_EQ(remote->size(), direct->size());
  for (size_t i = 0; i < direct->size(); ++i) {
    const people::DetectedPerson &a = (*remote)[i], &b = (*direct)[i];
    ASSERT_EQ(a.image.points_px.size(), b.image.points_px.size());
    for (size_t k = 0; k < a.image.points_px.size(); ++k) {
      // JSON carries doubles exactly; scores are floats.
      EXPECT_NEAR((a.image.points_px[k] - b.image.points_px[k]).norm(), 0.0, 1e-9);
      EXPECT_NEAR(a.image.scores[k], b.image.scores[k], 1e-6);
    }
    ASSERT_EQ(a.world.has_value(), b.world.has_value());
    if (a.world) {
      for (size_t k = 0; k < a.world->points_world.size(); ++k)
        EXPECT_NEAR((a.world->points_world[k] - b.world->points_world[k]).norm(), 0.0, 1e-9);
    }
  }
}

TEST(DetectorServiceTest, ConfigIsValidated) {
  DetectorServiceConfig c = Config();
  c.detector.type = "remote";
  EXPECT_NE(c.Validate().message().find("cannot serve a remote"), std::string::npos);
  c = Config();
  c.detector.type = "openpose";
  EXPECT_NE(c.Validate().message().find("openpose"), std::string::npos);
  net::RemoteDetectorOptions r;
  r.keypoint_set = "coco18";
  EXPECT_FALSE(r.Validate().ok());
  people::SkeletonDetectorOptions d;
  d.type = "remote";
  r = net::RemoteDetectorOptions();
  r.port = 0;
  auto made = net::MakeSkeletonDetector(d, r);
  ASSERT_FALSE(made.ok());
  EXPECT_NE(made.status().message().find("port"), std::string::npos);
}

}  // namespace
}  // namespace hybridmap
