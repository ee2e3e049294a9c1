// TUM RGB-D benchmark layout: rgb.txt, depth.txt ("timestamp filename"), groundtruth.txt
// ("t tx ty tz qx qy qz qw"), 16-bit depth with 5000 units per metre.

#include <algorithm>
#include <cctype>
#include <cmath>

#include "hybridmap/core/log.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/io/sequence_internal.h"
#include "hybridmap/io/text_util.h"
#include "hybridmap/io/trajectory_io.h"

namespace hybridmap::io_internal {
namespace {

namespace fs = std::filesystem;

constexpr double kTumDepthScale = 5000.0;
constexpr double kMaxAssociationGapS = 0.02;

struct TimedFile {
  double t = 0;
  fs::path path;
  int line = 0;
};

StatusOr<std::vector<TimedFile>> ReadFileList(const fs::path& dir, const char* name) {
  const fs::path path = dir / name;
  HM_ASSIGN_OR_RETURN(const std::string text, ReadTextFile(path));
  std::vector<TimedFile> files;
  for (const auto& [line, tokens] : DataLines(text)) {
    TimedFile f;
    if (tokens.size() != 2 || !ParseDouble(tokens[0], &f.t) || !std::isfinite(f.t)) {
      return DataLossError(path.string() + ":" + std::to_string(line) +
                           ": expected 'timestamp filename'");
    }
    f.path = dir / std::string(tokens[1]);
    f.line = line;
    files.push_back(std::move(f));
  }
  if (files.empty()) return DataLossError(Quoted(path) + " lists no images");
  return files;
}

// Index of the depth image nearest in time to t, or -1 when none is within the gap.
int NearestDepth(const std::vector<TimedFile>& depths, double t) {
  const auto it = std::lower_bound(depths.begin(), depths.end(), t,
                                   [](const TimedFile& f, double time) { return f.t < time; });
  int best = -1;
  double best_gap = kMaxAssociationGapS;
  for (auto c : {it, it == depths.begin() ? it : it - 1}) {
    if (c == depths.end()) continue;
    const double gap = std::abs(c->t - t);
    if (gap <= best_gap) {
      best_gap = gap;
      best = static_cast<int>(c - depths.begin());
    }
  }
  return best;
}

StatusOr<PinholeCamera> TumCamera(const fs::path& dir, int width, int height) {
  for (const char* name : {"calib.txt", "intrinsics.txt"}) {
    const fs::path path = dir / name;
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) continue;
    HM_ASSIGN_OR_RETURN(const std::string text, ReadTextFile(path));
    const auto lines = DataLines(text);
    if (lines.empty()) return DataLossError(Quoted(path) + " is empty");
    const auto& [line, tokens] = lines.front();
    double v[4];
    bool ok = tokens.size() >= 4;
    for (size_t k = 0; ok && k < 4; ++k) ok = ParseDouble(tokens[k], &v[k]);
    if (!ok) {
      return DataLossError(path.string() + ":" + std::to_string(line) + ": expected 'fx fy cx cy'");
    }
    Eigen::Matrix3d k;
    k << v[0], 0, v[2], 0, v[1], v[3], 0, 0, 1;
    return CameraFromK(k, width, height, path.string() + ":" + std::to_string(line));
  }
  std::string folder = FolderName(dir);
  std::transform(folder.begin(), folder.end(), folder.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  const auto has = [&](const char* a, const char* b) {
    return folder.find(a) != std::string::npos || folder.find(b) != std::string::npos;
  };
  double fx = 525.0, fy = 525.0, cx = 319.5, cy = 239.5;
  const char* which = "the ROS default";
  if (has("freiburg1", "fr1")) {
    fx = 517.3, fy = 516.5, cx = 318.6, cy = 255.3, which = "TUM freiburg1";
  } else if (has("freiburg2", "fr2")) {
    fx = 520.9, fy = 521.0, cx = 325.1, cy = 249.7, which = "TUM freiburg2";
  } else if (has("freiburg3", "fr3")) {
    fx = 535.4, fy = 539.2, cx = 320.1, cy = 247.6, which = "TUM freiburg3";
  }
  HM_LOG_WARN(
      "TUM sequence '{}' has no calib.txt or intrinsics.txt; using {} intrinsics fx={} fy={} "
      "cx={} cy={}",
      dir.string(), which, fx, fy, cx, cy);
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return CameraFromK(k, width, height,
                     std::string(which) + " intrinsics for '" + dir.string() + "'");
}

}  // namespace

StatusOr<std::unique_ptr<FrameSource>> OpenTumSequence(const fs::path& dir) {
  HM_RETURN_IF_ERROR(CheckDirExists(dir, "sequence folder"));
  HM_ASSIGN_OR_RETURN(const std::vector<TimedFile> rgbs, ReadFileList(dir, "rgb.txt"));
  HM_ASSIGN_OR_RETURN(std::vector<TimedFile> depths, ReadFileList(dir, "depth.txt"));
  std::stable_sort(depths.begin(), depths.end(),
                   [](const TimedFile& a, const TimedFile& b) { return a.t < b.t; });
  HM_ASSIGN_OR_RETURN(const Trajectory poses, ReadTumTrajectory(dir / "groundtruth.txt"));

  ListedSequence seq;
  seq.name = "tum:" + FolderName(dir);
  seq.has_depth = true;
  seq.depth_scale = kTumDepthScale;
  int no_pose = 0, no_depth = 0;
  for (size_t i = 0; i < rgbs.size(); ++i) {
    const TimedFile& rgb = rgbs[i];
    FrameEntry entry;
    if (!InterpolatePose(poses, rgb.t, &entry.world_from_camera)) {
      ++no_pose;
      continue;
    }
    const int d = NearestDepth(depths, rgb.t);
    if (d < 0) {
      ++no_depth;
      continue;
    }
    HM_RETURN_IF_ERROR(CheckFileExists(
        rgb.path, (dir / "rgb.txt").string() + ":" + std::to_string(rgb.line) + ": image"));
    const TimedFile& depth = depths[static_cast<size_t>(d)];
    HM_RETURN_IF_ERROR(CheckFileExists(
        depth.path,
        (dir / "depth.txt").string() + ":" + std::to_string(depth.line) + ": depth image"));
    entry.index = static_cast<int>(i);
    entry.timestamp_s = rgb.t;
    entry.color_path = rgb.path;
    entry.depth_path = depth.path;
    seq.frames.push_back(std::move(entry));
  }
  if (no_pose > 0 || no_depth > 0) {
    HM_LOG_INFO(
        "TUM sequence '{}': dropped {} of {} frames ({} outside the ground truth, {} "
        "without depth within {} s)",
        dir.string(), no_pose + no_depth, rgbs.size(), no_pose, no_depth, kMaxAssociationGapS);
  }
  if (seq.frames.empty()) {
    return InvalidArgumentError("TUM sequence '" + dir.string() +
                                "' has no frame with both ground truth and depth (" +
                                std::to_string(no_pose) + " outside the ground-truth time range, " +
                                std::to_string(no_depth) + " without a depth image within 0.02 s)");
  }
  HM_ASSIGN_OR_RETURN(const auto size, ImageSize(seq.frames[0].color_path, false));
  HM_ASSIGN_OR_RETURN(seq.color_camera, TumCamera(dir, size.first, size.second));
  HM_ASSIGN_OR_RETURN(const auto depth_size, ImageSize(seq.frames[0].depth_path, true));
  if (depth_size != size) {
    return InvalidArgumentError("TUM depth image '" + seq.frames[0].depth_path.string() + "' is " +
                                std::to_string(depth_size.first) + "x" +
                                std::to_string(depth_size.second) + ", colour image '" +
                                seq.frames[0].color_path.string() + "' is " +
                                std::to_string(size.first) + "x" + std::to_string(size.second));
  }
  seq.depth_camera = seq.color_camera;
  return MakeListedFrameSource(std::move(seq));
}

}  // namespace hybridmap::io_internal
