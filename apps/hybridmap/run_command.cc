// hybridmap run: fuse a posed RGB-D sequence.

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "hybridmap/core/config.h"
#include "hybridmap/core/log.h"
#include "hybridmap/io/sequence.h"
#include "hybridmap/server/offline_run.h"
#include "hybridmap/server/presets.h"
#include "tracking_cli.h"

#ifndef HYBRIDMAP_DEFAULT_INPUT
#define HYBRIDMAP_DEFAULT_INPUT ""
#endif

namespace hybridmap {
namespace {

/// A progress bar on a terminal, or a line every 10 % otherwise.
class ProgressPrinter {
 public:
  explicit ProgressPrinter(bool quiet) : quiet_(quiet), tty_(isatty(STDERR_FILENO) != 0) {}
  void operator()(const RunProgress& p) {
    if (quiet_ || p.total == 0) return;
    const double fps = p.done / std::max(p.elapsed_s, 1e-9);
    if (tty_) {
      const int width = 30, filled = width * p.done / p.total;
      std::fprintf(stderr, "\r[%s%s] %d/%d frames, %.1f fps", std::string(filled, '#').c_str(),
                   std::string(width - filled, '.').c_str(), p.done, p.total, fps);
      if (p.done == p.total) std::fprintf(stderr, "\n");
    } else if (p.done == p.total || p.done * 10 / p.total != (p.done - 1) * 10 / p.total) {
      std::fprintf(stderr, "fused %d/%d frames (%.1f fps)\n", p.done, p.total, fps);
    }
  }

 private:
  bool quiet_;
  bool tty_;
};

}  // namespace

void AddRunCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "run", "Fuse a posed RGB-D sequence into a coloured TSDF mesh and an occupancy octree");
  struct Args {
    std::string input = HYBRIDMAP_DEFAULT_INPUT;
    std::string output = "out/run";
    std::string preset;
    std::string config_file;
    std::vector<std::string> overrides;
    int frames = -1;
    int stride = -1;
    std::string depth;
    bool quiet = false;
    InputArgs in;
    std::string poses = "input";
    TrackingArgs tracking;
    bool unscaled = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--input,-i", args->input,
                  "sequence folder (hybridmap, tum, scannet or dvmvs layout), folder of images, or "
                  "video file")
      ->capture_default_str();
  cmd->add_option("--output,-o", args->output, "output folder")->capture_default_str();
  AddInputOptions(cmd, &args->in);
  cmd->add_option("--preset", args->preset, "a preset (listed below), applied first");
  cmd->add_option("--config,-c", args->config_file,
                  "YAML config file (keys listed below), applied after the preset");
  cmd->add_option("--set", args->overrides,
                  "override a config key: --set maps.tsdf.voxel_size_m=0.01 (repeatable), after "
                  "the config file; the flags here go last");
  cmd->add_option("--frames", args->frames,
                  "use at most this many frames (same as --set max_frames=N)");
  cmd->add_option("--stride", args->stride, "use every n-th frame (same as --set frame_stride=N)");
  cmd->add_option("--depth", args->depth,
                  "depth source: sensor, mvs (multi-view stereo) or auto (same as --set depth=...)")
      ->check(CLI::IsMember({"sensor", "mvs", "auto"}));
  cmd->add_option("--poses", args->poses,
                  "where the camera poses come from: input (the sequence's own) or track (the "
                  "monocular tracker, scaled by --altitude; `hybridmap track` does this step "
                  "alone)")
      ->check(CLI::IsMember({"input", "track"}))
      ->capture_default_str();
  AddTrackingOptions(cmd, &args->tracking, "track-");
  cmd->add_flag("--unscaled", args->unscaled,
                "with --poses track: map even when the poses are not metric (no altitude): the "
                "map is then in the tracker's unit, not metres");
  cmd->add_flag("--quiet,-q", args->quiet, "no progress output");
  cmd->footer("Presets (--preset):\n" + DescribePresets() +
              "Config keys (defaults; docs/config.md):\n" + config::Describe(RunConfig()));
  cmd->callback([args, exit_code] {
    RunConfig config;
    if (Status s =
            LoadPresetFileAndOverrides(args->preset, args->config_file, args->overrides, &config);
        !s.ok()) {
      *exit_code = Fail(s);
      return;
    }
    if (args->frames >= 0) config.max_frames = args->frames;
    if (args->stride >= 0) config.frame_stride = args->stride;
    if (!args->depth.empty()) config.depth = args->depth;
    if (args->input.empty()) {
      *exit_code =
          Fail(InvalidArgumentError("no --input given and no embedded default data was built in"));
      return;
    }
    StatusOr<std::unique_ptr<FrameSource>> source = OpenInput(args->input, args->in);
    if (!source.ok()) {
      *exit_code = Fail(source.status());
      return;
    }
    if (args->poses == "track") {
      // Track first, into OUTPUT/tracked, then map that sequence.
      StatusOr<tracking::SequenceTracking> tracked =
          TrackForCli(**source, args->input, args->tracking, args->quiet);
      if (!tracked.ok()) {
        *exit_code = Fail(tracked.status());
        return;
      }
      std::fprintf(stderr, "%s\n", TrackingSummary(*tracked).c_str());
      if (!tracked->metric && !args->unscaled) {
        *exit_code = Fail(FailedPreconditionError(
            "the tracked poses are not metric (" + tracked->scale_note +
            "): give --altitude FILE for the scale, or --unscaled to map in the tracker's unit"));
        return;
      }
      const std::filesystem::path dir = std::filesystem::path(args->output) / "tracked";
      std::error_code ec;
      if (std::filesystem::exists(dir / "tracking.json", ec)) std::filesystem::remove_all(dir, ec);
      if (Status s = tracking::WriteTrackedSequence(**source, *tracked, dir); !s.ok()) {
        *exit_code = Fail(s);
        return;
      }
      source = OpenSequence(dir);
      if (!source.ok()) {
        *exit_code = Fail(source.status());
        return;
      }
    } else if (!(*source)->has_poses()) {
      *exit_code = Fail(FailedPreconditionError(
          (*source)->name() +
          " has no camera poses: track them with --poses track (and --altitude FILE for the "
          "metric scale), or map a posed sequence"));
      return;
    }
    HM_LOG_INFO("input {} ({} frames)", (*source)->name(), (*source)->size());
    ProgressPrinter printer(args->quiet);
    StatusOr<RunResult> result = RunOffline(**source, config, args->output, std::ref(printer));
    if (!result.ok()) {
      *exit_code = Fail(result.status());
      return;
    }
    std::string files;
    for (const std::string& f : result->outputs) files += " " + f;
    std::fprintf(stderr, "fused %d of %d frames (%s depth) in %.2f s\n", result->frames_integrated,
                 result->frames, result->depth_source.c_str(), result->wall_time_s);
    for (size_t r = 1; r < kNotFusedCount; ++r) {
      if (result->not_fused[r] == 0) continue;
      std::fprintf(stderr, "  %zu not fused: %s\n", result->not_fused[r],
                   NotFusedExplanation(static_cast<NotFused>(r)));
    }
    std::fprintf(stderr, "outputs in %s:%s\n", args->output.c_str(), files.c_str());
    *exit_code = 0;
  });
}

}  // namespace hybridmap
