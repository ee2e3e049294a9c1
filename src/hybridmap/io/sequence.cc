#include "hybridmap/io/sequence.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <sstream>
#include <system_error>

#include "hybridmap/io/image_io.h"
#include "hybridmap/io/sequence_internal.h"
#include "hybridmap/io/text_util.h"

namespace hybridmap {

StatusOr<SequenceFormat> ParseSequenceFormat(std::string_view name) {
  std::string lower(name);
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower == "auto") return SequenceFormat::kAuto;
  if (lower == "hybridmap") return SequenceFormat::kHybridmap;
  if (lower == "tum") return SequenceFormat::kTumRgbd;
  if (lower == "scannet") return SequenceFormat::kScanNet;
  if (lower == "dvmvs") return SequenceFormat::kDeepVideoMvs;
  if (lower == "images") return SequenceFormat::kImages;
  if (lower == "video") return SequenceFormat::kVideo;
  return InvalidArgumentError(
      "unknown sequence format '" + std::string(name) +
      "'; expected one of auto, hybridmap, tum, scannet, dvmvs, images, video");
}

std::string_view SequenceFormatName(SequenceFormat format) {
  switch (format) {
    case SequenceFormat::kAuto:
      return "auto";
    case SequenceFormat::kHybridmap:
      return "hybridmap";
    case SequenceFormat::kTumRgbd:
      return "tum";
    case SequenceFormat::kScanNet:
      return "scannet";
    case SequenceFormat::kDeepVideoMvs:
      return "dvmvs";
    case SequenceFormat::kImages:
      return "images";
    case SequenceFormat::kVideo:
      return "video";
  }
  return "unknown";
}

namespace {

/// Why a folder of frame-*.color.* files is not the hybridmap layout, when it looks like one.
std::string HybridmapLayoutHint(const std::filesystem::path& dir) {
  std::error_code ec;
  long long lowest = -1;
  size_t jpeg = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (!name.starts_with("frame-")) continue;
    if (name.ends_with(".color.jpg") || name.ends_with(".color.jpeg")) ++jpeg;
    if (!name.ends_with(".color.png")) continue;
    const std::string digits = name.substr(6, name.size() - 6 - 10);
    if (digits.empty() || digits.size() > 9 ||
        !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
      continue;
    const long long n = std::stoll(digits);
    if (lowest < 0 || n < lowest) lowest = n;
  }
  std::string hint;
  if (lowest > 0) {
    hint += fmt::format(
        " (its colour frames start at frame-{:06d}.color.png; they must be "
        "numbered 0..N without gaps)",
        lowest);
  }
  if (jpeg > 0) {
    hint +=
        fmt::format(" ({} colour frames are JPEG, frame-*.color.jpg; the layout's are PNG)", jpeg);
  }
  return hint;
}

}  // namespace

StatusOr<SequenceFormat> DetectSequenceFormat(const std::filesystem::path& dir) {
  HM_RETURN_IF_ERROR(io_internal::CheckDirExists(dir, "sequence folder"));
  namespace fs = std::filesystem;
  std::error_code ec;
  const auto file = [&](const char* name) { return fs::is_regular_file(dir / name, ec); };
  const auto folder = [&](const char* name) { return fs::is_directory(dir / name, ec); };

  // Each layout's required entries (a trailing '/' for a folder).
  struct Layout {
    SequenceFormat format;
    std::vector<const char*> needs;
  };
  const std::vector<Layout> layouts = {
      {SequenceFormat::kHybridmap, {"calib.json", "frame-000000.color.png"}},
      {SequenceFormat::kTumRgbd, {"rgb.txt", "depth.txt", "groundtruth.txt"}},
      {SequenceFormat::kScanNet, {"color/", "pose/", "intrinsic/intrinsic_color.txt"}},
      {SequenceFormat::kDeepVideoMvs, {"images/", "poses.txt", "K.txt"}},
  };
  std::vector<SequenceFormat> matches;
  std::string report;  // per layout, what it lacks
  for (const Layout& layout : layouts) {
    std::string missing;
    for (const std::string need : layout.needs) {
      const bool is_folder = need.back() == '/';
      const bool found =
          is_folder ? folder(need.substr(0, need.size() - 1).c_str()) : file(need.c_str());
      if (!found) missing += (missing.empty() ? "" : ", ") + need;
    }
    if (missing.empty()) {
      matches.push_back(layout.format);
      continue;
    }
    report += fmt::format("\n  {}: missing {}", SequenceFormatName(layout.format), missing);
    if (layout.format == SequenceFormat::kHybridmap) report += HybridmapLayoutHint(dir);
  }
  if (matches.size() == 1) return matches.front();
  if (matches.empty()) {
    return NotFoundError("no known sequence layout in '" + dir.string() +
                         "'; each layout and what it lacks:" + report +
                         "\n(docs/usage.md describes the layouts)");
  }
  std::string names;
  for (const SequenceFormat f : matches) {
    if (!names.empty()) names += ", ";
    names += SequenceFormatName(f);
  }
  return InvalidArgumentError("sequence folder '" + dir.string() + "' matches several layouts (" +
                              names + "); choose one explicitly");
}

