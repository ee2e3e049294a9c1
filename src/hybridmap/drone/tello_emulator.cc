#include "hybridmap/drone/tello_emulator.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <random>

#include "hybridmap/core/log.h"
#include "hybridmap/core/timing.h"
#include "hybridmap/drone/h264.h"
#include "hybridmap/drone/tello_protocol.h"
#include "hybridmap/io/file_io.h"
#include "hybridmap/io/json_io.h"
#include "hybridmap/io/ply.h"
#include "hybridmap/io/sequence_writer.h"
#include "hybridmap/net/udp.h"

namespace hybridmap::drone {

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// The Tello's limits in SDK mode (close to the original client's calibration: forward speed
// 0.6874 rate - 0.0755 m/s at full stick).
constexpr double kMaxHorizontalSpeed = 0.7;   // m/s at rc 100
constexpr double kMaxVerticalSpeed = 0.6;     // m/s
constexpr double kMaxYawRate = 100.0 * kDeg;  // rad/s
constexpr double kLag = 0.25;                 // s, the velocity's first-order response
constexpr double kClimbSpeed = 0.5;           // take-off and landing (m/s)
constexpr double kTurnSpeed = 90.0 * kDeg;    // cw/ccw (rad/s)
constexpr double kWallMargin = 0.25;          // m kept from walls and ceiling

double WrapPi(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
}

}  // namespace

TelloEmulatorOptions::TelloEmulatorOptions() {
  scene.width = 960;
  scene.height = 720;
  scene.fps = 30;
  scene.frames = 30 * 600;  // people walk for 10 minutes
  scene.people = 2;
  scene.trajectory = "drone";
}

Status TelloEmulatorOptions::Validate() const {
  const auto port = [](const char* name, int p, bool zero_ok) -> Status {
    if (p < (zero_ok ? 0 : 1) || p > 65535)
      return InvalidArgumentError(
          fmt::format("tello emulator: {} {} is outside [{}, 65535]", name, p, zero_ok ? 0 : 1));
    return Status::Ok();
  };
  HM_RETURN_IF_ERROR(port("command_port", command_port, true));
  HM_RETURN_IF_ERROR(port("state_port", state_port, false));
  HM_RETURN_IF_ERROR(port("video_port", video_port, false));
  if (sdk != 1 && sdk != 2)
    return InvalidArgumentError(fmt::format("tello emulator: sdk {} is not 1 (1.3) or 2", sdk));
  if (!(state_rate_hz > 0 && state_rate_hz <= 100))
    return InvalidArgumentError("tello emulator: state_rate_hz must be in (0, 100]");
  if (!(auto_land_s > 0)) return InvalidArgumentError("tello emulator: auto_land_s must be > 0");
  if (!(takeoff_height_m >= 0.3 && takeoff_height_m <= 2.0))
    return InvalidArgumentError("tello emulator: takeoff_height_m must be in [0.3, 2]");
  if (!(video_loss >= 0 && video_loss < 1))
    return InvalidArgumentError(
        fmt::format("tello emulator: video_loss {} is outside [0, 1)", video_loss));
  if (!(video_delay_ms >= 0 && video_delay_ms <= 10000 && video_jitter_ms >= 0 &&
        video_jitter_ms <= 10000))
    return InvalidArgumentError("tello emulator: video delay and jitter must be in [0, 10000] ms");
  if (!(render_scale >= 0.1 && render_scale <= 1.0))
    return InvalidArgumentError(
        fmt::format("tello emulator: render_scale {} is outside [0.1, 1]", render_scale));
  if (!(battery_percent > 0 && battery_percent <= 100))
    return InvalidArgumentError("tello emulator: battery_percent must be in (0, 100]");
  HM_RETURN_IF_ERROR(scene.Validate());
  H264EncoderOptions video;
  video.width = scene.width;
  video.height = scene.height;
  video.fps = scene.fps;
  video.keyframe_interval = video_keyframe_interval;
  video.bit_rate = video_bit_rate;
  return video.Validate();
}

struct TelloEmulator::Impl {
  explicit Impl(const TelloEmulatorOptions& o) : options(o), rng(static_cast<unsigned>(o.seed)) {}

