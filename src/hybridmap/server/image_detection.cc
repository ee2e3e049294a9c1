#include "hybridmap/server/image_detection.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "hybridmap/core/frame.h"
#include "hybridmap/core/keypoint_set.h"
#include "hybridmap/core/render.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/server/skeleton_output.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

// A skeleton that projects onto a 2D detection's keypoints (at `depth_m` along each ray), for
// maskers that take world skeletons, of a person nobody placed.
people::Skeleton AtDepth(const people::Skeleton2d& person, const PinholeCamera& camera,
                         double depth_m) {
  people::Skeleton s;
  s.keypoint_set = person.keypoint_set;
  s.scores = person.scores;
  for (const Eigen::Vector2d& p : person.points_px) {
    s.points_world.push_back(camera.Unproject(p.x(), p.y(), depth_m));
  }
  return s;
}

void Blend(ColorImage* image, int x, int y, Rgb8 c, double a) {
  if (!image->Contains(x, y)) return;
  Rgb8& p = (*image)(x, y);
  p.r = static_cast<std::uint8_t>(std::lround((1 - a) * p.r + a * c.r));
  p.g = static_cast<std::uint8_t>(std::lround((1 - a) * p.g + a * c.g));
  p.b = static_cast<std::uint8_t>(std::lround((1 - a) * p.b + a * c.b));
}

constexpr Rgb8 kPalette[] = {{230, 25, 75},  {60, 180, 75},  {255, 225, 25}, {0, 130, 200},
                             {245, 130, 48}, {145, 30, 180}, {70, 240, 240}, {240, 50, 230}};

}  // namespace

Status ImageDetectionOptions::Validate() const {
  HM_RETURN_IF_ERROR(detector.Validate().WithContext("detector"));
  if (masker != "segmentation" && masker != "bounding_volumes" && masker != "body_silhouettes" &&
      masker != "union" && masker != "none") {
    return InvalidArgumentError("masker: unknown people masker '" + masker +
                                "' (known: segmentation, bounding_volumes, body_silhouettes, "
                                "union, none)");
  }
  if (!(hfov_deg > 1.0 && hfov_deg < 179.0)) {
    return InvalidArgumentError("hfov_deg must be in (1, 179) degrees, got " +
                                std::to_string(hfov_deg));
  }
  return Status::Ok();
}

PinholeCamera AssumedCamera(int width, int height, double hfov_deg) {
  const double f = 0.5 * width / std::tan(0.5 * hfov_deg * M_PI / 180.0);
  return {width, height, f, f, 0.5 * (width - 1), 0.5 * (height - 1)};
}

StatusOr<DetectedImage> DetectImage(const ColorImage& image,
                                    const std::optional<CameraCalibration>& calibration,
                                    const ImageDetectionOptions& options,
                                    const people::SkeletonDetector& detector,
                                    const people::PeopleMasker* masker) {
  HM_RETURN_IF_ERROR(options.Validate());
  if (image.width() <= 0 || image.height() <= 0) return InvalidArgumentError("an empty image");
  DetectedImage out;
  if (calibration) {
    HM_RETURN_IF_ERROR(calibration->CheckImageSize(image.width(), image.height(), "the image"));
    HM_ASSIGN_OR_RETURN(const Undistorter undistort, Undistorter::Make(*calibration));
    HM_ASSIGN_OR_RETURN(out.image, undistort.Apply(image));
    out.camera = undistort.camera();
    out.camera_source = calibration->source;
  } else {
    out.image = image;
    out.camera = AssumedCamera(image.width(), image.height(), options.hfov_deg);
    char text[96];
    std::snprintf(text, sizeof(text), "assumed: %g deg horizontal field of view", options.hfov_deg);
    out.camera_source = text;
  }
  people::DetectorFrame frame;
  frame.color = &out.image;
  frame.camera = out.camera;
  frame.world_from_camera = Rigid3d::Identity();  // the camera's frame is the world
  frame.frame_index = 0;
  HM_ASSIGN_OR_RETURN(std::vector<people::DetectedPerson> found, detector.Detect(frame));
  for (people::DetectedPerson& p : found) {
    if (p.mask_only) continue;
    // The posture against the image's up (a photo is held upright): the camera's -y.
    if (p.world && p.world->posture == people::Posture::kUnknown) {
      p.world->posture = people::PostureOf(p.world->keypoint_set, p.world->points_world,
                                           -Eigen::Vector3d::UnitY());
    }
    out.people.push_back(std::move(p));
  }
  if (masker != nullptr) {
    Frame f;
    f.color = out.image;
    f.color_camera = out.camera;
    for (const people::DetectedPerson& p : out.people) {
      const people::Skeleton s = p.world ? *p.world : AtDepth(p.image, out.camera, 3.0);
      HM_ASSIGN_OR_RETURN(Mask m, masker->MakeMask(f, {s}));
      out.masks.push_back(std::move(m));
    }
  }
  return out;
}

