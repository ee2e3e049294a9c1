// Server bench: replay a sequence at a fixed rate (default 30 fps) into an in-process mapping
// server over loopback on this machine's cores, and report input rate, mapping rate, end-to-end
// latency (receipt to fused) and queue drops, for the live strategy (replace_random) and the
// lossless one (wait).
//
//   build/hybridmap sim --output out/bench-sim --frames 300 --people 3 -q
//   build/bench/server_bench --input out/bench-sim [--fps 30] [--frames N] [--no-depth]
//   [--skeletons] [--preset NAME] [--set key=value ...]
//
// --skeletons is people.detector=movenet; --preset and --set configure the sessions' pipeline as
// `serve` does (e.g. --preset people: MoveNet + BlazePose, the people masker, the free space).

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "hybridmap/client/replay.h"
#include "hybridmap/core/log.h"
#include "hybridmap/server/mapping_server.h"
#include "hybridmap/server/presets.h"

namespace hm = hybridmap;

int main(int argc, char** argv) {
  std::string input = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/hololens-000-subset";
  double fps = 30;
  int frames = 0;
  bool depth = true;
  bool skeletons = false;
  std::string preset;
  std::vector<std::string> overrides;
  const char* usage =
      "usage: server_bench [--input DIR] [--fps F] [--frames N] [--no-depth] [--skeletons] "
      "[--preset NAME] [--set key=value ...]\n";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--no-depth") {
      depth = false;
      continue;
    }
    if (a == "--skeletons") {
      skeletons = true;
      continue;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "%s", usage);
      return 2;
    }
    ++i;
    if (a == "--input") {
      input = argv[i];
    } else if (a == "--fps") {
      fps = std::atof(argv[i]);
    } else if (a == "--frames") {
      frames = std::atoi(argv[i]);
    } else if (a == "--preset") {
      preset = argv[i];
    } else if (a == "--set") {
      overrides.push_back(argv[i]);
    } else {
      std::fprintf(stderr, "%s", usage);
      return 2;
    }
  }
  (void)hm::SetLogLevel("warn");
  auto source = hm::OpenSequence(input);
  if (!source.ok()) {
    std::fprintf(stderr, "%s\n", source.status().ToString().c_str());
    return 1;
  }
  std::printf(
      "server bench: %s (%d frames), replayed at %.0f fps over loopback, native protocol, %s\n",
      (*source)->name().c_str(),
      frames > 0 ? std::min(frames, (*source)->size()) : (*source)->size(), fps,
      depth ? "with sensor depth" : "colour only (the server runs multi-view stereo)");
  std::printf(
      "| queue strategy | frames sent | input fps | mapping Hz | fused | dropped | mean latency ms "
      "| p95 latency ms | skeleton Hz | frames detected once for both workers |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  for (const std::string strategy : {"replace_random", "wait"}) {
    const auto out =
        std::filesystem::temp_directory_path() / ("hybridmap_server_bench_" + strategy);
    std::filesystem::remove_all(out);
    hm::ServeConfig config;
    config.native_port = 0;
    config.legacy_port = -1;
    config.output_dir = out.string();
    config.pool_full_strategy = strategy;
    if (skeletons) config.people.detector = "movenet";
    if (const hm::Status configured =
            hm::LoadPresetFileAndOverrides(preset, "", overrides, &config);
        !configured.ok()) {
      std::fprintf(stderr, "%s\n", configured.ToString().c_str());
      return 2;
    }
    auto server = hm::MappingServer::Start(config);
    if (!server.ok()) {
      std::fprintf(stderr, "%s\n", server.status().ToString().c_str());
      return 1;
    }
    hm::ReplayOptions options;
    options.port = (*server)->native_port();
    options.rate = "fps";
    options.fps = fps;
    options.max_frames = frames;
    options.send_depth = depth;
    options.gravity_aligned = true;
    auto result = hm::Replay(**source, options);
    if (!result.ok()) {
      std::fprintf(stderr, "%s\n", result.status().ToString().c_str());
      return 1;
    }
    const hm::SessionStats s = (*server)->Sessions().at(0);
    (*server)->Shutdown();
    std::printf("| %s | %d | %.1f | %.1f | %llu | %llu | %.0f | %.0f | %.1f | %llu |\n",
                strategy.c_str(), result->frames_sent, result->frames_sent / result->elapsed_s,
                s.mapping_hz, static_cast<unsigned long long>(s.fused),
                static_cast<unsigned long long>(s.queue.discarded + s.queue.replaced),
                s.mean_latency_ms, s.p95_latency_ms, s.skeleton_hz,
                static_cast<unsigned long long>(s.detections_shared));
    std::fflush(stdout);
    std::filesystem::remove_all(out);
  }
  return 0;
}