  TelloEmulatorOptions options;
  std::unique_ptr<sim::Simulator> sim;
  PinholeCamera camera;  // the video's (the render's when render_scale is 1)
  std::unique_ptr<H264Encoder> encoder;
  cv::Mat distort_x, distort_y;  // for each distorted pixel, where it is in the pinhole render
  std::unique_ptr<net::UdpSocket> socket;  // command port; state and video go out from it too
  std::atomic<bool> stop{false};
  std::thread command_thread, dynamics_thread, video_thread, sender_thread;
  Clock::time_point start;

  // The flight, guarded by `mutex`.
  mutable std::mutex mutex;
  std::mt19937 rng;
  bool sdk_mode = false, motors = false, flying = false, streaming = false;
  std::optional<net::UdpEndpoint> client;              // where state and video go (its address)
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // body, world frame
  double heading = 0, heading0 = 0;                    // rad, counter-clockwise from +x
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // world
  double yaw_rate = 0;
  // The body's tilt (rad): about its y axis (positive: nose down, to speed up forward) and its
  // x axis (positive: right side down, to speed up rightwards), as a multirotor leans.
  double tilt_x = 0, tilt_y = 0;
  Eigen::Vector3d acceleration = Eigen::Vector3d::Zero();
  std::array<int, 4> rc{0, 0, 0, 0};
  double speed_cm_s = 100;
  double battery = 100;
  double motor_time = 0;
  double last_command = 0;  // s since start
  double takeoff_z = 0;
  int mission_pad = -2;
  // A command being flown: its target, and whom to answer.
  struct Move {
    enum class Kind { kTakeoff, kLand, kTranslate, kTurn, kWait } kind = Kind::kTranslate;
    Eigen::Vector3d target = Eigen::Vector3d::Zero();
    double target_heading = 0, speed = 0.5, until = 0;
    net::UdpEndpoint reply_to;
  };
  std::optional<Move> move;
  Snapshot counters;
  std::vector<EmulatorTruthFrame> truth;
  nlohmann::json people_truth = nlohmann::json::array();  // skeletons.json's frames
  std::string altitude_csv = "t,height_m,tof_cm\n";
  std::string state_log;

  // Video datagrams waiting for their send time (delay and jitter).
  std::mutex send_mutex;
  std::condition_variable send_cv;
  std::multimap<Clock::time_point, std::pair<std::vector<std::uint8_t>, net::UdpEndpoint>> queue;

  double Now() const { return std::chrono::duration<double>(Clock::now() - start).count(); }

