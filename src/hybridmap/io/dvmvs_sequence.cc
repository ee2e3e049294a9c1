// DeepVideoMVS layout: images/NNNNN.png, optional depth/NNNNN.png (16-bit mm), poses.txt (one
// row-major 4x4 camera-to-world per line, in sorted image order), K.txt (3x3).

#include <system_error>

#include "hybridmap/core/log.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/io/sequence_internal.h"
#include "hybridmap/io/text_util.h"

namespace hybridmap::io_internal {
namespace {

namespace fs = std::filesystem;

constexpr double kDvmvsFps = 30.0;

StatusOr<std::vector<Rigid3d>> ReadPoseLines(const fs::path& path) {
  HM_ASSIGN_OR_RETURN(const std::string text, ReadTextFile(path));
  const std::vector<std::string_view> lines = SplitLines(text);
  std::vector<Rigid3d> poses;
  for (size_t l = 0; l < lines.size(); ++l) {
    const int line_number = static_cast<int>(l) + 1;
    HM_ASSIGN_OR_RETURN(const std::vector<double> v, ParseNumberLine(lines[l], path, line_number));
    if (v.empty()) continue;
    const std::string where = path.string() + ":" + std::to_string(line_number);
    if (v.size() != 16) {
      return DataLossError(where + ": expected 16 numbers (a flattened 4x4 pose), found " +
                           std::to_string(v.size()));
    }
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) m(r, c) = v[static_cast<size_t>(r * 4 + c)];
    }
    if (!AllFinite(m)) return InvalidArgumentError(where + ": pose contains inf or nan");
    StatusOr<Rigid3d> pose = Rigid3d::FromMatrix(m);
    if (!pose.ok()) return pose.status().WithContext(where);
    poses.push_back(*pose);
  }
  return poses;
}

}  // namespace

StatusOr<std::unique_ptr<FrameSource>> OpenDeepVideoMvsSequence(const fs::path& dir) {
  HM_RETURN_IF_ERROR(CheckDirExists(dir, "sequence folder"));
  HM_ASSIGN_OR_RETURN(const std::vector<NumberedFile> images,
                      ListNumberedFiles(dir / "images", {".png", ".jpg", ".jpeg"}));
  if (images.empty()) {
    return NotFoundError("DeepVideoMVS image folder '" + (dir / "images").string() +
                         "' has no numbered images (expected 00000.png, ...)");
  }
  const fs::path poses_path = dir / "poses.txt";
  HM_ASSIGN_OR_RETURN(const std::vector<Rigid3d> poses, ReadPoseLines(poses_path));
  if (poses.size() != images.size()) {
    return InvalidArgumentError(Quoted(poses_path) + " has " + std::to_string(poses.size()) +
                                " poses, but '" + (dir / "images").string() + "' has " +
                                std::to_string(images.size()) + " images");
  }
  const fs::path k_path = dir / "K.txt";
  HM_ASSIGN_OR_RETURN(const Eigen::Matrix3d k, ReadMatrix3File(k_path));

  std::error_code ec;
  ListedSequence seq;
  seq.name = "dvmvs:" + FolderName(dir);
  seq.has_depth = fs::is_directory(dir / "depth", ec);
  seq.depth_scale = kMillimetreDepthScale;
  HM_LOG_WARN(
      "DeepVideoMVS sequence '{}' has no timestamps: its frames are taken as {:g} fps (the i-th "
      "image at i/{:g} s)",
      dir.string(), kDvmvsFps, kDvmvsFps);
  for (size_t i = 0; i < images.size(); ++i) {
    FrameEntry entry;
    entry.index = static_cast<int>(images[i].number);
    entry.timestamp_s = static_cast<double>(i) / kDvmvsFps;
    entry.color_path = images[i].path;
    entry.world_from_camera = poses[i];
    if (seq.has_depth) {
      entry.depth_path = dir / "depth" / (images[i].path.stem().string() + ".png");
      HM_RETURN_IF_ERROR(CheckFileExists(entry.depth_path, "DeepVideoMVS depth image"));
    }
    seq.frames.push_back(std::move(entry));
  }
  HM_ASSIGN_OR_RETURN(const auto size, ImageSize(seq.frames[0].color_path, false));
  HM_ASSIGN_OR_RETURN(seq.color_camera, CameraFromK(k, size.first, size.second, Quoted(k_path)));
  if (seq.has_depth) {
    HM_ASSIGN_OR_RETURN(const auto depth_size, ImageSize(seq.frames[0].depth_path, true));
    // K.txt describes the colour images; a depth image of another size is the same view resized.
    seq.depth_camera = depth_size == size
                           ? seq.color_camera
                           : seq.color_camera.Scaled(depth_size.first, depth_size.second);
  }
  return MakeListedFrameSource(std::move(seq));
}

}  // namespace hybridmap::io_internal
