#include "hybridmap/drone/tello_emulator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include "hybridmap/drone/tello_link.h"
#include "hybridmap/drone/tello_protocol.h"
#include "hybridmap/net/udp.h"

namespace hybridmap::drone {
namespace {

using std::chrono::milliseconds;

// A small, fast emulator on a free loopback port, sending to `state_port` and `video_port`.
std::unique_ptr<TelloEmulator> Emulator(int state_port, int video_port,
                                        TelloEmulatorOptions o = {}) {
  o.command_port = 0;
  o.state_port = state_port;
  o.video_port = video_port;
  o.scene.people = 0;
  o.scene.width = 320;
  o.scene.height = 240;
  o.scene.fps = 10;
  o.scene.frames = 10 * 120;
  o.video_keyframe_interval = 10;
  auto e = TelloEmulator::Create(o);
  EXPECT_TRUE(e.ok()) << e.status().message();
  EXPECT_TRUE((*e)->Start().ok());
  return std::move(*e);
}

// A port free now (its next neighbour is taken to be free too: the tests' video port).
int FreePort() {
  auto probe = net::UdpSocket::Bind("127.0.0.1", 0);
  EXPECT_TRUE(probe.ok());
  return (*probe)->port();
}

// A link on loopback to `emulator`, receiving on the ports the emulator sends to.
TelloLinkOptions LinkTo(const TelloEmulator& emulator, int state_port, int video_port) {
  TelloLinkOptions lo;
  lo.address = "127.0.0.1";
  lo.local_address = "127.0.0.1";
  lo.command_port = emulator.command_port();
  lo.state_port = state_port;
  lo.video_port = video_port;
  return lo;
}

struct Client {
  std::unique_ptr<net::UdpSocket> commands, state, video;
  Client() {
    commands = *net::UdpSocket::Bind("127.0.0.1", 0);
    state = *net::UdpSocket::Bind("127.0.0.1", 0);
    video = *net::UdpSocket::Bind("127.0.0.1", 0);
  }
  // Sends and returns the reply, or "" when none came within `wait`.
  std::string Ask(const std::string& text, int port, milliseconds wait = milliseconds(2000)) {
    EXPECT_TRUE(commands->SendTo(text, {"127.0.0.1", port}).ok());
    std::vector<std::uint8_t> buffer(1024);
    auto got = commands->Receive(buffer, wait);
    if (!got.ok() || !got->has_value()) return "";
    return std::string(reinterpret_cast<const char*>(buffer.data()), (*got)->size);
  }
};

// As any SDK client would see it: raw datagrams, the guide's replies and state strings.
TEST(TelloEmulator, AnswersARawSdkClientAsTheGuideSays) {
  Client c;
  auto emulator = Emulator(c.state->port(), c.video->port());
  const int port = emulator->command_port();
  EXPECT_EQ(c.Ask("battery?", port, milliseconds(300)), "");  // not in SDK mode yet
  EXPECT_EQ(c.Ask("command", port), "ok");
  EXPECT_EQ(c.Ask("battery?", port), "100");
  EXPECT_EQ(c.Ask("sdk?", port), "20");
  EXPECT_EQ(c.Ask("speed?", port), "100.0");
  EXPECT_EQ(c.Ask("forward 10", port), "out of range");
  EXPECT_EQ(c.Ask("hop", port), "unknown command: hop");
  EXPECT_EQ(c.Ask("forward 50", port), "error Motor stop");     // on the ground
  EXPECT_EQ(c.Ask("rc 0 0 0 0", port, milliseconds(300)), "");  // rc is never answered
  // State strings at about 10 Hz, SDK 2.0 layout, on the ground.
  std::vector<std::uint8_t> buffer(2048);
  for (;;) {  // what came while the commands were answered
    auto got = c.state->Receive(buffer, milliseconds(0));
    if (!got.ok() || !got->has_value()) break;
  }
  int states = 0;
  const auto until = std::chrono::steady_clock::now() + milliseconds(1000);
  while (std::chrono::steady_clock::now() < until) {
    auto got = c.state->Receive(buffer, milliseconds(200));
    ASSERT_TRUE(got.ok());
    if (!got->has_value()) continue;
    const std::string text(reinterpret_cast<const char*>(buffer.data()), (*got)->size);
    EXPECT_EQ(text.substr(0, 4), "mid:");
    EXPECT_EQ(text.substr(text.size() - 3), ";\r\n");
    auto s = ParseTelloState(text);
    ASSERT_TRUE(s.ok()) << s.status().message();
    EXPECT_EQ(s->tof_cm, 10) << text;  // 10 on the ground
    EXPECT_EQ(s->h_cm, 0);
    ++states;
  }
  EXPECT_GE(states, 7);
  EXPECT_LE(states, 12);
}

TEST(TelloEmulator, FliesTheLinksCommandsAndReportsItInTheState) {
  TelloLinkOptions lo;
  lo.address = "127.0.0.1";
  lo.local_address = "127.0.0.1";
  lo.state_port = 0;
  lo.video_port = 0;
  lo.command_port = 1;  // set below, once the emulator has its port
  // The link binds first so that the emulator knows where to send.
  auto state = net::UdpSocket::Bind("127.0.0.1", 0);
  ASSERT_TRUE(state.ok());
  const int state_port = (*state)->port();
  state->reset();
  auto emulator = Emulator(state_port, state_port + 1 == 65536 ? 1025 : state_port + 1);
  lo.command_port = emulator->command_port();
  lo.state_port = state_port;
  auto link = TelloLink::Connect(lo);
  ASSERT_TRUE(link.ok()) << link.status().message();
  TelloLink& l = **link;
  ASSERT_TRUE(l.Do("takeoff").ok());
  std::this_thread::sleep_for(milliseconds(300));
  auto s = l.LatestState();
  ASSERT_TRUE(s);
  EXPECT_NEAR(s->state.h_cm, 80, 3);
  EXPECT_NEAR(TelloTofHeightM(s->state.tof_cm), 0.8, 0.05);
  EXPECT_LT(l.StateAge(), 0.5);
  ASSERT_TRUE(l.Do("up 50").ok());
  ASSERT_TRUE(l.Do("cw 90").ok());
  std::this_thread::sleep_for(milliseconds(300));
  s = l.LatestState();
  EXPECT_NEAR(s->state.h_cm, 130, 3);
  EXPECT_NEAR(s->state.yaw_deg, 90, 2);
  // The sticks: full forward for a second moves it forward, not up.
  const Eigen::Vector3d before = emulator->snapshot().world_from_body.translation();
  const auto until = std::chrono::steady_clock::now() + milliseconds(1000);
  int least_pitch = 0;
  while (std::chrono::steady_clock::now() < until) {
    ASSERT_TRUE(l.Rc(0, 100, 0, 0).ok());
    std::this_thread::sleep_for(milliseconds(50));
    least_pitch = std::min(least_pitch, l.LatestState()->state.pitch_deg);
  }
  EXPECT_LE(least_pitch, -5);  // it leaned forward (nose down) to speed up
  ASSERT_TRUE(l.Rc(0, 0, 0, 0).ok());
  const Eigen::Vector3d moved = emulator->snapshot().world_from_body.translation() - before;
  EXPECT_GT(moved.head<2>().norm(), 0.25);
  EXPECT_LT(std::abs(moved.z()), 0.05);
  auto reply = l.Command("forward 5");
  ASSERT_TRUE(reply.ok());
  EXPECT_EQ(reply->text, "out of range");
  EXPECT_FALSE(l.Do("forward 5").ok());
  ASSERT_TRUE(l.Do("land").ok());
  EXPECT_FALSE(emulator->snapshot().flying);
  EXPECT_NEAR(emulator->snapshot().height_m, 0, 1e-6);
  const TelloLinkStats stats = l.stats();
  EXPECT_GT(stats.states, 10);
  EXPECT_EQ(stats.malformed_states, 0);
  EXPECT_EQ(stats.timeouts, 0);
}

TEST(TelloEmulator, StreamsVideoThatTheLinkDecodesAndWritesItsTruth) {
  const int base = FreePort();
  auto emulator = Emulator(base, base + 1);
  auto link = TelloLink::Connect(LinkTo(*emulator, base, base + 1));
  ASSERT_TRUE(link.ok()) << link.status().message();
  ASSERT_TRUE((*link)->Do("streamon").ok());
  int pictures = 0, clean = 0;
  const auto until = std::chrono::steady_clock::now() + milliseconds(2500);
  while (std::chrono::steady_clock::now() < until) {
    auto p = (*link)->NextPicture(milliseconds(500));
    if (!p) continue;
    ++pictures;
    EXPECT_EQ(p->rgb.width(), 320);
    EXPECT_EQ(p->rgb.height(), 240);
    EXPECT_LT(p->decode_ms, 200);
    ASSERT_TRUE(p->capture_time_s);  // the emulator stamps what it renders
    EXPECT_GE(p->time_s, *p->capture_time_s);
    EXPECT_LT(p->time_s - *p->capture_time_s, 0.5);
    clean += !p->damaged;
  }
  EXPECT_GE(pictures, 10);
  EXPECT_EQ(clean, pictures);  // the first unit is a key frame: nothing is damaged
  emulator->Stop();
  EXPECT_GE(emulator->snapshot().frames_sent, pictures);
  const auto dir = std::filesystem::path(testing::TempDir()) / "tello-truth";
  std::filesystem::remove_all(dir);
  ASSERT_TRUE(emulator->WriteTruth(dir).ok());
  std::ifstream tum(dir / "trajectory.tum");
  int lines = 0;
  for (std::string line; std::getline(tum, line);) lines += !line.empty() && line[0] != '#';
  EXPECT_EQ(lines, emulator->snapshot().frames_sent);
  EXPECT_TRUE(std::filesystem::exists(dir / "altitude.csv"));
  EXPECT_TRUE(std::filesystem::exists(dir / "calib.json"));
}

TEST(TelloEmulator, ALossyLinkDamagesPicturesAndRecoversAtKeyFrames) {
  const int base = FreePort();
  TelloEmulatorOptions o;
  o.video_loss = 0.05;
  o.video_jitter_ms = 20;
  auto emulator = Emulator(base, base + 1, o);
  auto link = TelloLink::Connect(LinkTo(*emulator, base, base + 1));
  ASSERT_TRUE(link.ok()) << link.status().message();
  ASSERT_TRUE((*link)->Do("streamon").ok());
  int damaged = 0, recovered = 0;
  bool was_damaged = false;
  const auto until = std::chrono::steady_clock::now() + milliseconds(4000);
  while (std::chrono::steady_clock::now() < until) {
    auto p = (*link)->NextPicture(milliseconds(500));
    if (!p) continue;
    damaged += p->damaged;
    if (was_damaged && !p->damaged) {
      ++recovered;
      EXPECT_TRUE(p->keyframe);  // only a key frame ends the damage
    }
    was_damaged = p->damaged;
  }
  EXPECT_GT(damaged, 0);
  EXPECT_GT(recovered, 0);
  EXPECT_GT(emulator->snapshot().datagrams_dropped, 0);
}

TEST(TelloEmulator, LandsByItselfWithoutCommands) {
  Client c;
  TelloEmulatorOptions o;
  o.auto_land_s = 3.0;
  auto emulator = Emulator(c.state->port(), c.video->port(), o);
  const int port = emulator->command_port();
  ASSERT_EQ(c.Ask("command", port), "ok");
  ASSERT_EQ(c.Ask("takeoff", port, milliseconds(5000)), "ok");
  EXPECT_TRUE(emulator->snapshot().flying);
  std::this_thread::sleep_for(milliseconds(1000));
  EXPECT_TRUE(emulator->snapshot().flying);
  std::this_thread::sleep_for(milliseconds(4500));
  EXPECT_FALSE(emulator->snapshot().flying);
  EXPECT_NEAR(emulator->snapshot().height_m, 0, 1e-6);
}

TEST(TelloEmulator, BadOptionsAreErrors) {
  TelloEmulatorOptions o;
  o.sdk = 3;
  EXPECT_FALSE(TelloEmulator::Create(o).ok());
  o = {};
  o.video_loss = 1.5;
  EXPECT_FALSE(TelloEmulator::Create(o).ok());
  o = {};
  o.scene.width = 321;
  EXPECT_FALSE(TelloEmulator::Create(o).ok());
}

// The link against a stand-in that answers with the SDK guide's documented strings (a Tello's
// replies and an SDK 1.3 state string), not the emulator.
TEST(TelloLink, SpeaksToAnySdkTello) {
  auto drone = net::UdpSocket::Bind("127.0.0.1", 0);
  ASSERT_TRUE(drone.ok());
  TelloLinkOptions lo;
  lo.address = "127.0.0.1";
  lo.local_address = "127.0.0.1";
  lo.command_port = (*drone)->port();
  lo.state_port = 0;
  lo.video_port = 0;
  lo.timeout_ms = 2000;
  std::atomic<bool> stop{false};
  std::atomic<int> state_port{0};
  std::vector<std::string> heard;
  std::mutex heard_mutex;
  std::thread tello([&] {
    std::vector<std::uint8_t> buffer(1024);
    while (!stop) {
      auto got = (*drone)->Receive(buffer, milliseconds(50));
      if (!got.ok() || !got->has_value()) continue;
      const std::string text(reinterpret_cast<const char*>(buffer.data()), (*got)->size);
      {
        std::lock_guard<std::mutex> lock(heard_mutex);
        heard.push_back(text);
      }
      std::string reply;
      if (text == "command") reply = "ok";
      if (text == "battery?") reply = "87\r\n";
      if (text == "takeoff") reply = "error Not joystick";
      if (!reply.empty()) (void)(*drone)->SendTo(reply, (*got)->from);
      if (text == "command" && state_port > 0) {
        const net::UdpEndpoint to{"127.0.0.1", state_port};
        (void)(*drone)->SendTo("pitch:0;roll:-1;yaw:0;garbage", to);  // a torn datagram
        for (int i = 0; i < 5; ++i) {
          (void)(*drone)->SendTo(
              "pitch:0;roll:-1;yaw:0;vgx:0;vgy:0;vgz:0;templ:46;temph:49;tof:10;h:0;bat:100;"
              "baro:18.92;time:0;agx:-12.00;agy:16.00;agz:-993.00;\r\n",
              to);
        }
      }
    }
  });
  // A free port for the link's state, known to the stand-in before `command` comes.
  {
    auto probe = net::UdpSocket::Bind("127.0.0.1", 0);
    state_port = (*probe)->port();
    lo.state_port = state_port;
  }
  auto link = TelloLink::Connect(lo);
  ASSERT_TRUE(link.ok()) << link.status().message();
  auto battery = (*link)->Command("battery?");
  ASSERT_TRUE(battery.ok());
  EXPECT_EQ(battery->kind, TelloReply::Kind::kValue);
  EXPECT_EQ(battery->text, "87");
  const Status takeoff = (*link)->Do("takeoff");
  EXPECT_FALSE(takeoff.ok());
  EXPECT_NE(takeoff.message().find("Not joystick"), std::string::npos);
  ASSERT_TRUE((*link)->Rc(150, -20, 0, 0).ok());
  std::this_thread::sleep_for(milliseconds(300));
  const auto state = (*link)->LatestState();
  ASSERT_TRUE(state);
  EXPECT_EQ(state->state.sdk, 1);
  EXPECT_EQ(state->state.battery_percent, 100);
  const TelloLinkStats stats = (*link)->stats();
  EXPECT_EQ(stats.states, 5);
  EXPECT_EQ(stats.malformed_states, 1);
  EXPECT_NE(stats.last_malformed_state.find("garbage"), std::string::npos)
      << stats.last_malformed_state;
  stop = true;
  tello.join();
  std::lock_guard<std::mutex> lock(heard_mutex);
  EXPECT_EQ(heard.front(), "command");
  EXPECT_NE(std::find(heard.begin(), heard.end(), "rc 100 -20 0 0"), heard.end());  // clamped
}

TEST(TelloLink, NoDroneIsAClearError) {
  auto idle = net::UdpSocket::Bind("127.0.0.1", 0);  // bound, never answers
  ASSERT_TRUE(idle.ok());
  TelloLinkOptions lo;
  lo.address = "127.0.0.1";
  lo.local_address = "127.0.0.1";
  lo.command_port = (*idle)->port();
  lo.state_port = 0;
  lo.video_port = 0;
  lo.timeout_ms = 100;
  lo.tries = 2;
  auto link = TelloLink::Connect(lo);
  ASSERT_FALSE(link.ok());
  EXPECT_NE(link.status().message().find("no Tello answers"), std::string::npos);
}

}  // namespace
}  // namespace hybridmap::drone