Status WriteImageDetection(const fs::path& directory, const fs::path& image_path,
                           const DetectedImage& result) {
  std::error_code ec;
  fs::create_directories(directory / "masks", ec);
  if (ec)
    return InternalError("cannot create " + (directory / "masks").string() + ": " + ec.message());
  const int w = result.image.width(), h = result.image.height();
  nlohmann::json people = nlohmann::json::array();
  Mask all(w, h, 0);
  ColorImage overlay = result.image;
  for (size_t i = 0; i < result.people.size(); ++i) {
    const people::DetectedPerson& p = result.people[i];
    const Rgb8 colour = kPalette[i % std::size(kPalette)];
    nlohmann::json person = {{"index", i},
                             {"score", p.image.score},
                             {"image", ImageSkeletonJson(p.image)},
                             {"placed", p.world.has_value()}};
    if (p.world) person.update(SkeletonPointsJson(*p.world));  // in the camera's frame
    if (i < result.masks.size()) {
      char name[32];
      std::snprintf(name, sizeof(name), "person-%02zu.png", i);
      const Mask& m = result.masks[i];
      HM_RETURN_IF_ERROR(WriteMaskPng(directory / "masks" / name, m));
      size_t pixels = 0;
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          if (m(x, y) == 0) continue;
          ++pixels;
          all(x, y) = 255;
          Blend(&overlay, x, y, colour, 0.45);
        }
      }
      person["mask"] = "masks/" + std::string(name);
      person["mask_pixels"] = pixels;
    }
    // The 2D skeleton: bones between confident keypoints, then the keypoints (drawn as rays
    // at 1 m, which project back onto their pixels).
    const people::Skeleton2d& s2 = p.image;
    const people::KeypointSet& set = people::GetKeypointSet(s2.keypoint_set);
    const int width = std::max(2, std::min(w, h) / 200);
    auto ray = [&](size_t k) -> Eigen::Vector3f {
      return result.camera.Unproject(s2.points_px[k].x(), s2.points_px[k].y(), 1.0).cast<float>();
    };
    for (const people::Bone& b : set.bones) {
      const size_t k0 = static_cast<size_t>(b.first), k1 = static_cast<size_t>(b.second);
      if (s2.scores[k0] < 0.3f || s2.scores[k1] < 0.3f) continue;
      DrawPolyline3d({ray(k0), ray(k1)}, result.camera, colour, width, nullptr, &overlay);
    }
    for (size_t k = 0; k < s2.points_px.size(); ++k) {
      if (s2.scores[k] >= 0.3f) {
        DrawPoint3d(ray(k), result.camera, {255, 255, 255}, width + 1, nullptr, &overlay);
      }
    }
    people.push_back(std::move(person));
  }
  const nlohmann::json j = {{"image", image_path.string()},
                            {"width", w},
                            {"height", h},
                            {"camera",
                             {{"fx", result.camera.fx},
                              {"fy", result.camera.fy},
                              {"cx", result.camera.cx},
                              {"cy", result.camera.cy},
                              {"source", result.camera_source}}},
                            {"people", std::move(people)}};
  {
    std::ofstream f(directory / "skeletons.json");
    f << j.dump(2) << "\n";
    if (!f) return InternalError("cannot write " + (directory / "skeletons.json").string());
  }
  if (!result.masks.empty() || result.people.empty()) {
    HM_RETURN_IF_ERROR(WriteMaskPng(directory / "mask.png", all));
  }
  return WriteColorPng(directory / "overlay.png", overlay);
}

}  // namespace hybridmap
