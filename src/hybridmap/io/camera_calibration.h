#pragma once
/// Camera calibration files: the layouts OpenCV, ROS and ORB-SLAM write, and undistortion at the
/// edge (every image is undistorted once, where it enters; everything after sees a pinhole
/// camera).
///
/// Read layouts (YAML, with or without OpenCV's "%YAML:1.0" line):
/// - ROS `camera_info` / OpenCV calibration: `image_width`, `image_height`, `camera_matrix`
///   (`data`: 9 numbers, row-major), `distortion_model` (`plumb_bob`, `radtan` or `none`),
///   `distortion_coefficients` (`data`: k1 k2 p1 p2 [k3]);
/// - ORB-SLAM settings: `Camera.width`, `Camera.height` (or `Camera.w`, `Camera.h`),
///   `Camera.fx`, `Camera.fy`, `Camera.cx`, `Camera.cy`, `Camera.k1`, `Camera.k2`, `Camera.p1`,
///   `Camera.p2`, `Camera.k3` (optional); ORB-SLAM3's `Camera1.` prefix too.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/status.h"

namespace hybridmap {

struct CameraCalibration {
  PinholeCamera camera;
  /// Brown-Conrady (OpenCV's plumb_bob / radtan): k1, k2, p1, p2, k3; all zero: none.
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  /// Where it came from (a file, or "preset tello"), for messages.
  std::string source;

  bool HasDistortion() const { return k1 != 0 || k2 != 0 || p1 != 0 || p2 != 0 || k3 != 0; }
  /// The camera's Validate(), and the distortion finite and of a plausible size.
  Status Validate() const;
  /// An error naming the calibration when `width` x `height` is not its size.
  Status CheckImageSize(int width, int height, std::string_view what) const;
};

/// Reads a calibration file (the layouts above). Errors name the file and the field.
StatusOr<CameraCalibration> ReadCameraCalibration(const std::filesystem::path& path);
/// A calibration shipped with hybridmap by name ("tello": the DJI Tello's forward camera,
/// 960x720), or the file at `name_or_path`. NotFound lists the names.
StatusOr<CameraCalibration> LoadCameraCalibration(const std::string& name_or_path);
/// The names LoadCameraCalibration knows.
std::vector<std::string> CameraPresetNames();
/// Writes the ROS camera_info layout (what ReadCameraCalibration reads back).
Status WriteCameraCalibration(const std::filesystem::path& path,
                              const CameraCalibration& calibration);

/// Removes a calibration's distortion: images come out the same size with a pinhole camera
/// (`camera()`) whose view holds only valid pixels (OpenCV's optimal new camera matrix, alpha
/// 0). Without distortion it passes images through. Thread-safe after construction.
class Undistorter {
 public:
  static StatusOr<Undistorter> Make(const CameraCalibration& calibration);
  const PinholeCamera& camera() const { return camera_; }
  /// The image undistorted (bilinear). InvalidArgument when its size is not the calibration's.
  StatusOr<ColorImage> Apply(const ColorImage& image) const;

 private:
  CameraCalibration calibration_;
  PinholeCamera camera_;
  std::vector<float> map_x_, map_y_;  // per output pixel, where to sample the input
};

}  // namespace hybridmap