bool IsVideoFile(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const char* e : {".mp4", ".mkv", ".mov", ".avi", ".webm", ".h264", ".264", ".m4v", ".ts"}) {
    if (ext == e) return true;
  }
  return false;
}

StatusOr<std::unique_ptr<FrameSource>> OpenSequence(const std::filesystem::path& dir,
                                                    SequenceFormat format,
                                                    const UnposedInputOptions& unposed) {
  if (format == SequenceFormat::kAuto) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(dir, ec) && IsVideoFile(dir)) {
      format = SequenceFormat::kVideo;
    } else {
      HM_ASSIGN_OR_RETURN(format, DetectSequenceFormat(dir));
    }
  }
  if (format == SequenceFormat::kImages || format == SequenceFormat::kVideo) {
    if (unposed.calibration.empty()) {
      return InvalidArgumentError(fmt::format(
          "'{}' ({}) has no camera calibration: give one (a file, or a preset such as tello)",
          dir.string(), SequenceFormatName(format)));
    }
    if (format == SequenceFormat::kVideo) return io_internal::OpenVideo(dir, unposed);
    return io_internal::OpenImageFolder(dir, unposed);
  }
  HM_RETURN_IF_ERROR(io_internal::CheckDirExists(dir, "sequence folder"));
  switch (format) {
    case SequenceFormat::kHybridmap:
      return io_internal::OpenHybridmapSequence(dir);
    case SequenceFormat::kTumRgbd:
      return io_internal::OpenTumSequence(dir);
    case SequenceFormat::kScanNet:
      return io_internal::OpenScanNetSequence(dir);
    case SequenceFormat::kDeepVideoMvs:
      return io_internal::OpenDeepVideoMvsSequence(dir);
    case SequenceFormat::kAuto:
    case SequenceFormat::kImages:
    case SequenceFormat::kVideo:
      break;
  }
  return InternalError("unhandled sequence format");
}

StatusOr<TimedPose> FrameSource::ReadPose(int i) const {
  HM_ASSIGN_OR_RETURN(const Frame frame, Read(i));
  return TimedPose{frame.timestamp_s, frame.world_from_camera};
}

StatusOr<Trajectory> SequenceTrajectory(const FrameSource& source) {
  Trajectory trajectory;
  for (int i = 0; i < source.size(); ++i) {
    HM_ASSIGN_OR_RETURN(TimedPose p, source.ReadPose(i));
    trajectory.push_back(p);
  }
  return trajectory;
}

namespace io_internal {
namespace {

class ListedFrameSource final : public FrameSource {
 public:
  explicit ListedFrameSource(ListedSequence sequence) : sequence_(std::move(sequence)) {}

  int size() const override { return static_cast<int>(sequence_.frames.size()); }
  std::string name() const override { return sequence_.name; }
  bool has_depth() const override { return sequence_.has_depth; }
  bool has_poses() const override { return sequence_.has_poses; }

  StatusOr<TimedPose> ReadPose(int i) const override {
    if (i < 0 || i >= size()) {
      return InvalidArgumentError("frame position " + std::to_string(i) + " is outside [0, " +
                                  std::to_string(size()) + ") of sequence " + sequence_.name);
    }
    const FrameEntry& entry = sequence_.frames[static_cast<size_t>(i)];
    return TimedPose{entry.timestamp_s, entry.world_from_camera};
  }

  StatusOr<Frame> Read(int i) const override {
    if (i < 0 || i >= size()) {
      return InvalidArgumentError("frame position " + std::to_string(i) + " is outside [0, " +
                                  std::to_string(size()) + ") of sequence " + sequence_.name);
    }
    const FrameEntry& entry = sequence_.frames[static_cast<size_t>(i)];
    Frame frame;
    frame.index = entry.index;
    frame.timestamp_s = entry.timestamp_s;
    frame.world_from_camera = entry.world_from_camera;
    frame.color_camera = sequence_.color_camera;
    HM_ASSIGN_OR_RETURN(frame.color, ReadColorImage(entry.color_path));
    if (sequence_.undistorter != nullptr) {
      StatusOr<ColorImage> undistorted = sequence_.undistorter->Apply(frame.color);
      if (!undistorted.ok()) return undistorted.status().WithContext(Quoted(entry.color_path));
      frame.color = std::move(*undistorted);
    }
    HM_RETURN_IF_ERROR(CheckSize(entry.color_path, frame.color.width(), frame.color.height(),
                                 sequence_.color_camera));
    if (!entry.mask_path.empty()) {
      HM_ASSIGN_OR_RETURN(Mask mask, ReadMaskPng(entry.mask_path));
      HM_RETURN_IF_ERROR(
          CheckSize(entry.mask_path, mask.width(), mask.height(), sequence_.color_camera));
      frame.people_mask = std::move(mask);
    }
    if (sequence_.has_depth && !entry.depth_path.empty()) {
      HM_ASSIGN_OR_RETURN(DepthImage depth, ReadDepthPng(entry.depth_path, sequence_.depth_scale));
      HM_RETURN_IF_ERROR(
          CheckSize(entry.depth_path, depth.width(), depth.height(), sequence_.depth_camera));
      if (!(sequence_.all_zero_depth_is_absent && CountValid(depth) == 0)) {
        frame.depth = std::move(depth);
        frame.depth_camera = sequence_.depth_camera;
      }
    }
    return frame;
  }

