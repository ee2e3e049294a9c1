// hybridmap drone and hybridmap tello-emulator: the drone client, and a Tello on loopback.

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "commands.h"
#include "hybridmap/core/config.h"
#include "hybridmap/core/log.h"
#include "hybridmap/drone/drone_client.h"
#include "hybridmap/drone/gamepad.h"
#include "hybridmap/drone/keyboard.h"
#include "hybridmap/drone/tello_emulator.h"
#include "hybridmap/io/file_io.h"
#include "hybridmap/io/text_util.h"
#include "hybridmap/net/native_protocol.h"

#ifndef HYBRIDMAP_DATA_DIR
#define HYBRIDMAP_DATA_DIR "data"
#endif

namespace hybridmap {

namespace {

// "HOST:PORT" or "HOST" (then `default_port`).
Status SplitHostPort(const std::string& text, int default_port, std::string* host, int* port,
                     const char* what) {
  const size_t colon = text.rfind(':');
  *host = text.substr(0, colon);
  *port = default_port;
  if (colon != std::string::npos) {
    const std::string p = text.substr(colon + 1);
    char* end = nullptr;
    const long v = std::strtol(p.c_str(), &end, 10);
    if (p.empty() || *end != 0 || v < 1 || v > 65535)
      return InvalidArgumentError(std::string(what) + " '" + text +
                                  "': the port is not in [1, 65535]");
    *port = static_cast<int>(v);
  }
  if (host->empty()) return InvalidArgumentError(std::string(what) + " '" + text + "' has no host");
  return Status::Ok();
}

// SIGINT/SIGTERM set `stop` (taken by a thread of their own: the others have them blocked).
class StopOnSignal {
 public:
  StopOnSignal() {
    sigemptyset(&signals_);
    sigaddset(&signals_, SIGINT);
    sigaddset(&signals_, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &signals_, nullptr);
    thread_ = std::thread([this] {
      while (!quit_) {
        timespec timeout{0, 100'000'000};
        if (sigtimedwait(&signals_, nullptr, &timeout) > 0) stop = true;
      }
    });
  }
  ~StopOnSignal() {
    quit_ = true;
    thread_.join();
  }
  std::atomic<bool> stop{false};

