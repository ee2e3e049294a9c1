// hybridmap eval-trajectory: a camera trajectory (a tracker's, a SLAM system's) against a
// reference: ATE after SE(3) and Sim(3) alignment, RPE per metre and per second, the scale.

#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "commands.h"
#include "hybridmap/eval/trajectory.h"
#include "hybridmap/io/json_io.h"
#include "hybridmap/io/sequence.h"

namespace hybridmap {

namespace {

// A TUM or EuRoC trajectory file, or any sequence folder's poses and timestamps.
StatusOr<Trajectory> LoadTrajectory(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    const std::filesystem::path euroc = path / "mav0" / "state_groundtruth_estimate0" / "data.csv";
    if (std::filesystem::is_regular_file(euroc, ec)) return ReadEurocTrajectory(euroc);
    HM_ASSIGN_OR_RETURN(std::unique_ptr<FrameSource> source, OpenSequence(path));
    return SequenceTrajectory(*source);
  }
  return ReadTrajectoryFile(path);
}

}  // namespace

void AddEvalTrajectoryCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "eval-trajectory",
      "Camera trajectory accuracy against a reference: ATE RMSE after SE(3) and Sim(3) "
      "(Umeyama) alignment, RPE per metre and per second, the scale, the share of the time "
      "tracked (JSON on stdout; with --output also trajectory_eval.json and trajectory.png)");
  struct Args {
    std::string estimate, reference, output;
    std::string plot_alignment = "sim3";
    TrajectoryEvalOptions options;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--estimate,-e", args->estimate,
                  "TUM trajectory file (t tx ty tz qx qy qz qw), EuRoC data.csv, or a sequence "
                  "folder")
      ->required();
  cmd->add_option("--reference,-r", args->reference,
                  "the same kinds: the ground truth (EuRoC: the mav0 folder's parent or its "
                  "state_groundtruth_estimate0/data.csv)")
      ->required();
  cmd->add_option("--output,-o", args->output,
                  "folder for trajectory_eval.json and trajectory.png");
  cmd->add_option("--max-dt", args->options.max_time_difference_s,
                  "largest time difference of a matched pair (s)")
      ->capture_default_str();
  cmd->add_option("--rpe-delta-m", args->options.rpe_delta_m, "RPE over this path length (m)")
      ->capture_default_str();
  cmd->add_option("--rpe-delta-s", args->options.rpe_delta_s, "RPE over this time (s)")
      ->capture_default_str();
  cmd->add_option("--max-gap-s", args->options.max_gap_s,
                  "a longer time without a pose is a loss of tracking (s)")
      ->capture_default_str();
  cmd->add_option("--plot-alignment", args->plot_alignment,
                  "alignment of the estimate in trajectory.png: sim3 or se3")
      ->check(CLI::IsMember({"sim3", "se3"}))
      ->capture_default_str();
  cmd->callback([args, exit_code] {
    StatusOr<Trajectory> estimate = LoadTrajectory(args->estimate);
    if (!estimate.ok()) {
      *exit_code = Fail(estimate.status().WithContext("--estimate"));
      return;
    }
    StatusOr<Trajectory> reference = LoadTrajectory(args->reference);
    if (!reference.ok()) {
      *exit_code = Fail(reference.status().WithContext("--reference"));
      return;
    }
    StatusOr<TrajectoryEval> eval = EvaluateTrajectory(*estimate, *reference, args->options);
    if (!eval.ok()) {
      *exit_code = Fail(eval.status());
      return;
    }
    nlohmann::json j = TrajectoryEvalJson(*eval);
    j["estimate"] = args->estimate;
    j["reference"] = args->reference;
    if (!args->output.empty()) {
      const std::filesystem::path out(args->output);
      std::error_code ec;
      std::filesystem::create_directories(out, ec);
      Status s = WriteJsonFile(out / "trajectory_eval.json", j);
      if (s.ok()) {
        s = WriteTrajectoryPlot(*eval, args->plot_alignment == "se3" ? eval->se3 : eval->sim3,
                                out / "trajectory.png");
      }
      if (!s.ok()) {
        *exit_code = Fail(s);
        return;
      }
    }
    std::cout << j.dump(2) << std::endl;
    *exit_code = 0;
  });
}

}  // namespace hybridmap