 private:
  static Status CheckSize(const std::filesystem::path& path, int width, int height,
                          const PinholeCamera& camera) {
    if (width != camera.width || height != camera.height) {
      return InvalidArgumentError("image '" + path.string() + "' is " + std::to_string(width) +
                                  "x" + std::to_string(height) + ", but the sequence's camera is " +
                                  std::to_string(camera.width) + "x" +
                                  std::to_string(camera.height));
    }
    return Status::Ok();
  }

  ListedSequence sequence_;
};

}  // namespace

std::unique_ptr<FrameSource> MakeListedFrameSource(ListedSequence sequence) {
  return std::make_unique<ListedFrameSource>(std::move(sequence));
}

Status CheckFileExists(const std::filesystem::path& path, std::string_view what) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return NotFoundError(std::string(what) + " '" + path.string() + "' does not exist");
  }
  return Status::Ok();
}

Status CheckDirExists(const std::filesystem::path& path, std::string_view what) {
  std::error_code ec;
  if (!std::filesystem::is_directory(path, ec)) {
    return NotFoundError(std::string(what) + " '" + path.string() +
                         "' does not exist or is not a folder");
  }
  return Status::Ok();
}

StatusOr<std::vector<NumberedFile>> ListNumberedFiles(const std::filesystem::path& dir,
                                                      const std::vector<std::string>& exts) {
  HM_RETURN_IF_ERROR(CheckDirExists(dir, "folder"));
  const auto lower = [](std::string s) {
    std::transform(s.begin(), s.end(), s.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s;
  };
  std::map<long long, std::filesystem::path> by_number;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file(ec)) continue;
    const std::string ext = lower(entry.path().extension().string());
    if (std::find(exts.begin(), exts.end(), ext) == exts.end()) continue;
    const std::string stem = entry.path().stem().string();
    if (stem.empty() || stem.size() > 15 ||
        !std::all_of(stem.begin(), stem.end(), [](unsigned char c) { return std::isdigit(c); })) {
      continue;
    }
    const long long number = std::stoll(stem);
    const auto [it, inserted] = by_number.emplace(number, entry.path());
    if (!inserted) {
      return InvalidArgumentError("files '" + it->second.string() + "' and '" +
                                  entry.path().string() + "' have the same frame number " +
                                  std::to_string(number));
    }
  }
  if (ec) return IoError("cannot list folder '" + dir.string() + "': " + ec.message());
  std::vector<NumberedFile> files;
  files.reserve(by_number.size());
  for (const auto& [number, path] : by_number) files.push_back({number, path});
  return files;
}

StatusOr<std::pair<int, int>> ImageSize(const std::filesystem::path& path, bool depth) {
  if (depth) {
    HM_ASSIGN_OR_RETURN(const DepthImage image, ReadDepthPng(path));
    return std::pair<int, int>(image.width(), image.height());
  }
  HM_ASSIGN_OR_RETURN(const ColorImage image, ReadColorImage(path));
  return std::pair<int, int>(image.width(), image.height());
}

StatusOr<PinholeCamera> CameraFromK(const Eigen::Matrix3d& k, int width, int height,
                                    const std::string& source) {
  constexpr double kTol = 1e-6;
  if (std::abs(k(0, 1)) > kTol || std::abs(k(1, 0)) > kTol || std::abs(k(2, 0)) > kTol ||
      std::abs(k(2, 1)) > kTol || std::abs(k(2, 2) - 1.0) > kTol) {
    std::ostringstream m;
    m << source << ": not a pinhole intrinsic matrix [fx 0 cx; 0 fy cy; 0 0 1]: [" << k(0, 0) << " "
      << k(0, 1) << " " << k(0, 2) << "; " << k(1, 0) << " " << k(1, 1) << " " << k(1, 2) << "; "
      << k(2, 0) << " " << k(2, 1) << " " << k(2, 2) << "]";
    return InvalidArgumentError(m.str());
  }
  PinholeCamera camera;
  camera.width = width;
  camera.height = height;
  camera.fx = k(0, 0);
  camera.fy = k(1, 1);
  camera.cx = k(0, 2);
  camera.cy = k(1, 2);
  const Status valid = camera.Validate();
  if (!valid.ok()) return valid.WithContext(source);
  return camera;
}

std::string FolderName(const std::filesystem::path& dir) {
  std::filesystem::path p = dir.lexically_normal();
  if (p.has_filename()) return p.filename().string();
  return p.parent_path().filename().string();
}

}  // namespace io_internal
}  // namespace hybridmap
