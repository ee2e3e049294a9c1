#pragma once
/// Internal to the io module: one opener per layout (each in its own .cc) and shared helpers.

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/transform.h"
#include "hybridmap/io/camera_calibration.h"
#include "hybridmap/io/sequence.h"

namespace hybridmap::io_internal {

/// One frame of a file-based sequence, validated at open time.
struct FrameEntry {
  int index = 0;
  double timestamp_s = 0.0;
  std::filesystem::path color_path;
  std::filesystem::path depth_path;  // empty: no depth for this frame
  std::filesystem::path mask_path;   // empty: no people mask
  Rigid3d world_from_camera;
};

/// Everything a file-based FrameSource needs; built by the per-layout openers.
struct ListedSequence {
  std::string name;
  PinholeCamera color_camera;
  PinholeCamera depth_camera;  // used when has_depth
  bool has_depth = false;
  double depth_scale = 1000.0;            // stored value per metre
  bool all_zero_depth_is_absent = false;  // hybridmap layout: monocular runs store zeros
  bool has_poses = true;                  // false: a folder of images
  /// Applied to every colour image as it is read (null: none); `color_camera` is its camera.
  std::shared_ptr<const Undistorter> undistorter;
  std::vector<FrameEntry> frames;
};

/// The FrameSource over a validated ListedSequence. Read() checks image sizes against the
/// cameras and names the file on any error.
std::unique_ptr<FrameSource> MakeListedFrameSource(ListedSequence sequence);

StatusOr<std::unique_ptr<FrameSource>> OpenHybridmapSequence(const std::filesystem::path& dir);
StatusOr<std::unique_ptr<FrameSource>> OpenTumSequence(const std::filesystem::path& dir);
StatusOr<std::unique_ptr<FrameSource>> OpenScanNetSequence(const std::filesystem::path& dir);
StatusOr<std::unique_ptr<FrameSource>> OpenDeepVideoMvsSequence(const std::filesystem::path& dir);
StatusOr<std::unique_ptr<FrameSource>> OpenImageFolder(const std::filesystem::path& dir,
                                                       const UnposedInputOptions& options);
StatusOr<std::unique_ptr<FrameSource>> OpenVideo(const std::filesystem::path& path,
                                                 const UnposedInputOptions& options);

/// A file in a folder whose stem is a non-negative integer ("00012.png" -> 12).
struct NumberedFile {
  long long number = 0;
  std::filesystem::path path;
};

/// The regular files in `dir` with extension `ext` (e.g. ".png", compared case-insensitively)
/// and an all-digit stem, sorted by number. Files with other names are ignored. Fails when
/// `dir` is not a folder or two files have the same number ("1.png", "001.png").
StatusOr<std::vector<NumberedFile>> ListNumberedFiles(const std::filesystem::path& dir,
                                                      const std::vector<std::string>& exts);

/// NotFound naming the file when it is not a regular file.
Status CheckFileExists(const std::filesystem::path& path, std::string_view what);
/// NotFound naming the folder when it is not a folder.
Status CheckDirExists(const std::filesystem::path& path, std::string_view what);

/// The size of the image in `path` (decodes it; errors name the file).
StatusOr<std::pair<int, int>> ImageSize(const std::filesystem::path& path, bool depth);

/// A camera from a 3x3 K (or the top-left of a 4x4) and a size; validated, errors name `source`.
StatusOr<PinholeCamera> CameraFromK(const Eigen::Matrix3d& k, int width, int height,
                                    const std::string& source);

/// The folder's own name, also for paths ending in '/'.
std::string FolderName(const std::filesystem::path& dir);

}  // namespace hybridmap::io_internal
