#pragma once
/// `hybridmap detect --image`: the people of one photo, without a sequence. The detector runs
/// on the photo (undistorted first when a calibration with distortion is given) in the camera's
/// own frame (x right, y down, z forward, metres); without depth and without a known floor,
/// `movenet_blazepose` places each person by BlazePose's metric body alone, `movenet` places
/// nobody (their 2D keypoints are still written). Each person gets a mask from the people
/// masker (default "segmentation": BlazePose's per-person segmentation), cut per person, and a
/// posture (people/posture.h) against the image's up, as if the photo were held upright.
///
/// Without a calibration the camera is a pinhole of `hfov_deg` horizontal field of view (60
/// degrees, a phone's main camera or a webcam) centred on the image: the 2D figures do not
/// depend on it, the 3D ones scale with it.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"
#include "hybridmap/io/camera_calibration.h"
#include "hybridmap/people/people_masker.h"
#include "hybridmap/people/skeleton_detector.h"

namespace hybridmap {

struct ImageDetectionOptions {
  /// The detector (`detector.type` defaults to movenet_blazepose here).
  people::SkeletonDetectorOptions detector;
  /// The people masker: "segmentation", "bounding_volumes", "body_silhouettes", "union" (their
  /// defaults, as MakePeopleMasker(type) gives them), or "none".
  std::string masker = "segmentation";
  /// The assumed horizontal field of view without a calibration (degrees).
  double hfov_deg = 60.0;

  ImageDetectionOptions() { detector.type = "movenet_blazepose"; }
  template <typename V>
  void Visit(V& v) {
    v("detector", detector, "the skeleton detector");
    v("masker", masker,
      "people masker: segmentation, bounding_volumes, body_silhouettes, union, none");
    v("hfov_deg", hfov_deg, "horizontal field of view assumed without --calib (degrees)");
  }
  Status Validate() const;
};

/// The pinhole camera of an image without a calibration: `hfov_deg` across its width, square
/// pixels, the principal point at the centre.
PinholeCamera AssumedCamera(int width, int height, double hfov_deg);

struct DetectedImage {
  ColorImage image;  // as detected (undistorted when the calibration had distortion)
  PinholeCamera camera;
  std::string camera_source;  // the calibration's, or "assumed: 60 deg horizontal field of view"
  /// The people found, best first (MoveNet's mask-only people left out), and each one's mask
  /// (255 on the person; empty without a masker).
  std::vector<people::DetectedPerson> people;
  std::vector<Mask> masks;
};

/// Detects the people of `image` with `detector` and masks them with `masker` (may be null).
/// With a calibration its size must be the image's.
StatusOr<DetectedImage> DetectImage(const ColorImage& image,
                                    const std::optional<CameraCalibration>& calibration,
                                    const ImageDetectionOptions& options,
                                    const people::SkeletonDetector& detector,
                                    const people::PeopleMasker* masker);

/// Writes into `directory`: skeletons.json ({"image", "width", "height", "camera": {"fx",
/// "fy", "cx", "cy", "source"}, "people": [{"index", "score", "image": {2D keypoints, as
/// skeletons.jsonl's "image"}, "placed", and where placed "keypoint_set", "keypoints": [[x, y,
/// z, score], ...] in the camera frame (m), "placement", "distance_sigma", "evidence",
/// "posture"; "mask": "masks/person-NN.png" and "mask_pixels"}]}), masks/person-NN.png and
/// mask.png (all people), and overlay.png (the photo with the masks tinted and the 2D
/// skeletons drawn). Replaces those files.
Status WriteImageDetection(const std::filesystem::path& directory,
                           const std::filesystem::path& image_path, const DetectedImage& result);

}  // namespace hybridmap
