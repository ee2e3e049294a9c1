#pragma once
/// A Tello on loopback: speaks the SDK's text protocol on its command port as the drone does
/// (tello_protocol.h), flies simple dynamics, streams the state at 10 Hz and, after `streamon`,
/// H.264 video of a `sim` scene with walking people, rendered from where it flies. So that the
/// drone client, and any other Tello SDK client, can be tested without hardware.
///
/// - Commands: `command` enters SDK mode (nothing is answered before it); every command of the
///   SDK 1.3/2.0 guides is checked for its arguments ("out of range", "unknown command: ...",
///   "error Motor stop" for a move on the ground) and answered as the Tello does: control and
///   set commands with `ok` when done (a move when it has been flown), reads with their value,
///   `rc` never. It lands by itself after `auto_land_s` without a command.
/// - Dynamics: the body's velocity follows the `rc` sticks (or the move being flown) with a
///   first-order lag, within the Tello's limits; take-off climbs to `takeoff_height_m`; walls,
///   floor and ceiling stop it. The body leans into its acceleration as a multirotor does
///   (and the camera with it); the camera looks forward, `camera_pitch_deg` down.
/// - State (to the client's address, `state_port`): attitude (pitch positive nose up, roll
///   positive right side down, yaw clockwise from the take-off heading), velocities, temperatures,
///   the time-of-flight height through the Tello's sensor model (whole cm of height / 1.1 + 10,
///   noise), `h`, battery (draining while the motors run), barometer, motor time, acceleration.
/// - Video (to `video_port`): the scene rendered at the drone's camera pose and the wall-clock
///   time (as fast as the renderer allows up to the scene's fps), encoded to H.264 and sent in
///   1460-byte datagrams; optional datagram loss, delay and jitter.
/// - Truth: every frame's time and camera pose, the altitude stream it sent, the people.
/// Runs on its own threads from Start() to Stop().

#include <array>
#include <atomic>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/core/transform.h"
#include "hybridmap/sim/simulator.h"

namespace hybridmap::drone {

struct TelloEmulatorOptions {
  /// Where the command port listens; 0 picks a free port (tests).
  std::string address = "127.0.0.1";
  int command_port = 8889;
  /// The client's ports the state and video go to (at the address commands come from).
  int state_port = 8890;
  int video_port = 11111;
  /// State strings of SDK 1 (1.3) or 2 (2.0, with the mission-pad fields).
  int sdk = 2;
  double state_rate_hz = 10;
  double auto_land_s = 15;
  double takeoff_height_m = 0.8;
  double camera_pitch_deg = 6;
  /// The lens's distortion (OpenCV's k1, k2, p1, p2, k3) put on every rendered picture; the
  /// default is the Tello calibration's (config/cameras/tello.yaml), so that a client
  /// undistorting with `--calib tello` sees a pinhole camera. All zero: none.
  std::array<double, 5> distortion{-0.033458, 0.105152, 0.001256, -0.006647, 0.0};
  /// Battery at the start (%) and its drain while the motors run (% per minute).
  double battery_percent = 100;
  double battery_drain_per_min = 7;
  /// The time-of-flight sensor's noise (cm, before rounding).
  double tof_noise_cm = 1.0;
  /// Link impairments of the video: the share of datagrams dropped, a fixed delay and a
  /// uniform jitter (ms) per frame.
  double video_loss = 0;
  double video_delay_ms = 0;
  double video_jitter_ms = 0;
  /// The scene is rendered at this share of the video's size and scaled up to it (0.5: four
  /// times faster; the CPU renderer is what limits the emulator's frame rate).
  double render_scale = 1.0;
  /// False: `streamon` is answered but no video ever comes (a broken camera, for tests).
  bool video = true;
  /// A key frame every this many frames, and at least every this many over the scene's fps in
  /// seconds (1 s by default) when the renderer is slower than that.
  int video_keyframe_interval = 30;
  int video_bit_rate = 3'000'000;
  int seed = 1;
  /// The scene: room, people, image size (960x720 by default, the Tello's), fps, intrinsics.
  /// Its `frames` / `fps` is how long people walk; the emulator's session may not last longer.
  sim::SimOptions scene;

  TelloEmulatorOptions();
  Status Validate() const;
};

/// What the emulator knows the truth to be, for evaluation.
struct EmulatorTruthFrame {
  int index = 0;
  double time_s = 0;  // seconds on the system clock (as the client's receipt times)
  Rigid3d world_from_camera;
  bool sent = false;  // false: rendered before `streamon` (never the case today) or dropped
};

class TelloEmulator {
 public:
  static StatusOr<std::unique_ptr<TelloEmulator>> Create(const TelloEmulatorOptions& options);
  ~TelloEmulator();
  /// Binds the command port and starts the threads.
  Status Start();
  /// Stops the threads (idempotent).
  void Stop();
  int command_port() const;
  /// The camera's calibration as a ROS camera_info YAML file (what `drone --calib` reads):
  /// the scene's intrinsics and `distortion`.
  std::string CalibrationYaml() const;
  /// Writes the truth to `dir` (created): trajectory.tum (world_from_camera of every video
  /// frame sent, system-clock seconds), altitude.csv (t, height_m, tof_cm as sent),
  /// state.log (every state string with its time), calib.json (the pinhole camera rendered),
  /// calibration.yaml (CalibrationYaml), scene.json, static_mesh.ply, and with people
  /// skeletons.json (as `sim` writes it; "index" the frame number the client sends as the
  /// frame's index, so eval-skeletons pairs a server's skeletons.jsonl with it).
  Status WriteTruth(const std::filesystem::path& dir) const;

  // For tests and the CLI's status line.
  struct Snapshot {
    bool sdk_mode = false, flying = false, streaming = false;
    Rigid3d world_from_body;  // body: x forward, y left, z up
    double height_m = 0, battery_percent = 0;
    int commands = 0, replies = 0, frames_sent = 0, datagrams_sent = 0, datagrams_dropped = 0;
  };
  Snapshot snapshot() const;

 private:
  explicit TelloEmulator(const TelloEmulatorOptions& options);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hybridmap::drone
