#include "hybridmap/drone/drone_client.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <thread>

#include "hybridmap/drone/tello_emulator.h"
#include "hybridmap/io/file_io.h"
#include "hybridmap/net/udp.h"
#include "hybridmap/server/mapping_server.h"

namespace hybridmap::drone {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;

// An emulator (a small, fast scene) and a client's options for it, without a server.
struct Rig {
  std::unique_ptr<TelloEmulator> emulator;
  DroneClientOptions options;
  fs::path dir;

  explicit Rig(const std::string& name, TelloEmulatorOptions eo = {}) {
    dir = fs::temp_directory_path() /
          ("hybridmap_drone_client_" + name + "_" + std::to_string(getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    auto a = net::UdpSocket::Bind("127.0.0.1", 0);
    auto b = net::UdpSocket::Bind("127.0.0.1", 0);
    const int state_port = (*a)->port(), video_port = (*b)->port();
    a->reset();
    b->reset();
    eo.command_port = 0;
    eo.state_port = state_port;
    eo.video_port = video_port;
    eo.scene.people = 0;
    eo.scene.width = 320;
    eo.scene.height = 240;
    eo.scene.fps = 10;
    eo.scene.frames = 10 * 120;
    eo.video_keyframe_interval = 10;
    auto e = TelloEmulator::Create(eo);
    EXPECT_TRUE(e.ok()) << e.status().message();
    emulator = std::move(*e);
    EXPECT_TRUE(emulator->Start().ok());
    EXPECT_TRUE(WriteFileAtomic(dir / "calibration.yaml", emulator->CalibrationYaml()).ok());
    options.tello.address = "127.0.0.1";
    options.tello.local_address = "127.0.0.1";
    options.tello.command_port = emulator->command_port();
    options.tello.state_port = state_port;
    options.tello.video_port = video_port;
    options.server_host.clear();   // no server
    options.people_mask = "none";  // no people in these scenes; the models are not needed
    options.calibration = (dir / "calibration.yaml").string();
  }
  ~Rig() { fs::remove_all(dir); }
};

std::vector<ScriptStep> Script(const char* text) {
  auto s = ParseFlightScript(text);
  EXPECT_TRUE(s.ok()) << s.status().message();
  return *s;
}

TEST(DroneClient, LandsWhenTheTelloStopsTalking) {
  Rig rig("link");
  auto client = DroneClient::Connect(rig.options);
  ASSERT_TRUE(client.ok()) << client.status().message();
  std::thread cut([&] {
    std::this_thread::sleep_for(milliseconds(3500));  // flying by then
    rig.emulator->Stop();
  });
  auto report = (*client)->Fly(Script("0 takeoff\n30 end\n"));
  cut.join();
  ASSERT_TRUE(report.ok()) << report.status().message();
  EXPECT_NE(report->landing_reason.find("no state from the Tello"), std::string::npos)
      << report->landing_reason;
  EXPECT_LT(report->seconds, 10.0);
}

TEST(DroneClient, LandsOnALowBattery) {
  TelloEmulatorOptions eo;
  eo.battery_percent = 10.8;
  eo.battery_drain_per_min = 30;  // below 10 % some 2 s after take-off
  Rig rig("battery", eo);
  auto client = DroneClient::Connect(rig.options);
  ASSERT_TRUE(client.ok()) << client.status().message();
  auto report = (*client)->Fly(Script("0 takeoff\n30 end\n"));
  ASSERT_TRUE(report.ok()) << report.status().message();
  EXPECT_NE(report->landing_reason.find("battery at 9 %"), std::string::npos)
      << report->landing_reason;
  std::this_thread::sleep_for(milliseconds(2500));
  EXPECT_FALSE(rig.emulator->snapshot().flying);
}

TEST(DroneClient, AVideoThatNeverStartsIsAClearErrorAndALanding) {
  TelloEmulatorOptions eo;
  eo.video = false;
  Rig rig("novideo", eo);
  rig.options.video_timeout_s = 3;
  auto client = DroneClient::Connect(rig.options);
  ASSERT_TRUE(client.ok()) << client.status().message();
  auto report = (*client)->Fly(Script("0 takeoff\n30 end\n"));
  ASSERT_FALSE(report.ok());
  EXPECT_NE(report.status().message().find("no video"), std::string::npos)
      << report.status().message();
  std::this_thread::sleep_for(milliseconds(2500));
  EXPECT_FALSE(rig.emulator->snapshot().flying);
}

TEST(DroneClient, NothingIsSentOrRecordedBeforeTheScaleIsKnown) {
  Rig rig("initial");
  rig.options.record_dir = (rig.dir / "flight").string();
  auto client = DroneClient::Connect(rig.options);
  ASSERT_TRUE(client.ok()) << client.status().message();
  // Up and about, but never the training: the poses stay the tracker's.
  auto report = (*client)->Fly(Script("0 takeoff\n2 rc 0 0 50 0\n3.5 rc 20 0 0 0\n5 end\n"));
  ASSERT_TRUE(report.ok()) << report.status().message();
  EXPECT_EQ(report->phase, FlightPhase::kInitial);
  EXPECT_GT(report->tracked, 10);
  EXPECT_EQ(report->sent, 0);
  EXPECT_TRUE(report->trajectory.empty());
  EXPECT_FALSE(fs::exists(rig.dir / "flight" / "frame-000000.color.png"));
  EXPECT_TRUE(fs::exists(rig.dir / "flight" / "tracking.jsonl"));
  EXPECT_FALSE(rig.emulator->snapshot().flying);
}

TEST(DroneClient, AnUnreachableServerIsAClearErrorBeforeTakeOff) {
  Rig rig("noserver");
  rig.options.server_host = "127.0.0.1";
  rig.options.server_port = 1;  // nothing listens there
  auto client = DroneClient::Connect(rig.options);
  ASSERT_FALSE(client.ok());
  EXPECT_NE(client.status().message().find("mapping server at 127.0.0.1:1"), std::string::npos)
      << client.status().message();
  EXPECT_FALSE(rig.emulator->snapshot().sdk_mode);  // the drone was never touched
}

TEST(DroneClient, AServerThatGoesAwayStopsTheStreamNotTheFlight) {
  Rig rig("server");
  ServeConfig config;
  config.native_port = 0;
  config.legacy_port = -1;
  config.output_dir = (rig.dir / "serve").string();
  auto server = MappingServer::Start(config);
  ASSERT_TRUE(server.ok()) << server.status().message();
  rig.options.server_host = "127.0.0.1";
  rig.options.server_port = (*server)->native_port();
  rig.options.send_rate_hz = 5;
  auto client = DroneClient::Connect(rig.options);
  ASSERT_TRUE(client.ok()) << client.status().message();
  std::thread cut([&] {
    // Streaming by then (metric after the climb), then the server is gone.
    std::this_thread::sleep_for(milliseconds(10000));
    (*server)->Shutdown();
  });
  auto report =
      (*client)->Fly(Script("0 takeoff\n2 training\n2 rc 0 0 60 0\n4 rc 0 0 -60 0\n"
                            "6 rc 20 0 0 0\n12 end\n"));
  cut.join();
  ASSERT_TRUE(report.ok()) << report.status().message();
  EXPECT_EQ(report->phase, FlightPhase::kMetric);
  EXPECT_GT(report->sent, 0);
  EXPECT_FALSE(report->stream_error.empty());
  EXPECT_TRUE(report->landing_reason.empty()) << report->landing_reason;  // flown to its end
  EXPECT_GT(report->seconds, 13.5);
  EXPECT_FALSE(rig.emulator->snapshot().flying);
}

TEST(DroneClient, BadOptionsAreErrors) {
  DroneClientOptions o;
  o.send_rate_hz = 0;
  EXPECT_FALSE(DroneClient::Connect(o).ok());
  DroneClientOptions p;
  p.calibration = "no-such-camera";
  p.server_host.clear();
  auto c = DroneClient::Connect(p);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("no-such-camera"), std::string::npos);
}

}  // namespace
}  // namespace hybridmap::drone