 private:
  sigset_t signals_;
  std::atomic<bool> quit_{false};
  std::thread thread_;
};

}  // namespace

void AddDroneCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "drone",
      "Fly a DJI Tello (or the emulator): track its video, learn the metric scale from its "
      "altitude, stream scaled frames to a mapping server (docs/drone.md)");
  struct Args {
    drone::DroneClientOptions options;
    std::string server = "127.0.0.1";
    std::string tello = drone::kTelloAddress;
    std::string script;
    bool gamepad = false;
    bool no_server = false;
    bool quiet = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--server", args->server, "mapping server HOST[:PORT] (native protocol)")
      ->capture_default_str();
  cmd->add_flag("--no-server", args->no_server, "fly and record without streaming");
  cmd->add_option("--token", args->options.access_token, "the server's access token");
  cmd->add_option("--tello", args->tello, "the drone ADDRESS[:COMMAND_PORT]")
      ->capture_default_str();
  cmd->add_option("--state-port", args->options.tello.state_port, "local port the state comes to")
      ->capture_default_str();
  cmd->add_option("--video-port", args->options.tello.video_port, "local port the video comes to")
      ->capture_default_str();
  cmd->add_option("--calib", args->options.calibration,
                  "camera calibration: a file (OpenCV, ROS or ORB-SLAM YAML) or a preset")
      ->capture_default_str();
  cmd->add_option("--record", args->options.record_dir,
                  "record the flight as a sequence folder (created)");
  cmd->add_option("--script", args->script,
                  "a timed list of actions ('TIME ACTION' lines; docs/drone.md); without it the "
                  "keyboard flies");
  cmd->add_flag("--gamepad", args->gamepad,
                "fly with a gamepad (SDL2 game controller) as well as the keyboard");
  cmd->add_option("--send-rate", args->options.send_rate_hz, "metric frames streamed per second")
      ->capture_default_str();
  cmd->add_option("--track-scale", args->options.track_scale,
                  "the tracker sees the pictures at this share of their size (0.5: 4x faster)")
      ->capture_default_str();
  cmd->add_option("--people-mask", args->options.people_mask,
                  "people-aware tracking: movenet (no features on the people MoveNet finds) or "
                  "none")
      ->capture_default_str();
  cmd->add_option("--drift", args->options.scale.drift,
                  "in the metric phase: floor (the unit's drift followed by the floor) or none")
      ->capture_default_str();
  cmd->add_flag(
      "--manual-metric", [args](std::int64_t) { args->options.scale.auto_metric = false; },
      "training ends only on the 'metric' action (the paper's), not by itself");
  cmd->add_flag("--quiet,-q", args->quiet, "no status line");
  cmd->callback([args, exit_code] {
    drone::DroneClientOptions options = args->options;
    int server_port = 0;
    if (args->no_server) {
      options.server_host.clear();
    } else if (Status s = SplitHostPort(args->server, net::native::kDefaultPort,
                                        &options.server_host, &server_port, "--server");
               !s.ok()) {
      *exit_code = Fail(s);
      return;
    }
    options.server_port = server_port;
    if (Status s = SplitHostPort(args->tello, drone::kTelloCommandPort, &options.tello.address,
                                 &options.tello.command_port, "--tello");
        !s.ok()) {
      *exit_code = Fail(s);
      return;
    }
    std::vector<drone::ScriptStep> script;
    if (!args->script.empty()) {
      StatusOr<std::string> text = io_internal::ReadTextFile(args->script);
      if (!text.ok()) {
        *exit_code = Fail(text.status());
        return;
      }
      StatusOr<std::vector<drone::ScriptStep>> steps =
          drone::ParseFlightScript(*text, "'" + args->script + "'");
      if (!steps.ok()) {
        *exit_code = Fail(steps.status());
        return;
      }
      script = std::move(*steps);
    }
    StopOnSignal signals;
    // The controls first (a missing terminal or gamepad fails before the drone is touched);
    // what they post before the client is connected is dropped.
    std::atomic<drone::DroneClient*> target{nullptr};
    auto post = [&target](const std::string& a) {
      if (drone::DroneClient* c = target.load()) c->Post(a);
    };
    std::unique_ptr<drone::KeyboardControl> keyboard;
    if (args->script.empty()) {
      StatusOr<std::unique_ptr<drone::KeyboardControl>> k = drone::KeyboardControl::Start(post);
      if (!k.ok()) {
        *exit_code = Fail(k.status().WithContext("keyboard control (or give --script)"));
        return;
      }
      keyboard = std::move(*k);
      std::fprintf(stderr, "%s\n", drone::KeyboardControl::Help().c_str());
    }
    std::unique_ptr<drone::GamepadControl> gamepad;
    if (args->gamepad) {
      StatusOr<std::unique_ptr<drone::GamepadControl>> g = drone::GamepadControl::Start(post);
      if (!g.ok()) {
        *exit_code = Fail(g.status().WithContext("--gamepad"));
        return;
      }
      gamepad = std::move(*g);
      std::fprintf(stderr, "%s: %s\n", gamepad->name().c_str(),
                   drone::GamepadControl::Help().c_str());
    }
    StatusOr<std::unique_ptr<drone::DroneClient>> client = drone::DroneClient::Connect(options);
    if (!client.ok()) {
      *exit_code = Fail(client.status());
      return;
    }
    target = client->get();
    const bool tty = isatty(STDERR_FILENO) != 0;
    const bool quiet = args->quiet;
    double last_print = 0;
    auto status = [&](const drone::DroneStatus& s) {
      if (quiet) return;
      const double now =
          std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
              .count();
      if (now - last_print < (tty ? 0.2 : 2.0)) return;
      last_print = now;
      std::string scale = "scale ?";
      if (s.scale)
        scale = fmt::format("scale {:.4f} m/unit +-{:.1f} %", *s.scale, 100 * *s.scale_sigma);
      const std::string line = fmt::format(
          "{} | battery {} % | height {:.2f} m | {} | tracking {} ({:.2f}) | {:.1f} fps | sent "
          "{}, queued {}, dropped {}{}",
          drone::FlightPhaseName(s.phase), s.battery_percent, s.height_m, scale, s.tracking,
          s.quality, s.fps, s.sent, s.queued, s.dropped,
          s.phase == drone::FlightPhase::kMetric || s.missing.empty() ? ""
                                                                      : " | needs " + s.missing);
      if (tty) {
        std::fprintf(stderr, "\r%-150s", line.c_str());
      } else {
        std::fprintf(stderr, "%s\n", line.c_str());
      }
    };
    StatusOr<drone::DroneFlightReport> r = (*client)->Fly(script, status, &signals.stop);
    keyboard.reset();
    gamepad.reset();
    target = nullptr;
    if (tty && !quiet) std::fprintf(stderr, "\n");
    if (!r.ok()) {
      *exit_code = Fail(r.status());
      return;
    }
    std::fprintf(
        stderr,
        "flew %.1f s: %d pictures (%d damaged, not streamed), %d tracked, phase %s; sent %d "
        "frames (%d queued, %d dropped, %d rejected by the server)\n",
        r->seconds, r->pictures, r->damaged, r->tracked,
        std::string(drone::FlightPhaseName(r->phase)).c_str(), r->sent, r->queued, r->dropped,
        r->rejected);
    if (r->fit)
      std::fprintf(stderr, "scale %.4f m per tracker unit (sigma %.2f %%)%s\n", r->fit->scale,
                   100 * r->fit->scale_sigma, r->fit->determined ? "" : ", not determined");
    if (!r->landing_reason.empty())
      std::fprintf(stderr, "landed by itself: %s\n", r->landing_reason.c_str());
    if (!r->stream_error.empty())
      std::fprintf(stderr, "streaming stopped: %s\n", r->stream_error.c_str());
    *exit_code = r->stream_error.empty() ? 0 : 1;
  });
}

void AddTelloEmulatorCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "tello-emulator",
      "A DJI Tello on this machine: the SDK on UDP, simple flight dynamics, the state, and H.264 "
      "video of a sim scene with walking people (docs/drone.md); Ctrl-C stops");
  struct Args {
    drone::TelloEmulatorOptions options;
    std::string size;
    std::string truth;
    std::string config_file;
    std::vector<std::string> overrides;
    double duration_s = 0;
    bool no_distortion = false;
    bool quiet = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--address", args->options.address, "address the command port listens on")
      ->capture_default_str();
  cmd->add_option("--port", args->options.command_port, "command port")->capture_default_str();
  cmd->add_option("--state-port", args->options.state_port, "the client's state port")
      ->capture_default_str();
  cmd->add_option("--video-port", args->options.video_port, "the client's video port")
      ->capture_default_str();
  cmd->add_option("--sdk", args->options.sdk, "state strings of SDK 1 (1.3) or 2 (2.0)")
      ->capture_default_str();
  cmd->add_option("--people", args->options.scene.people, "people walking in the scene")
      ->capture_default_str();
  cmd->add_option("--seed", args->options.scene.seed, "the scene's seed")->capture_default_str();
  cmd->add_option("--size", args->size, "video size WxH (default 960x720, the Tello's)");
  cmd->add_option("--fps", args->options.scene.fps, "video frames per second (at most)")
      ->capture_default_str();
  cmd->add_option("--loss", args->options.video_loss, "share of video datagrams dropped")
      ->capture_default_str();
  cmd->add_option("--delay", args->options.video_delay_ms, "video delay (ms)")
      ->capture_default_str();
  cmd->add_option("--jitter", args->options.video_jitter_ms, "video jitter (ms, uniform)")
      ->capture_default_str();
  cmd->add_flag("--no-distortion", args->no_distortion, "a pinhole lens (no distortion)");
  cmd->add_option("--render-scale", args->options.render_scale,
                  "render at this share of the video size, scaled up (0.5: 4x faster)")
      ->capture_default_str();
  cmd->add_option("--truth", args->truth,
                  "write the ground truth here on exit (poses, altitude, states, calibration)");
  cmd->add_option("--duration", args->duration_s, "stop after this many seconds (0 = Ctrl-C)")
      ->capture_default_str();
  cmd->add_option("--config,-c", args->config_file, "YAML file of sim scene keys");
  cmd->add_option("--set", args->overrides, "override a sim scene key: --set room.width_m=6");
  cmd->add_flag("--quiet,-q", args->quiet, "no status line");
  cmd->callback([cmd, args, exit_code] {
    drone::TelloEmulatorOptions options = args->options;
    sim::SimOptions& scene = options.scene;
    const sim::SimOptions flags = scene;
    scene.body_model_dir = std::string(HYBRIDMAP_DATA_DIR) + "/body-model";
    scene.mocap_dir = std::string(HYBRIDMAP_DATA_DIR) + "/cmu-mocap";
    if (Status s = config::LoadFileAndOverrides(args->config_file, args->overrides, &scene);
        !s.ok()) {
      *exit_code = Fail(s);
      return;
    }
    if (cmd->count("--people") > 0) scene.people = flags.people;
    if (cmd->count("--seed") > 0) scene.seed = flags.seed;
    if (cmd->count("--fps") > 0) scene.fps = flags.fps;
    if (!args->size.empty()) {
      int w = 0, h = 0;
      char tail = 0;
      if (std::sscanf(args->size.c_str(), "%dx%d%c", &w, &h, &tail) != 2) {
        *exit_code = Fail(InvalidArgumentError("--size '" + args->size + "' is not WxH"));
        return;
      }
      scene.width = w;
      scene.height = h;
    }
    if (args->no_distortion) options.distortion = {0, 0, 0, 0, 0};
    if (args->duration_s > 0) scene.frames = static_cast<int>(scene.fps * (args->duration_s + 5));
    StopOnSignal signals;
    StatusOr<std::unique_ptr<drone::TelloEmulator>> e = drone::TelloEmulator::Create(options);
    if (!e.ok()) {
      *exit_code = Fail(e.status());
      return;
    }
    if (Status s = (*e)->Start(); !s.ok()) {
      *exit_code = Fail(s);
      return;
    }
    if (!args->truth.empty()) {
      // The camera's calibration first, for `drone --calib` (the truth follows on exit).
      std::error_code ec;
      std::filesystem::create_directories(args->truth, ec);
      const std::string calib = (std::filesystem::path(args->truth) / "calibration.yaml").string();
      if (Status s = WriteFileAtomic(calib, (*e)->CalibrationYaml()); !s.ok()) {
        *exit_code = Fail(s);
        return;
      }
      std::fprintf(stderr, "its camera: %s\n", calib.c_str());
    }
    std::fprintf(stderr,
                 "tello emulator on %s:%d (state to :%d, video to :%d, %dx%d at %g fps); "
                 "Ctrl-C stops\n",
                 options.address.c_str(), (*e)->command_port(), options.state_port,
                 options.video_port, scene.width, scene.height, scene.fps);
    const auto start = std::chrono::steady_clock::now();
    while (!signals.stop) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      const double t =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (args->duration_s > 0 && t >= args->duration_s) break;
      if (!args->quiet && static_cast<int>(t * 5) % 10 == 0) {
        const auto s = (*e)->snapshot();
        std::fprintf(stderr,
                     "%s, %s, height %.2f m, battery %.0f %%, %d commands, %d frames sent\n",
                     s.sdk_mode ? "SDK mode" : "waiting for 'command'",
                     s.flying ? "flying" : "on the ground", s.height_m, s.battery_percent,
                     s.commands, s.frames_sent);
      }
    }
    (*e)->Stop();
    if (!args->truth.empty()) {
      if (Status s = (*e)->WriteTruth(args->truth); !s.ok()) {
        *exit_code = Fail(s);
        return;
      }
      std::fprintf(stderr, "ground truth in %s\n", args->truth.c_str());
    }
    *exit_code = 0;
  });
}

}  // namespace hybridmap
