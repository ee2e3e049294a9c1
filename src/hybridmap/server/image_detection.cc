#include "hybridmap/server/image_detection.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "hybridmap/core/frame.h"
#include "hybridmap/core/keypoint_set.h"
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

void Line(ColorImage* image, Eigen::Vector2d a, Eigen::Vector2d b, Rgb8 c, int thickness) {
  const int steps = static_cast<int>(std::ceil((b - a).norm())) + 1;
  for (int i = 0; i <= steps; ++i) {
    const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(i) / steps);
    for (int dy = -thickness; dy <= thickness; ++dy) {
      for (int dx = -thickness; dx <= thickness; ++dx) {
        Blend(image, static_cast<int>(std::lround(p.x())) + dx,
              static_cast<int>(std::lround(p.y())) + dy, c, 1.0);
      }
    }
  }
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
    if (p.world) {
      const people::Skeleton& s = *p.world;
      nlohmann::json points = nlohmann::json::array();
      for (size_t k = 0; k < s.points_world.size(); ++k) {
        const Eigen::Vector3d& q = s.points_world[k];
        points.push_back({q.x(), q.y(), q.z(), s.scores[k]});
      }
      person["keypoint_set"] = std::string(people::GetKeypointSet(s.keypoint_set).name);
      person["keypoints"] = std::move(points);
      person["placement"] = people::PlacementName(s.placement);
      if (s.distance_sigma > 0.0) person["distance_sigma"] = s.distance_sigma;
      nlohmann::json evidence = nlohmann::json::array();
      for (const people::DistanceEvidence& e : s.evidence) {
        evidence.push_back({{"source", people::PlacementName(e.source)},
                            {"distance_m", e.distance_m},
                            {"sigma", e.sigma}});
      }
      if (!evidence.empty()) person["evidence"] = std::move(evidence);
      if (s.posture != people::Posture::kUnknown)
        person["posture"] = people::PostureName(s.posture);
    }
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
    // The 2D skeleton: bones between confident keypoints, then the keypoints.
    const people::Skeleton2d& s2 = p.image;
    const people::KeypointSet& set = people::GetKeypointSet(s2.keypoint_set);
    const int thickness = std::max(1, std::min(w, h) / 300);
    for (const people::Bone& b : set.bones) {
      if (s2.scores[b.first] < 0.3f || s2.scores[b.second] < 0.3f) continue;
      Line(&overlay, s2.points_px[b.first], s2.points_px[b.second], colour, thickness);
    }
    for (size_t k = 0; k < s2.points_px.size(); ++k) {
      if (s2.scores[k] < 0.3f) continue;
      Line(&overlay, s2.points_px[k], s2.points_px[k], {255, 255, 255}, 2 * thickness + 1);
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
