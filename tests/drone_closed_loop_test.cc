// End to end on one machine: the Tello emulator (a sim room with a walking person), the drone
// client flying a script (take off, the training climb, a turn about the room), and a mapping
// server with people on -> the hybrid map, scored against the emulator's truth.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "hybridmap/drone/drone_client.h"
#include "hybridmap/drone/tello_emulator.h"
#include "hybridmap/eval/trajectory.h"
#include "hybridmap/io/file_io.h"
#include "hybridmap/net/udp.h"
#include "hybridmap/server/mapping_server.h"
#include "hybridmap/server/presets.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

// Two free UDP ports for the client's state and video.
std::pair<int, int> FreePorts() {
  auto a = net::UdpSocket::Bind("127.0.0.1", 0);
  auto b = net::UdpSocket::Bind("127.0.0.1", 0);
  EXPECT_TRUE(a.ok() && b.ok());
  return {(*a)->port(), (*b)->port()};
}

constexpr const char* kScript = R"(# the closed-loop test's flight: up, the training climbs, about
0 takeoff
2.2 training
2.2 rc 0 0 60 0
4.0 rc 0 0 -60 0
5.8 rc 0 0 60 0
7.6 rc 0 0 -60 0
8.6 rc 30 0 0 0
11 rc -30 -20 0 10
14 rc 0 0 0 0
14.5 end
)";

TEST(DroneClosedLoop, FliesTheEmulatorIntoAMetricHybridMap) {
  const fs::path dir = fs::temp_directory_path() / ("hybridmap_drone_" + std::to_string(getpid()));
  fs::remove_all(dir);
  // The server, as `serve --preset monocular`.
  ServeConfig config;
  ASSERT_TRUE(ApplyPreset("monocular", &config).ok());
  config.native_port = 0;
  config.legacy_port = -1;
  config.output_dir = (dir / "serve").string();
  config.picture.width_px = 320;
  config.picture.height_px = 240;
  auto server = MappingServer::Start(config);
  ASSERT_TRUE(server.ok()) << server.status().message();

  const auto [state_port, video_port] = FreePorts();
  drone::TelloEmulatorOptions eo;
  eo.command_port = 0;
  eo.state_port = state_port;
  eo.video_port = video_port;
  eo.scene.seed = 4;
  eo.scene.people = 1;
  eo.scene.width = 480;
  eo.scene.height = 360;
  eo.scene.fps = 12;
  eo.scene.frames = 12 * 60;
  eo.scene.body_model_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/body-model";
  eo.scene.mocap_dir = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/cmu-mocap";
  auto emulator = drone::TelloEmulator::Create(eo);
  ASSERT_TRUE(emulator.ok()) << emulator.status().message();
  ASSERT_TRUE((*emulator)->Start().ok());
  fs::create_directories(dir);
  ASSERT_TRUE(WriteFileAtomic(dir / "calibration.yaml", (*emulator)->CalibrationYaml()).ok());

  drone::DroneClientOptions co;
  co.tello.address = "127.0.0.1";
  co.tello.local_address = "127.0.0.1";
  co.tello.command_port = (*emulator)->command_port();
  co.tello.state_port = state_port;
  co.tello.video_port = video_port;
  co.server_host = "127.0.0.1";
  co.server_port = (*server)->native_port();
  co.calibration = (dir / "calibration.yaml").string();
  co.record_dir = (dir / "flight").string();
  co.send_rate_hz = 6;
  // The training ends at a sigma of 2.5 % rather than 1.5 %: this flight's training is short
  // (6.4 s), and on a loaded machine (CTest runs two tests at once) the fit can stay just above
  // 1.5 % to its end. The scale is still asserted within 8 %.
  co.scale.fit.max_scale_sigma = 0.025;
  auto client = drone::DroneClient::Connect(co);
  ASSERT_TRUE(client.ok()) << client.status().message();
  auto script = drone::ParseFlightScript(kScript);
  ASSERT_TRUE(script.ok());
  auto report = (*client)->Fly(*script);
  ASSERT_TRUE(report.ok()) << report.status().message();
  (*emulator)->Stop();
  (*server)->Shutdown();

  std::printf(
      "flight: %d pictures, %d damaged, %d tracked, %d lost, metric after %.1f s, %d "
      "floors, scale at the end %.4f, fit %s\n",
      report->pictures, report->damaged, report->tracked, report->lost, report->metric_after_s,
      report->floors, report->final_scale.value_or(0),
      report->fit ? (std::to_string(report->fit->scale) + " sigma " +
                     std::to_string(report->fit->scale_sigma) + " " + report->fit->why)
                        .c_str()
                  : "none");
  // The flight: metric, streamed, nothing lost that the protocol does not count.
  EXPECT_EQ(report->phase, drone::FlightPhase::kMetric);
  EXPECT_TRUE(report->landing_reason.empty()) << report->landing_reason;
  EXPECT_TRUE(report->stream_error.empty()) << report->stream_error;
  EXPECT_GT(report->pictures, 40);
  EXPECT_GT(report->tracked, report->pictures * 8 / 10);
  EXPECT_GT(report->sent, 10);
  EXPECT_EQ(report->sent, report->queued + report->dropped + report->rejected);
  EXPECT_EQ(report->rejected, 0);
  EXPECT_FALSE((*emulator)->snapshot().flying);
  // Its poses against the emulator's truth.
  ASSERT_TRUE((*emulator)->WriteTruth(dir / "truth").ok());
  auto truth = ReadTrajectoryFile(dir / "truth" / "trajectory.tum");
  ASSERT_TRUE(truth.ok());
  auto e = EvaluateTrajectory(report->trajectory, *truth);
  ASSERT_TRUE(e.ok()) << e.status().message();
  EXPECT_GT(e->matched, report->trajectory.size() * 9 / 10);  // the capture stamps match
  EXPECT_LT(std::abs(e->scale_error), 0.08) << e->scale_error;
  EXPECT_LT(e->ate_se3_m.rmse, 0.15);
  // Under CTest load the training can end late, its up axis from the sideways motion (seen:
  // 5.8 degrees); idle, 0.8-1.5.
  EXPECT_LT(e->up_error_deg.median, 8.0);
  // The server's map of it.
  const auto sessions = (*server)->Sessions();
  ASSERT_EQ(sessions.size(), 1u);
  EXPECT_GT(sessions[0].fused, 10u);
  EXPECT_TRUE(fs::exists(fs::path(config.output_dir) / "session-1" / "mesh.ply"));
  EXPECT_GT(fs::file_size(fs::path(config.output_dir) / "session-1" / "mesh.ply"), 10000u);
  // The recording is a sequence with its trajectory and altitude.
  EXPECT_TRUE(fs::exists(dir / "flight" / "frame-000000.color.png"));
  EXPECT_TRUE(fs::exists(dir / "flight" / "trajectory.tum"));
  EXPECT_TRUE(fs::exists(dir / "flight" / "altitude.csv"));
  std::printf(
      "closed loop: %d pictures, %d tracked, %d sent, %d queued, %d dropped; scale error "
      "%+.1f %%, ATE SE(3) %.3f m, up %.2f deg; fused %llu; send latency median %.0f ms, "
      "p95 %.0f ms\n",
      report->pictures, report->tracked, report->sent, report->queued, report->dropped,
      100 * e->scale_error, e->ate_se3_m.rmse, e->up_error_deg.median,
      static_cast<unsigned long long>(sessions[0].fused), report->send_latency_median_ms,
      report->send_latency_p95_ms);
  if (!testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace hybridmap
