// hybridmap sim: synthetic populated indoor sequences with exact ground truth.

#include <unistd.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "commands.h"
#include "hybridmap/core/config.h"
#include "hybridmap/sim/simulator.h"

#ifndef HYBRIDMAP_DATA_DIR
#define HYBRIDMAP_DATA_DIR "data"
#endif

namespace hybridmap {

void AddSimCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "sim",
      "Generate a synthetic populated indoor sequence (room, furniture, walking people, a moving "
      "camera) with exact ground truth: depth, static-only depth, person masks, skeletons, mesh");
  struct Args {
    sim::SimOptions options;
    std::string output;
    std::string size;
    std::string config_file;
    std::vector<std::string> overrides;
    bool quiet = false;
  };
  auto args = std::make_shared<Args>();
  args->options.body_model_dir = std::string(HYBRIDMAP_DATA_DIR) + "/body-model";
  args->options.mocap_dir = std::string(HYBRIDMAP_DATA_DIR) + "/cmu-mocap";
  cmd->add_option("--output,-o", args->output, "output folder (created; must not hold a sequence)")
      ->required();
  cmd->add_option("--seed", args->options.seed, "random seed (same seed: byte-identical output)")
      ->capture_default_str();
  cmd->add_option("--people", args->options.people, "number of people")->capture_default_str();
  cmd->add_option("--frames", args->options.frames, "number of frames")->capture_default_str();
  cmd->add_option("--trajectory", args->options.trajectory, "camera path: drone, handheld, orbit")
      ->capture_default_str();
  cmd->add_option("--size", args->size, "image size WxH (default 640x480; the Tello's is 960x720)");
  cmd->add_option("--fps", args->options.fps, "frames per second")->capture_default_str();
  cmd->add_option("--config,-c", args->config_file, "YAML file with any of the keys below");
  cmd->add_option("--set", args->overrides, "override a key: --set room.furniture_count=8");
  cmd->add_flag("--quiet,-q", args->quiet, "no progress output");
  cmd->footer("Config keys (defaults):\n" + config::Describe(sim::SimOptions()));
  cmd->callback([cmd, args, exit_code] {
    // Defaults, then --config, then --set, then the explicit flags.
    sim::SimOptions options;
    options.body_model_dir = args->options.body_model_dir;
    options.mocap_dir = args->options.mocap_dir;
    if (Status s = config::LoadFileAndOverrides(args->config_file, args->overrides, &options);
        !s.ok()) {
      *exit_code = Fail(s);
      return;
    }
    const sim::SimOptions& flags = args->options;
    if (cmd->count("--seed") > 0) options.seed = flags.seed;
    if (cmd->count("--people") > 0) options.people = flags.people;
    if (cmd->count("--frames") > 0) options.frames = flags.frames;
    if (cmd->count("--trajectory") > 0) options.trajectory = flags.trajectory;
    if (cmd->count("--fps") > 0) options.fps = flags.fps;
    if (!args->size.empty()) {
      int w = 0, h = 0;
      char tail = 0;
      if (std::sscanf(args->size.c_str(), "%dx%d%c", &w, &h, &tail) != 2) {
        *exit_code = Fail(InvalidArgumentError("--size '" + args->size + "' is not WxH"));
        return;
      }
      options.width = w;
      options.height = h;
    }
    const bool tty = isatty(STDERR_FILENO) != 0;
    const bool quiet = args->quiet;
    auto progress = [tty, quiet](const sim::SimProgress& p) {
      if (quiet) return;
      const double fps = p.done / std::max(p.elapsed_s, 1e-9);
      if (tty) {
        std::fprintf(stderr, "\rrendered %d/%d frames, %.1f fps", p.done, p.total, fps);
        if (p.done == p.total) std::fprintf(stderr, "\n");
      } else if (p.done == p.total || p.done * 10 / p.total != (p.done - 1) * 10 / p.total) {
        std::fprintf(stderr, "rendered %d/%d frames (%.1f fps)\n", p.done, p.total, fps);
      }
    };
    if (Status s = sim::WriteSimSequence(options, args->output, progress); !s.ok()) {
      *exit_code = Fail(s);
      return;
    }
    if (!quiet)
      std::fprintf(stderr, "sequence and ground truth written to %s\n", args->output.c_str());
    *exit_code = 0;
  });
}

}  // namespace hybridmap