  Rigid3d BodyPose() const {
    // Heading, then the tilt into the acceleration (about the body's left and forward axes).
    const Eigen::Quaterniond q = Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(tilt_y, Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(tilt_x, Eigen::Vector3d::UnitX());
    return Rigid3d(q, position);
  }
  Rigid3d CameraPose() const {
    // Camera axes (x right, y down, z forward) in the body's (x forward, y left, z up), pitched
    // down by camera_pitch_deg.
    Eigen::Matrix3d body_from_camera;
    body_from_camera << 0, 0, 1, -1, 0, 0, 0, -1, 0;
    const Eigen::Matrix3d pitch =
        Eigen::AngleAxisd(options.camera_pitch_deg * kDeg, Eigen::Vector3d::UnitY())
            .toRotationMatrix();
    const Rigid3d camera_in_body(pitch * body_from_camera, Eigen::Vector3d(0.03, 0, 0.01));
    return BodyPose() * camera_in_body;
  }

  void Reply(const std::string& text, const net::UdpEndpoint& to) {
    if (!socket->SendTo(text, to).ok()) return;
    std::lock_guard<std::mutex> lock(mutex);
    ++counters.replies;
  }

  Eigen::Vector3d Clamp(Eigen::Vector3d p) const {
    const sim::Room& room = sim->room();
    p.x() = std::clamp(p.x(), kWallMargin, room.width_m - kWallMargin);
    p.y() = std::clamp(p.y(), kWallMargin, room.depth_m - kWallMargin);
    p.z() = std::clamp(p.z(), 0.0, room.height_m - kWallMargin);
    return p;
  }

  int TofCm(double height) {
    if (!flying) return 10;  // it reads 10 on the ground
    std::normal_distribution<double> noise(0.0, options.tof_noise_cm);
    const double tof = height * 100.0 / 1.1 + 10.0 + (options.tof_noise_cm > 0 ? noise(rng) : 0);
    return std::max(10, static_cast<int>(std::lround(tof)));
  }

  // Answers one datagram on the command port (under no lock; takes it as needed).
  void HandleCommand(const std::string& text, const net::UdpEndpoint& from) {
    std::unique_lock<std::mutex> lock(mutex);
    ++counters.commands;
    const double now = Now();
    const bool was_sdk = sdk_mode;
    const auto reply = [&](const std::string& r) {
      lock.unlock();
      Reply(r, from);
    };
    StatusOr<TelloCommand> parsed = ParseTelloCommand(text);
    if (!was_sdk) {
      // Before `command` the Tello answers nothing.
      if (parsed.ok() && parsed->name == "command") {
        sdk_mode = true;
        client = net::UdpEndpoint{from.address, 0};
        last_command = now;
        reply("ok");
      }
      return;
    }
    client = net::UdpEndpoint{from.address, 0};
    last_command = now;
    if (!parsed.ok()) {
      if (parsed.status().code() == StatusCode::kNotFound) {
        const std::string name = text.substr(0, text.find(' '));
        reply("unknown command: " + name.substr(0, 40));
      } else if (parsed.status().message().find("out of range") != std::string::npos) {
        reply("out of range");
      } else {
        reply("error");
      }
      return;
    }
    const TelloCommand& c = *parsed;
    const std::string& n = c.name;
    if (n == "rc") {
      for (int k = 0; k < 4; ++k) rc[static_cast<size_t>(k)] = c.values[static_cast<size_t>(k)];
      return;  // no reply
    }
    if (c.kind == TelloCommand::Kind::kRead) {
      const double h = flying ? position.z() : 0.0;
      std::string value;
      if (n == "battery?")
        value = fmt::format("{}", static_cast<int>(battery));
      else if (n == "speed?")
        value = fmt::format("{:.1f}", speed_cm_s);
      else if (n == "time?")
        value = fmt::format("{}s", static_cast<int>(motor_time));
      else if (n == "height?")
        value = fmt::format("{}dm", static_cast<int>(std::lround(h * 10)));
      else if (n == "tof?")
        value = fmt::format("{}mm", TofCm(h) * 10);
      else if (n == "temp?")
        value = "60~62C";
      else if (n == "attitude?")
        value = fmt::format("pitch:0;roll:0;yaw:{};", TelloYaw());
      else if (n == "baro?")
        value = fmt::format("{:.6f}", 100.0 + h);
      else if (n == "acceleration?")
        value = "agx:0.00;agy:0.00;agz:-1000.00;";
      else if (n == "wifi?")
        value = "90";
      else if (n == "sdk?")
        value = options.sdk == 2 ? "20" : "13";
      else if (n == "sn?")
        value = "0TQEMULATOR0001";
      reply(value);
      return;
    }
    if (n == "command" || n == "keepalive") return reply("ok");
    if (n == "streamon") {
      streaming = true;
      return reply("ok");
    }
    if (n == "streamoff") {
      streaming = false;
      return reply("ok");
    }
    if (n == "emergency") {
      motors = flying = false;
      move.reset();
      velocity.setZero();
      position.z() = 0;
      return reply("ok");
    }
    if (n == "speed") {
      speed_cm_s = c.values[0];
      return reply("ok");
    }
    if (n == "mon" || n == "moff") {
      mission_pad = n == "mon" ? -1 : -2;
      return reply("ok");
    }
    if (n == "wifi" || n == "ap" || n == "port" || n == "mdirection" || n == "setfps" ||
        n == "setbitrate" || n == "setresolution" || n == "downvision" || n == "motoron" ||
        n == "motoroff" || n == "reboot" || n == "throwfly")
      return reply("ok");  // accepted; the emulator's link and camera do not change
    Move m;
    m.reply_to = from;
    if (n == "takeoff") {
      if (flying || battery < 10) return reply(flying ? "error" : "error Low battery");
      motors = flying = true;
      takeoff_z = position.z();
      m.kind = Move::Kind::kTakeoff;
      m.target = Clamp(position + Eigen::Vector3d(0, 0, options.takeoff_height_m));
      move = m;
      return;
    }
    if (!flying) return reply("error Motor stop");
    if (n == "stop") {
      move.reset();
      rc = {0, 0, 0, 0};
      return reply("ok");
    }
    if (n == "land") {
      move.reset();
      m.kind = Move::Kind::kLand;
      m.target = Eigen::Vector3d(position.x(), position.y(), 0);
      move = m;
      return;
    }
    if (move) return reply("error Not joystick");  // one move at a time
    const Eigen::Vector3d forward(std::cos(heading), std::sin(heading), 0);
    const Eigen::Vector3d left(-std::sin(heading), std::cos(heading), 0);
    const double d = c.values.empty() ? 0 : c.values[0] / 100.0;
    m.speed = speed_cm_s / 100.0;
    if (n == "up" || n == "down" || n == "forward" || n == "back" || n == "left" || n == "right") {
      Eigen::Vector3d step = Eigen::Vector3d::Zero();
      if (n == "up") step.z() = d;
      if (n == "down") step.z() = -d;
      if (n == "forward") step = d * forward;
      if (n == "back") step = -d * forward;
      if (n == "left") step = d * left;
      if (n == "right") step = -d * left;
      m.target = Clamp(position + step);
      m.target.z() = std::max(m.target.z(), 0.2);
    } else if (n == "go" || n == "curve") {
      // curve is flown to its end point along a straight line (the emulator's simplification).
      const size_t at = n == "go" ? 0 : 3;
      const Eigen::Vector3d step = c.values[at] / 100.0 * forward +
                                   c.values[at + 1] / 100.0 * left +
                                   Eigen::Vector3d(0, 0, c.values[at + 2] / 100.0);
      m.speed = c.values[n == "go" ? 3 : 6] / 100.0;
      m.target = Clamp(position + step);
      m.target.z() = std::max(m.target.z(), 0.2);
    } else if (n == "cw" || n == "ccw") {
      m.kind = Move::Kind::kTurn;
      m.target_heading = heading + (n == "cw" ? -1 : 1) * c.values[0] * kDeg;
    } else if (n == "flip") {
      m.kind = Move::Kind::kWait;  // flown in place: the emulator does not flip
      m.until = now + 1.0;
    } else {
      return reply("error");
    }
    move = m;
  }

  int TelloYaw() const {
    // The Tello's yaw: degrees clockwise from the take-off heading, in [-180, 180].
    return static_cast<int>(std::lround(-WrapPi(heading - heading0) / kDeg));
  }

  void CommandLoop() {
    std::vector<std::uint8_t> buffer(2048);
    while (!stop) {
      auto got = socket->Receive(buffer, std::chrono::milliseconds(50));
      if (!got.ok()) {
        HM_LOG_WARN("tello emulator: {}", got.status().message());
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        continue;
      }
      if (!got->has_value()) continue;
      const auto& d = **got;
      HandleCommand(std::string(reinterpret_cast<const char*>(buffer.data()), d.size), d.from);
    }
  }

  // One step of the flight (dt seconds); under the lock. Returns a reply to send, if any.
  std::optional<std::pair<std::string, net::UdpEndpoint>> Step(double dt, double now) {
    std::optional<std::pair<std::string, net::UdpEndpoint>> done;
    if (flying && now - last_command > options.auto_land_s &&
        !(move && move->kind == Move::Kind::kLand)) {
      HM_LOG_INFO("tello emulator: no command for {:g} s, landing", options.auto_land_s);
      move = Move{Move::Kind::kLand,
                  Eigen::Vector3d(position.x(), position.y(), 0),
                  0,
                  0,
                  0,
                  client.value_or(net::UdpEndpoint{})};
      move->reply_to.port = 0;  // nobody to answer
    }
    if (motors) {
      motor_time += dt;
      battery = std::max(0.0, battery - options.battery_drain_per_min * dt / 60.0);
      if (battery <= 0 && flying) {
        move = Move{Move::Kind::kLand, Eigen::Vector3d(position.x(), position.y(), 0), 0, 0, 0,
                    net::UdpEndpoint{}};
      }
    }
    Eigen::Vector3d wanted_velocity = Eigen::Vector3d::Zero();
    double wanted_yaw_rate = 0;
    if (move) {
      Move& m = *move;
      if (m.kind == Move::Kind::kTurn) {
        const double left = WrapPi(m.target_heading - heading);
        if (std::abs(left) < 0.5 * kDeg) {
          heading = WrapPi(m.target_heading);
          yaw_rate = 0;
          done = {"ok", m.reply_to};
          move.reset();
        } else {
          wanted_yaw_rate = std::clamp(left / kLag, -kTurnSpeed, kTurnSpeed);
        }
      } else if (m.kind == Move::Kind::kWait) {
        if (now >= m.until) {
          done = {"ok", m.reply_to};
          move.reset();
        }
      } else {
        const double speed = m.kind == Move::Kind::kTranslate ? m.speed : kClimbSpeed;
        const Eigen::Vector3d to = m.target - position;
        if (to.norm() < 0.01) {
          position = m.target;
          velocity.setZero();
          if (m.kind == Move::Kind::kLand) motors = flying = false;
          done = {"ok", m.reply_to};
          move.reset();
        } else {
          wanted_velocity = to / std::max(to.norm(), 1e-9) * std::min(speed, to.norm() / kLag);
        }
      }
    } else if (flying) {
      const Eigen::Vector3d forward(std::cos(heading), std::sin(heading), 0);
      const Eigen::Vector3d left(-std::sin(heading), std::cos(heading), 0);
      wanted_velocity = rc[1] / 100.0 * kMaxHorizontalSpeed * forward -
                        rc[0] / 100.0 * kMaxHorizontalSpeed * left +
                        Eigen::Vector3d(0, 0, rc[2] / 100.0 * kMaxVerticalSpeed);
      wanted_yaw_rate = -rc[3] / 100.0 * kMaxYawRate;
    }
    const double a = 1.0 - std::exp(-dt / kLag);
    const Eigen::Vector3d old_velocity = velocity;
    if (move && move->kind == Move::Kind::kTurn) {
      yaw_rate = wanted_yaw_rate;  // turns and moves are flown exactly, sticks with a lag
      velocity.setZero();
    } else if (move && move->kind != Move::Kind::kWait) {
      velocity = wanted_velocity;
      yaw_rate = 0;
    } else {
      velocity += a * (wanted_velocity - velocity);
      yaw_rate += a * (wanted_yaw_rate - yaw_rate);
    }
    if (!flying && !(move && move->kind == Move::Kind::kTakeoff)) {
      velocity.setZero();
      yaw_rate = 0;
    }
    acceleration = (velocity - old_velocity) / dt;
    {
      const Eigen::Vector3d forward(std::cos(heading), std::sin(heading), 0);
      const Eigen::Vector3d left(-std::sin(heading), std::cos(heading), 0);
      const double want_y = flying ? std::atan2(acceleration.dot(forward), 9.81) : 0.0;
      const double want_x = flying ? -std::atan2(acceleration.dot(left), 9.81) : 0.0;
      const double b = 1.0 - std::exp(-dt / 0.1);  // the attitude follows within 0.1 s
      tilt_y += b * (std::clamp(want_y, -0.35, 0.35) - tilt_y);
      tilt_x += b * (std::clamp(want_x, -0.35, 0.35) - tilt_x);
    }
    position = Clamp(position + velocity * dt);
    if (flying &&
        !(move && (move->kind == Move::Kind::kLand || move->kind == Move::Kind::kTakeoff)))
      position.z() = std::max(position.z(), 0.1);
    heading = WrapPi(heading + yaw_rate * dt);
    return done;
  }

  TelloState State() {
    TelloState s;
    s.sdk = options.sdk;
    s.mid = mission_pad;
    if (mission_pad == -1) s.x_cm = s.y_cm = s.z_cm = -100;
    const Eigen::Matrix3d body_from_world =
        Eigen::AngleAxisd(-heading, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d v = body_from_world * velocity;
    const Eigen::Vector3d acc = body_from_world * acceleration;
    // A multirotor tilts into its acceleration: pitch forward (negative) to speed up.
    // Aviation's signs: pitch positive nose up, roll positive right side down.
    s.pitch_deg = static_cast<int>(std::lround(-tilt_y / kDeg));
    s.roll_deg = static_cast<int>(std::lround(tilt_x / kDeg));
    s.yaw_deg = TelloYaw();
    s.vgx = static_cast<int>(std::lround(v.x() * 10));
    s.vgy = static_cast<int>(std::lround(-v.y() * 10));
    s.vgz = static_cast<int>(std::lround(-v.z() * 10));
    s.templ_c = 60 + static_cast<int>(motor_time / 120);
    s.temph_c = s.templ_c + 2;
    const double height = position.z();
    s.tof_cm = TofCm(height);
    s.h_cm = flying ? static_cast<int>(std::lround((height - takeoff_z) * 100)) : 0;
    s.battery_percent = static_cast<int>(std::ceil(battery));
    s.baro_m = 100.0 + height;
    s.motor_time_s = static_cast<int>(motor_time);
    s.agx = acc.x() / 9.81 * 1000;
    s.agy = -acc.y() / 9.81 * 1000;
    s.agz = -1000.0 - acc.z() / 9.81 * 1000;
    return s;
  }

  void DynamicsLoop() {
    const double dt = 0.01;
    double next_state = 0;
    auto next = Clock::now();
    while (!stop) {
      next += std::chrono::microseconds(10000);
      std::this_thread::sleep_until(next);
      std::optional<std::pair<std::string, net::UdpEndpoint>> reply;
      std::optional<std::pair<std::string, net::UdpEndpoint>> state;
      {
        std::lock_guard<std::mutex> lock(mutex);
        const double now = Now();
        reply = Step(dt, now);
        if (sdk_mode && client && now >= next_state) {
          next_state = now + 1.0 / options.state_rate_hz;
          const TelloState s = State();
          const std::string text = FormatTelloState(s);
          const double wall = SystemClockSeconds();
          altitude_csv +=
              fmt::format("{:.6f},{:.3f},{}\n", wall, TelloTofHeightM(s.tof_cm), s.tof_cm);
          state_log += fmt::format("{:.6f} {}", wall, text.substr(0, text.size() - 2)) + "\n";
          state = {{text, net::UdpEndpoint{client->address, options.state_port}}};
        }
      }
      if (reply && reply->second.port > 0) Reply(reply->first, reply->second);
      if (state) (void)socket->SendTo(state->first, state->second);
    }
  }

  void VideoLoop() {
    sim::SimFrame frame;
    int index = 0;
    const auto interval = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(1.0 / options.scene.fps));
    auto next = Clock::now();
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    std::mt19937 loss_rng(static_cast<unsigned>(options.seed) * 7919u + 1u);
    double last_key = -1e9;
    while (!stop) {
      bool on;
      Rigid3d pose;
      double t;
      net::UdpEndpoint to;
      {
        std::lock_guard<std::mutex> lock(mutex);
        on = streaming && client.has_value() && options.video;
        pose = CameraPose();
        t = Now();
        if (on) to = {client->address, options.video_port};
      }
      if (!on) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        next = Clock::now();
        continue;
      }
      std::this_thread::sleep_until(next);
      next = std::max(next + interval, Clock::now());
      const double wall = SystemClockSeconds();
      const double scene_t = std::min(t, (options.scene.frames - 1) / options.scene.fps);
      if (Status s = sim->RenderView(index, scene_t, pose, &frame); !s.ok()) {
        HM_LOG_ERROR("tello emulator: {}", s.message());
        break;
      }
      if (frame.color.width() != camera.width) {
        ColorImage full(camera.width, camera.height);
        const cv::Mat src(frame.color.height(), frame.color.width(), CV_8UC3, frame.color.data());
        cv::Mat dst(full.height(), full.width(), CV_8UC3, full.data());
        cv::resize(src, dst, dst.size(), 0, 0, cv::INTER_LINEAR);
        frame.color = std::move(full);
      }
      if (!distort_x.empty()) {
        ColorImage lens(frame.color.width(), frame.color.height());
        const cv::Mat src(frame.color.height(), frame.color.width(), CV_8UC3, frame.color.data());
        cv::Mat dst(lens.height(), lens.width(), CV_8UC3, lens.data());
        cv::remap(src, dst, distort_x, distort_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
        frame.color = std::move(lens);
      }
      // A key frame at least every keyframe_interval / fps seconds, however slowly the renderer
      // goes: a decoder that lost a datagram waits for it.
      const bool force_key = wall - last_key >= options.video_keyframe_interval / options.scene.fps;
      bool key = false;
      auto unit = encoder->Encode(frame.color, &key, force_key);
      if (key) last_key = wall;
      if (!unit.ok()) {
        HM_LOG_ERROR("tello emulator: {}", unit.status().message());
        break;
      }
      std::vector<std::uint8_t> stamped = CaptureStampNal({wall, index});
      stamped.insert(stamped.end(), unit->begin(), unit->end());
      const std::vector<std::vector<std::uint8_t>> datagrams = PacketizeAccessUnit(stamped);
      const double delay_ms = options.video_delay_ms + options.video_jitter_ms * uniform(loss_rng);
      const auto when =
          Clock::now() + std::chrono::microseconds(static_cast<std::int64_t>(delay_ms * 1000));
      int dropped = 0;
      {
        std::lock_guard<std::mutex> lock(send_mutex);
        for (const auto& d : datagrams) {
          if (options.video_loss > 0 && uniform(loss_rng) < options.video_loss) {
            ++dropped;
            continue;
          }
          queue.emplace(when, std::make_pair(d, to));
        }
      }
      send_cv.notify_one();
      std::lock_guard<std::mutex> lock(mutex);
      truth.push_back({index, wall, pose, true});
      if (options.scene.people > 0) {
        people_truth.push_back({{"index", index},
                                {"timestamp_s", wall},
                                {"people", sim::PeopleTruthJson(frame.people)}});
      }
      ++counters.frames_sent;
      counters.datagrams_sent += static_cast<int>(datagrams.size()) - dropped;
      counters.datagrams_dropped += dropped;
      ++index;
    }
  }

  void SenderLoop() {
    std::unique_lock<std::mutex> lock(send_mutex);
    while (!stop) {
      if (queue.empty()) {
        send_cv.wait_for(lock, std::chrono::milliseconds(50));
        continue;
      }
      const auto when = queue.begin()->first;
      if (Clock::now() < when) {
        send_cv.wait_until(lock, when);
        continue;
      }
      auto item = std::move(queue.begin()->second);
      queue.erase(queue.begin());
      lock.unlock();
      (void)socket->SendTo(item.first, item.second);
      lock.lock();
    }
  }
};

TelloEmulator::TelloEmulator(const TelloEmulatorOptions& options)
    : impl_(std::make_unique<Impl>(options)) {}

TelloEmulator::~TelloEmulator() { Stop(); }

StatusOr<std::unique_ptr<TelloEmulator>> TelloEmulator::Create(
    const TelloEmulatorOptions& options) {
  HM_RETURN_IF_ERROR(options.Validate());
  auto e = std::unique_ptr<TelloEmulator>(new TelloEmulator(options));
  Impl& m = *e->impl_;
  m.camera = options.scene.Camera();
  sim::SimOptions render = options.scene;
  if (options.render_scale != 1.0) {
    // The same view at a smaller size: pixel centres map exactly (x_small + 0.5 = s (x + 0.5)).
    const double s = options.render_scale;
    render.width = static_cast<int>(std::lround(m.camera.width * s));
    render.height = static_cast<int>(std::lround(m.camera.height * s));
    render.fx = m.camera.fx * render.width / m.camera.width;
    render.fy = m.camera.fy * render.height / m.camera.height;
    render.cx = (m.camera.cx + 0.5) * render.width / m.camera.width - 0.5;
    render.cy = (m.camera.cy + 0.5) * render.height / m.camera.height - 0.5;
  }
  HM_ASSIGN_OR_RETURN(m.sim, sim::Simulator::Create(render));
  H264EncoderOptions video;
  video.width = options.scene.width;
  video.height = options.scene.height;
  video.fps = options.scene.fps;
  video.keyframe_interval = options.video_keyframe_interval;
  video.bit_rate = options.video_bit_rate;
  HM_ASSIGN_OR_RETURN(m.encoder, H264Encoder::Create(video));
  if (std::any_of(options.distortion.begin(), options.distortion.end(),
                  [](double d) { return d != 0; })) {
    const PinholeCamera& c = m.camera;
    const cv::Matx33d k(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
    const cv::Mat d(options.distortion.size(), 1, CV_64F,
                    const_cast<double*>(options.distortion.data()));
    std::vector<cv::Point2f> pixels;
    pixels.reserve(static_cast<size_t>(c.width) * c.height);
    for (int v = 0; v < c.height; ++v) {
      for (int u = 0; u < c.width; ++u)
        pixels.emplace_back(static_cast<float>(u), static_cast<float>(v));
    }
    std::vector<cv::Point2f> ideal;
    cv::undistortPoints(pixels, ideal, k, d, cv::noArray(), k);
    m.distort_x.create(c.height, c.width, CV_32F);
    m.distort_y.create(c.height, c.width, CV_32F);
    for (int v = 0; v < c.height; ++v) {
      for (int u = 0; u < c.width; ++u) {
        const cv::Point2f& p = ideal[static_cast<size_t>(v) * c.width + u];
        m.distort_x.at<float>(v, u) = p.x;
        m.distort_y.at<float>(v, u) = p.y;
      }
    }
  }
  // On the floor where the scene's drone flight starts, facing where its camera looks.
  const Rigid3d first = m.sim->poses().front();
  m.position = m.Clamp(Eigen::Vector3d(first.translation().x(), first.translation().y(), 0));
  const Eigen::Vector3d look = first.RotationMatrix().col(2);
  m.heading = m.heading0 = std::atan2(look.y(), look.x());
  m.battery = options.battery_percent;
  return e;
}

Status TelloEmulator::Start() {
  Impl& m = *impl_;
  if (m.socket) return FailedPreconditionError("tello emulator: already started");
  HM_ASSIGN_OR_RETURN(m.socket, net::UdpSocket::Bind(m.options.address, m.options.command_port));
  m.start = Clock::now();
  m.stop = false;
  m.command_thread = std::thread([&m] { m.CommandLoop(); });
  m.dynamics_thread = std::thread([&m] { m.DynamicsLoop(); });
  m.video_thread = std::thread([&m] { m.VideoLoop(); });
  m.sender_thread = std::thread([&m] { m.SenderLoop(); });
  return Status::Ok();
}

void TelloEmulator::Stop() {
  Impl& m = *impl_;
  m.stop = true;
  if (m.socket) m.socket->Close();
  m.send_cv.notify_all();
  for (std::thread* t :
       {&m.command_thread, &m.dynamics_thread, &m.video_thread, &m.sender_thread}) {
    if (t->joinable()) t->join();
  }
}

int TelloEmulator::command_port() const {
  return impl_->socket ? impl_->socket->port() : impl_->options.command_port;
}

std::string TelloEmulator::CalibrationYaml() const {
  const PinholeCamera& c = impl_->camera;
  const auto& d = impl_->options.distortion;
  return fmt::format(
      "# The Tello emulator's camera (ROS camera_info layout): `hybridmap drone --calib`.\n"
      "image_width: {}\nimage_height: {}\ncamera_name: tello-emulator\n"
      "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [{}, 0.0, {}, 0.0, {}, {}, 0.0, 0.0, 1.0]\n"
      "distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n"
      "  data: [{}, {}, {}, {}, {}]\n",
      c.width, c.height, c.fx, c.cx, c.fy, c.cy, d[0], d[1], d[2], d[3], d[4]);
}

TelloEmulator::Snapshot TelloEmulator::snapshot() const {
  const Impl& m = *impl_;
  std::lock_guard<std::mutex> lock(m.mutex);
  Snapshot s = m.counters;
  s.sdk_mode = m.sdk_mode;
  s.flying = m.flying;
  s.streaming = m.streaming;
  s.world_from_body = m.BodyPose();
  s.height_m = m.position.z();
  s.battery_percent = m.battery;
  return s;
}

Status TelloEmulator::WriteTruth(const std::filesystem::path& dir) const {
  const Impl& m = *impl_;
  std::string tum = "# timestamp tx ty tz qx qy qz qw (world_from_camera; the emulator's truth)\n";
  std::string altitude, states;
  nlohmann::json skeletons = sim::SkeletonsTruthHeader(*m.sim);
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    skeletons["frames"] = m.people_truth;
    for (const EmulatorTruthFrame& f : m.truth) {
      const Eigen::Vector3d t = f.world_from_camera.translation();
      const Eigen::Quaterniond q = f.world_from_camera.rotation();
      tum += fmt::format("{:.6f} {:.6f} {:.6f} {:.6f} {:.9f} {:.9f} {:.9f} {:.9f}\n", f.time_s,
                         t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
    }
    altitude = m.altitude_csv;
    states = m.state_log;
  }
  HM_ASSIGN_OR_RETURN(SequenceWriter writer, SequenceWriter::Create(dir, m.camera, std::nullopt));
  (void)writer;
  HM_RETURN_IF_ERROR(WriteFileAtomic(dir / "trajectory.tum", tum));
  HM_RETURN_IF_ERROR(WriteFileAtomic(dir / "calibration.yaml", CalibrationYaml()));
  HM_RETURN_IF_ERROR(WriteFileAtomic(dir / "altitude.csv", altitude));
  HM_RETURN_IF_ERROR(WriteFileAtomic(dir / "state.log", states));
  HM_RETURN_IF_ERROR(WriteJsonFile(dir / "scene.json", m.sim->SceneJson()));
  if (m.options.scene.people > 0)
    HM_RETURN_IF_ERROR(WriteJsonFile(dir / "skeletons.json", skeletons));
  return WritePly(dir / "static_mesh.ply", m.sim->room().mesh);
}

}  // namespace hybridmap::drone
