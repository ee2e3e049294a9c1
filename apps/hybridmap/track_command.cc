// hybridmap track: the camera's poses from colour alone (monocular tracking), scaled by
// altitude, written as a posed sequence that `run` maps.

#include <cstdio>
#include <memory>
#include <string>

#include "commands.h"
#include "hybridmap/core/log.h"
#include "tracking_cli.h"

namespace hybridmap {

void AddTrackCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "track",
      "Track the camera of a video or image sequence from colour alone (monocular visual "
      "odometry), give it metric scale and gravity from an altitude file, and write a posed "
      "sequence that `run` maps, with the trajectory (TUM) and the tracker's states");
  struct Args {
    std::string input, output;
    InputArgs in;
    TrackingArgs tracking;
    bool quiet = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--input,-i", args->input,
                  "video file, folder of images, or sequence folder (its poses are ignored)")
      ->required();
  cmd->add_option("--output,-o", args->output, "the sequence folder to write (must not hold one)")
      ->required();
  AddInputOptions(cmd, &args->in);
  AddTrackingOptions(cmd, &args->tracking, "");
  cmd->add_flag("--quiet,-q", args->quiet, "no progress output");
  cmd->callback([args, exit_code] {
    StatusOr<std::unique_ptr<FrameSource>> source = OpenInput(args->input, args->in);
    if (!source.ok()) {
      *exit_code = Fail(source.status());
      return;
    }
    HM_LOG_INFO("input {} ({} frames)", (*source)->name(), (*source)->size());
    StatusOr<tracking::SequenceTracking> tracked =
        TrackForCli(**source, args->input, args->tracking, args->quiet);
    if (!tracked.ok()) {
      *exit_code = Fail(tracked.status());
      return;
    }
    std::fprintf(stderr, "%s\n", TrackingSummary(*tracked).c_str());
    if (Status s = tracking::WriteTrackedSequence(**source, *tracked, args->output); !s.ok()) {
      *exit_code = Fail(s);
      return;
    }
    std::fprintf(stderr, "sequence in %s (trajectory.tum, tracking.json, tracking.jsonl)\n",
                 args->output.c_str());
    *exit_code = 0;
  });
}

}  // namespace hybridmap
