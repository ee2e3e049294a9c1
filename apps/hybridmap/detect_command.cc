// hybridmap detect: the people of single photos (2D and 3D skeletons, a mask per person),
// without a sequence folder or a calibration.

#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "commands.h"
#include "hybridmap/core/config.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/server/image_detection.h"

namespace hybridmap {

void AddDetectCommand(CLI::App& app, int* exit_code) {
  auto* cmd = app.add_subcommand(
      "detect",
      "Find the people of photos: 2D keypoints, 3D skeletons where BlazePose can place them (in "
      "the camera's frame), and a mask per person");
  struct Args {
    std::vector<std::string> images;
    std::string calibration;
    std::string output;
    std::string config_file;
    std::vector<std::string> overrides;
    std::string detector;
    std::string masker;
    double hfov_deg = 0.0;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--image", args->images, "photo (PNG or JPEG; repeat for several)")->required();
  cmd->add_option("--calib", args->calibration,
                  "camera calibration (OpenCV, ROS or ORB-SLAM YAML, or a preset: tello); "
                  "without it the field of view is assumed (--hfov)");
  cmd->add_option("--output,-o", args->output,
                  "output folder (one subfolder per photo when several are given)")
      ->required();
  cmd->add_option("--config,-c", args->config_file, "YAML config file (keys listed below)");
  cmd->add_option("--set", args->overrides, "override a config key (repeatable)");
  cmd->add_option("--detector", args->detector, "movenet_blazepose (default) or movenet");
  cmd->add_option("--masker", args->masker,
                  "segmentation (default), bounding_volumes, body_silhouettes, union or none");
  cmd->add_option("--hfov", args->hfov_deg,
                  "horizontal field of view without --calib (degrees, default 60)");
  cmd->footer("Config keys (defaults):\n" + config::Describe(ImageDetectionOptions()));
  cmd->callback([cmd, args, exit_code] {
    ImageDetectionOptions options;
    if (Status s = config::LoadFileAndOverrides(args->config_file, args->overrides, &options);
        !s.ok()) {
      *exit_code = Fail(s);
      return;
    }
    if (!args->detector.empty()) options.detector.type = args->detector;
    if (!args->masker.empty()) options.masker = args->masker;
    if (cmd->get_option("--hfov")->count() > 0) options.hfov_deg = args->hfov_deg;
    if (Status s = options.Validate(); !s.ok()) {
      *exit_code = Fail(s);
      return;
    }
    std::optional<CameraCalibration> calibration;
    if (!args->calibration.empty()) {
      StatusOr<CameraCalibration> c = LoadCameraCalibration(args->calibration);
      if (!c.ok()) {
        *exit_code = Fail(c.status());
        return;
      }
      calibration = *c;
    }
    StatusOr<std::unique_ptr<people::SkeletonDetector>> detector =
        people::MakeSkeletonDetector(options.detector);
    if (!detector.ok()) {
      *exit_code = Fail(detector.status().WithContext("detector"));
      return;
    }
    std::unique_ptr<people::PeopleMasker> masker;
    if (options.masker != "none") {
      StatusOr<std::unique_ptr<people::PeopleMasker>> m =
          people::MakePeopleMasker(options.masker, people::BoundingVolumeOptions{});
      if (!m.ok()) {
        *exit_code = Fail(m.status().WithContext("masker"));
        return;
      }
      masker = std::move(*m);
    }
    for (const std::string& path : args->images) {
      StatusOr<ColorImage> image = ReadColorImage(path);
      if (!image.ok()) {
        *exit_code = Fail(image.status());
        return;
      }
      StatusOr<DetectedImage> result =
          DetectImage(*image, calibration, options, **detector, masker.get());
      if (!result.ok()) {
        *exit_code = Fail(result.status().WithContext(path));
        return;
      }
      std::filesystem::path out = args->output;
      if (args->images.size() > 1) out /= std::filesystem::path(path).stem();
      if (Status s = WriteImageDetection(out, path, *result); !s.ok()) {
        *exit_code = Fail(s);
        return;
      }
      size_t placed = 0;
      for (const people::DetectedPerson& p : result->people) placed += p.world ? 1 : 0;
      std::printf("%s: %zu people (%zu placed in 3D), outputs in %s\n", path.c_str(),
                  result->people.size(), placed, out.string().c_str());
    }
    *exit_code = 0;
  });
}

}  // namespace hybridmap
