#include "tracking_cli.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>

#include "hybridmap/core/config.h"
#include "hybridmap/core/log.h"
#include "hybridmap/eval/trajectory.h"
#include "hybridmap/io/altitude_io.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/io/trajectory_io.h"

namespace hybridmap {

namespace fs = std::filesystem;

void AddInputOptions(CLI::App* cmd, InputArgs* args) {
  cmd->add_option("--format", args->format,
                  "sequence layout: auto, hybridmap, tum, scannet, dvmvs, images, video")
      ->capture_default_str();
  cmd->add_option("--calib", args->unposed.calibration,
                  "camera calibration of a folder of images or a video: a file (OpenCV, ROS or "
                  "ORB-SLAM YAML) or a preset (tello)");
  cmd->add_option("--timestamps", args->unposed.timestamps,
                  "times of a folder's images ('t' or 'name t' per line)");
  cmd->add_option("--fps", args->unposed.fps,
                  "frame rate of a folder of images without --timestamps")
      ->capture_default_str();
}

StatusOr<std::unique_ptr<FrameSource>> OpenInput(const std::string& input, const InputArgs& args) {
  HM_ASSIGN_OR_RETURN(const SequenceFormat format, ParseSequenceFormat(args.format));
  return OpenSequence(input, format, args.unposed);
}

void AddTrackingOptions(CLI::App* cmd, TrackingArgs* args, const std::string& prefix) {
  cmd->add_option("--altitude", args->altitude,
                  "altitude file for the metric scale (CSV or text 't height_m', or JSON); "
                  "default: the input folder's altitude.csv when it has one");
  cmd->add_option("--scale", args->scale,
                  "metric scale from the altitude: fit (scale, up axis and floor together), "
                  "paper (the paper's estimator) or none")
      ->check(CLI::IsMember({"fit", "paper", "none"}));
  cmd->add_option("--" + prefix + "config", args->config_file,
                  "YAML file of tracking keys (hybridmap config --reference: tracking)");
  cmd->add_option(
      "--" + prefix + "set", args->overrides,
      "override a tracking key: --" + prefix + "set tracker.max_features=1000 (repeatable)");
  cmd->add_option("--exclude-masks", args->exclude_masks,
                  "folder of people masks, frame-%06d.mask.png by frame number (255 = person: "
                  "what `run --set people.write_masks=true` and `sim` write): no features are "
                  "taken there; frames without a file are tracked unmasked");
  cmd->add_option("--align-to", args->align_to,
                  "for evaluation: align the poses by Sim(3) to this reference trajectory (TUM, "
                  "EuRoC or a sequence folder) instead of scaling them by altitude");
}

namespace {

class TrackingProgress {
 public:
  explicit TrackingProgress(bool quiet) : quiet_(quiet), tty_(isatty(STDERR_FILENO) != 0) {}
  void operator()(int done, int total, double elapsed_s) {
    if (quiet_ || total == 0) return;
    const double fps = done / std::max(elapsed_s, 1e-9);
    if (tty_) {
      std::fprintf(stderr, "\rtracked %d/%d frames, %.1f fps", done, total, fps);
      if (done == total) std::fprintf(stderr, "\n");
    } else if (done == total || done * 10 / total != (done - 1) * 10 / total) {
      std::fprintf(stderr, "tracked %d/%d frames (%.1f fps)\n", done, total, fps);
    }
  }

 private:
  bool quiet_, tty_;
};

StatusOr<Trajectory> LoadReference(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    HM_ASSIGN_OR_RETURN(std::unique_ptr<FrameSource> source, OpenSequence(path));
    return SequenceTrajectory(*source);
  }
  return ReadTrajectoryFile(path);
}

}  // namespace

StatusOr<tracking::SequenceTracking> TrackForCli(const FrameSource& source, const fs::path& input,
                                                 const TrackingArgs& args, bool quiet) {
  tracking::SequenceTrackingOptions options;
  if (!args.config_file.empty()) HM_RETURN_IF_ERROR(config::LoadFile(args.config_file, &options));
  for (const std::string& o : args.overrides)
    HM_RETURN_IF_ERROR(config::ApplyOverride(o, &options));
  if (!args.scale.empty()) options.scale = args.scale;
  if (!args.align_to.empty()) options.scale = "none";
  HM_RETURN_IF_ERROR(options.Validate());

  std::vector<AltitudeSample> altitude;
  fs::path altitude_path = args.altitude;
  std::error_code ec;
  if (altitude_path.empty() && fs::is_directory(input, ec) &&
      fs::is_regular_file(input / "altitude.csv", ec))
    altitude_path = input / "altitude.csv";
  if (!altitude_path.empty() && options.scale != "none") {
    HM_ASSIGN_OR_RETURN(altitude, ReadAltitudeFile(altitude_path));
    HM_LOG_INFO("altitude: {} samples from {}", altitude.size(), altitude_path.string());
  }
  tracking::ExclusionMasks exclude;
  if (!args.exclude_masks.empty()) {
    const fs::path dir = args.exclude_masks;
    if (!fs::is_directory(dir, ec))
      return NotFoundError("--exclude-masks: '" + dir.string() + "' is not a folder");
    exclude = [dir](const Frame& frame) -> StatusOr<std::optional<Mask>> {
      const fs::path path = dir / fmt::format("frame-{:06d}.mask.png", frame.index);
      std::error_code e;
      if (!fs::is_regular_file(path, e)) return std::optional<Mask>();
      HM_ASSIGN_OR_RETURN(Mask mask, ReadMaskPng(path));
      return std::optional<Mask>(std::move(mask));
    };
  }
  TrackingProgress progress(quiet);
  HM_ASSIGN_OR_RETURN(tracking::SequenceTracking tracked,
                      tracking::TrackSequence(source, altitude.empty() ? nullptr : &altitude,
                                              options, std::ref(progress), exclude));
  if (exclude) HM_LOG_INFO("exclusion masks: {} frames had one", tracked.masked_frames);
  if (!args.align_to.empty() && tracked.tracked > 0) {
    HM_ASSIGN_OR_RETURN(const Trajectory reference, LoadReference(args.align_to));
    HM_ASSIGN_OR_RETURN(const TrajectoryEval e, EvaluateTrajectory(tracked.poses, reference));
    tracking::TransformPoses(e.sim3.scale, Rigid3d(e.sim3.rotation, e.sim3.translation), &tracked);
    tracked.metric = true;
    tracked.scale_method = "reference";
    tracked.scale_note =
        fmt::format("aligned by Sim(3) to {} (scale {:.4f}; for evaluation: the reference's frame)",
                    args.align_to, e.sim3.scale);
  }
  return tracked;
}

std::string TrackingSummary(const tracking::SequenceTracking& t) {
  std::string scale;
  if (t.metric && t.fit) {
    scale = fmt::format("metric ({}: {:.4f} m per unit, sigma {:.2f} %{})", t.scale_method,
                        t.fit->scale, 100 * t.fit->scale_sigma,
                        t.fit->up_assumed ? ", up axis assumed along the climb" : "");
  } else if (t.metric) {
    scale = "metric (" + t.scale_note + ")";
  } else {
    scale = "NOT metric: " + t.scale_note;
  }
  return fmt::format(
      "tracked {} of {} frames (first at {}, {} lost, longest loss {:.2f} s) in "
      "{:.1f} s; {}",
      t.tracked, t.frames.size(), t.first_tracked, t.lost, t.longest_loss_s, t.seconds, scale);
}

}  // namespace hybridmap
