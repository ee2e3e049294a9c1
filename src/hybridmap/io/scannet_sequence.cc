// ScanNet exported layout (SensReader output): color/N.jpg, depth/N.png (16-bit mm), pose/N.txt
// (4x4 camera-to-world), intrinsic/intrinsic_color.txt and intrinsic/intrinsic_depth.txt (4x4).

#include "hybridmap/core/log.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/io/sequence_internal.h"
#include "hybridmap/io/text_util.h"

namespace hybridmap::io_internal {
namespace {

namespace fs = std::filesystem;

constexpr double kScanNetFps = 30.0;

StatusOr<PinholeCamera> ReadIntrinsic(const fs::path& path, const fs::path& first_image,
                                      bool depth) {
  HM_RETURN_IF_ERROR(CheckFileExists(path, "ScanNet intrinsics"));
  HM_ASSIGN_OR_RETURN(const Eigen::Matrix4d m, ReadMatrix4File(path));
  HM_ASSIGN_OR_RETURN(const auto size, ImageSize(first_image, depth));
  return CameraFromK(m.topLeftCorner<3, 3>(), size.first, size.second, Quoted(path));
}

}  // namespace

StatusOr<std::unique_ptr<FrameSource>> OpenScanNetSequence(const fs::path& dir) {
  HM_RETURN_IF_ERROR(CheckDirExists(dir, "sequence folder"));
  HM_RETURN_IF_ERROR(CheckDirExists(dir / "color", "ScanNet colour folder"));
  HM_RETURN_IF_ERROR(CheckDirExists(dir / "pose", "ScanNet pose folder"));
  HM_ASSIGN_OR_RETURN(const std::vector<NumberedFile> colors,
                      ListNumberedFiles(dir / "color", {".jpg", ".jpeg", ".png"}));
  if (colors.empty()) {
    return NotFoundError("ScanNet colour folder '" + (dir / "color").string() +
                         "' has no numbered images (expected 0.jpg, 1.jpg, ...)");
  }
  std::error_code ec;
  const bool has_depth = fs::is_directory(dir / "depth", ec);

  ListedSequence seq;
  seq.name = "scannet:" + FolderName(dir);
  seq.has_depth = has_depth;
  seq.depth_scale = kMillimetreDepthScale;
  int invalid_poses = 0;
  for (const NumberedFile& color : colors) {
    const std::string stem = color.path.stem().string();
    const fs::path pose_path = dir / "pose" / (stem + ".txt");
    HM_RETURN_IF_ERROR(CheckFileExists(pose_path, "ScanNet pose file"));
    HM_ASSIGN_OR_RETURN(const Eigen::Matrix4d m, ReadMatrix4File(pose_path));
    if (!AllFinite(m)) {
      ++invalid_poses;  // ScanNet marks lost tracking with -inf poses.
      continue;
    }
    StatusOr<Rigid3d> pose = Rigid3d::FromMatrix(m);
    if (!pose.ok())
      return pose.status().WithContext("ScanNet pose file '" + pose_path.string() + "'");
    FrameEntry entry;
    entry.index = static_cast<int>(color.number);
    entry.timestamp_s = static_cast<double>(color.number) / kScanNetFps;
    entry.color_path = color.path;
    entry.world_from_camera = *pose;
    if (has_depth) {
      entry.depth_path = dir / "depth" / (stem + ".png");
      HM_RETURN_IF_ERROR(CheckFileExists(entry.depth_path, "ScanNet depth image"));
    }
    seq.frames.push_back(std::move(entry));
  }
  HM_LOG_WARN(
      "ScanNet sequence '{}': an exported folder has no timestamps, so frames are taken at "
      "ScanNet's {:g} fps from their numbers (frame n at n/{:g} s)",
      dir.string(), kScanNetFps, kScanNetFps);
  if (invalid_poses > 0) {
    HM_LOG_WARN("ScanNet sequence '{}': skipped {} of {} frames whose pose is inf/nan",
                dir.string(), invalid_poses, colors.size());
  }
  if (seq.frames.empty()) {
    return InvalidArgumentError("ScanNet sequence '" + dir.string() + "': all " +
                                std::to_string(colors.size()) + " poses are inf/nan");
  }
  HM_ASSIGN_OR_RETURN(seq.color_camera, ReadIntrinsic(dir / "intrinsic" / "intrinsic_color.txt",
                                                      seq.frames[0].color_path, false));
  if (has_depth) {
    HM_ASSIGN_OR_RETURN(seq.depth_camera, ReadIntrinsic(dir / "intrinsic" / "intrinsic_depth.txt",
                                                        seq.frames[0].depth_path, true));
  }
  return MakeListedFrameSource(std::move(seq));
}

}  // namespace hybridmap::io_internal
