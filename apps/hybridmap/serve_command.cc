// hybridmap serve / hybridmap replay: the mapping server and a client that streams a sequence.

#include <pthread.h>
#include <signal.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "hybridmap/client/replay.h"
#include "hybridmap/core/config.h"
#include "hybridmap/core/log.h"
#include "hybridmap/io/sequence.h"
#include "hybridmap/server/detector_service.h"
#include "hybridmap/server/mapping_server.h"
#include "hybridmap/server/presets.h"

namespace hybridmap {

void AddServeCommand(CLI::App& app, int* exit_code) {
  auto* cmd =
      app.add_subcommand("serve",
                         "Run the mapping server: clients stream frames (native or original "
                         "protocol), each session fuses its map; Ctrl-C saves and stops");
  struct Args {
    std::string preset;
    std::string config_file;
    std::vector<std::string> overrides;
    std::string output = "out/serve";
    int native_port = net::native::kDefaultPort;
    int legacy_port = 7851;
    std::string listen = "127.0.0.1";
    std::string token;
    std::string strategy = "replace_random";
    double duration_s = 0;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--preset", args->preset, "a preset (listed below), applied first");
  cmd->add_option("--config,-c", args->config_file,
                  "YAML config file (keys listed below), applied after the preset");
  cmd->add_option("--set", args->overrides,
                  "override a config key (repeatable), after the config file; the flags here go "
                  "last");
  cmd->add_option("--output,-o", args->output, "output folder (one sub-folder per session)")
      ->capture_default_str();
  cmd->add_option("--port", args->native_port, "native protocol port (0 = any free, -1 = off)")
      ->capture_default_str();
  cmd->add_option("--legacy-port", args->legacy_port, "original system's protocol port (-1 = off)")
      ->capture_default_str();
  cmd->add_option("--listen", args->listen, "address to listen on")->capture_default_str();
  cmd->add_option("--token", args->token, "access token native clients must send");
  cmd->add_option("--queue", args->strategy,
                  "full-queue strategy: replace_random, discard, wait, grow")
      ->capture_default_str();
  cmd->add_option("--duration", args->duration_s,
                  "stop (and save) after this many seconds; 0 = until SIGINT/SIGTERM")
      ->capture_default_str();
  cmd->footer("SIGUSR1 saves every session's outputs and goes on.\nPresets (--preset):\n" +
              DescribePresets() + "Config keys (defaults; docs/config.md):\n" +
              config::Describe(ServeConfig()));
  cmd->callback([cmd, args, exit_code] {
    ServeConfig config;
    if (Status s =
            LoadPresetFileAndOverrides(args->preset, args->config_file, args->overrides, &config);
        !s.ok()) {
      *exit_code = Fail(s);
      return;
    }
    // The command's flags go last, over the config file, but only those given (their defaults
    // are the config's own).
    const auto given = [&](const char* flag) { return cmd->get_option(flag)->count() > 0; };
    if (given("--output")) config.output_dir = args->output;
    if (given("--port")) config.native_port = args->native_port;
    if (given("--legacy-port")) config.legacy_port = args->legacy_port;
    if (given("--listen")) config.listen_address = args->listen;
    if (given("--token")) config.access_token = args->token;
    if (given("--queue")) config.pool_full_strategy = args->strategy;
    // Signals are taken synchronously by this thread; every server thread inherits the mask.
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGTERM);
    sigaddset(&signals, SIGUSR1);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);
    StatusOr<std::unique_ptr<MappingServer>> server = MappingServer::Start(config);
    if (!server.ok()) {
      *exit_code = Fail(server.status());
      return;
    }
    std::fprintf(stderr,
                 "serving: native port %d, original protocol port %d; Ctrl-C to save and stop\n",
                 (*server)->native_port(), (*server)->legacy_port());
    for (;;) {
      int signal = 0;
      if (args->duration_s > 0) {
        timespec timeout{
            static_cast<time_t>(args->duration_s),
            static_cast<long>((args->duration_s - static_cast<time_t>(args->duration_s)) * 1e9)};
        signal = sigtimedwait(&signals, nullptr, &timeout);
        if (signal < 0) break;  // the duration is over
      } else if (sigwait(&signals, &signal) != 0) {
        break;
      }
      if (signal == SIGUSR1) {
        if (const Status s = (*server)->SaveAll(); s.ok()) HM_LOG_INFO("saved on SIGUSR1");
        continue;
      }
      break;
    }
    (*server)->Shutdown();
    const std::vector<std::string> failures = (*server)->SaveFailures();
    for (const std::string& f : failures) std::fprintf(stderr, "saving failed: %s\n", f.c_str());
    std::fprintf(stderr, "outputs in %s\n", config.output_dir.c_str());
    *exit_code = failures.empty() ? 0 : 1;
  });
}

void AddDetectServeCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "detect-serve",
      "Serve a skeleton detector to other processes (the remote detector conversation of "
      "docs/protocol.md); Ctrl-C stops");
  struct Args {
    std::string config_file;
    std::vector<std::string> overrides;
    int port = 7870;
    std::string listen = "127.0.0.1";
    std::string token;
    std::string detector = "movenet";
    double duration_s = 0;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--config,-c", args->config_file, "YAML config file (keys listed below)");
  cmd->add_option("--set", args->overrides, "override a config key (repeatable)");
  cmd->add_option("--port", args->port, "port (0 = any free)")->capture_default_str();
  cmd->add_option("--listen", args->listen, "address to listen on")->capture_default_str();
  cmd->add_option("--token", args->token, "access token clients must send");
  cmd->add_option("--detector", args->detector, "detector served: movenet or movenet_blazepose")
      ->capture_default_str();
  cmd->add_option("--duration", args->duration_s,
                  "stop after this many seconds; 0 = until SIGINT/SIGTERM")
      ->capture_default_str();
  cmd->footer("Config keys (defaults):\n" + config::Describe(DetectorServiceConfig()));
  cmd->callback([cmd, args, exit_code] {
    DetectorServiceConfig config;
    config.port = args->port;
    config.detector.type = args->detector;
    if (Status s = config::LoadFileAndOverrides(args->config_file, args->overrides, &config);
        !s.ok()) {
      *exit_code = Fail(s);
      return;
    }
    // The flags given go over the config file.
    const auto given = [&](const char* flag) { return cmd->get_option(flag)->count() > 0; };
    if (given("--port")) config.port = args->port;
    if (given("--listen")) config.listen_address = args->listen;
    if (given("--token")) config.access_token = args->token;
    if (given("--detector")) config.detector.type = args->detector;
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);
    StatusOr<std::unique_ptr<DetectorService>> service = DetectorService::Start(config);
    if (!service.ok()) {
      *exit_code = Fail(service.status());
      return;
    }
    std::fprintf(stderr, "serving detector %s on %s port %d; Ctrl-C stops\n",
                 config.detector.type.c_str(), config.listen_address.c_str(), (*service)->port());
    int signal = 0;
    if (args->duration_s > 0) {
      timespec timeout{
          static_cast<time_t>(args->duration_s),
          static_cast<long>((args->duration_s - static_cast<time_t>(args->duration_s)) * 1e9)};
      signal = sigtimedwait(&signals, nullptr, &timeout);
    } else {
      (void)sigwait(&signals, &signal);
    }
    (*service)->Shutdown();
    const DetectorServiceStats st = (*service)->Stats();
    std::fprintf(stderr, "served %llu requests from %llu clients (%llu closed for errors)\n",
                 static_cast<unsigned long long>(st.requests),
                 static_cast<unsigned long long>(st.clients),
                 static_cast<unsigned long long>(st.closed_for_errors));
    *exit_code = 0;
  });
}

void AddReplayCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "replay", "Stream a sequence to a mapping server (native or original protocol)");
  auto input = std::make_shared<std::string>();
  auto format = std::make_shared<std::string>("auto");
  auto options = std::make_shared<ReplayOptions>();
  auto no_depth = std::make_shared<bool>(false);
  auto quiet = std::make_shared<bool>(false);
  cmd->add_option("--input,-i", *input, "sequence folder")->required();
  cmd->add_option("--format", *format, "sequence layout: auto, hybridmap, tum, scannet, dvmvs")
      ->capture_default_str();
  cmd->add_option("--host", options->host, "server address")->capture_default_str();
  cmd->add_option("--port", options->port, "server port")->capture_default_str();
  cmd->add_option("--protocol", options->protocol, "native or original")->capture_default_str();
  cmd->add_option("--rate", options->rate,
                  "acked (as fast as acknowledged), fps, or recorded (the timestamps)")
      ->capture_default_str();
  cmd->add_option("--fps", options->fps, "frames per second with --rate fps")
      ->capture_default_str();
  cmd->add_flag("--no-depth", *no_depth, "send colour and poses only (a monocular client)");
  cmd->add_flag("--gravity-aligned", options->gravity_aligned,
                "the sequence's world z is up and z = 0 the floor (sim sequences)");
  cmd->add_option("--first", options->first_frame, "first frame position")->capture_default_str();
  cmd->add_option("--frames", options->max_frames, "at most this many frames (0 = all)")
      ->capture_default_str();
  cmd->add_option("--stride", options->frame_stride, "every n-th frame")->capture_default_str();
  cmd->add_option("--in-flight", options->max_in_flight, "frames sent before an ack (native)")
      ->capture_default_str();
  cmd->add_option("--token", options->access_token, "access token");
  cmd->add_option("--jpeg-quality", options->jpeg_quality,
                  "JPEG quality of the colour sent (0: raw BGR, lossless; native protocol)")
      ->capture_default_str();
  cmd->add_option("--name", options->client_name, "client name shown by the server")
      ->capture_default_str();
  cmd->add_flag("--quiet,-q", *quiet, "no progress output");
  cmd->callback([=] {
    options->send_depth = !*no_depth;
    StatusOr<SequenceFormat> f = ParseSequenceFormat(*format);
    if (!f.ok()) {
      *exit_code = Fail(f.status());
      return;
    }
    StatusOr<std::unique_ptr<FrameSource>> source = OpenSequence(*input, *f);
    if (!source.ok()) {
      *exit_code = Fail(source.status());
      return;
    }
    auto progress = [&](int sent, int total) {
      if (!*quiet && (sent == total || sent % 10 == 0))
        std::fprintf(stderr, "sent %d/%d frames\n", sent, total);
    };
    StatusOr<ReplayResult> r = Replay(**source, *options, progress);
    if (!r.ok()) {
      *exit_code = Fail(r.status());
      return;
    }
    std::fprintf(stderr, "sent %d frames in %.2f s (%.1f fps): %d queued, %d dropped, %d rejected",
                 r->frames_sent, r->elapsed_s, r->frames_sent / std::max(r->elapsed_s, 1e-9),
                 r->frames_queued, r->frames_dropped, r->frames_rejected);
    if (options->protocol == "native") {
      std::fprintf(stderr, "; the server fused %llu and rejected %llu (session %llu)",
                   static_cast<unsigned long long>(r->server_fused),
                   static_cast<unsigned long long>(r->server_rejected),
                   static_cast<unsigned long long>(r->session_id));
    }
    std::fprintf(stderr, "\n");
    *exit_code = 0;
  });
}

}  // namespace hybridmap
