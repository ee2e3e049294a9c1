// Reader and writer of the original system's sequence layout (see sequence_writer.h).

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <system_error>

#include "hybridmap/core/log.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/io/json_io.h"
#include "hybridmap/io/sequence_internal.h"
#include "hybridmap/io/sequence_writer.h"
#include "hybridmap/io/text_util.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;
using io_internal::Quoted;

constexpr double kDefaultFps = 30.0;

std::string FrameFileName(int number, const char* suffix) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "frame-%06d.%s", number, suffix);
  return buffer;
}

StatusOr<PinholeCamera> ParseCalibCamera(const nlohmann::json& section, const fs::path& path,
                                         const std::string& name) {
  if (!section.is_object()) {
    return InvalidArgumentError(Quoted(path) + ": field '" + name +
                                "' must be an object with width, height, fx, fy, cx, cy");
  }
  PinholeCamera camera;
  const auto number = [&](const char* key, bool integer, double* out) -> Status {
    const std::string field = name + "." + key;
    if (!section.contains(key)) {
      return InvalidArgumentError(Quoted(path) + ": field '" + field + "' is missing");
    }
    const nlohmann::json& v = section.at(key);
    if (!v.is_number() || (integer && !v.is_number_integer())) {
      return InvalidArgumentError(Quoted(path) + ": field '" + field + "' must be " +
                                  (integer ? "an integer" : "a number") + ", got " + v.dump());
    }
    *out = v.get<double>();
    return Status::Ok();
  };
  double width = 0, height = 0;
  HM_RETURN_IF_ERROR(number("width", true, &width));
  HM_RETURN_IF_ERROR(number("height", true, &height));
  HM_RETURN_IF_ERROR(number("fx", false, &camera.fx));
  HM_RETURN_IF_ERROR(number("fy", false, &camera.fy));
  HM_RETURN_IF_ERROR(number("cx", false, &camera.cx));
  HM_RETURN_IF_ERROR(number("cy", false, &camera.cy));
  if (width < 1 || height < 1 || width > 1e6 || height > 1e6) {
    return InvalidArgumentError(Quoted(path) + ": field '" + name + "' has an invalid size " +
                                std::to_string(width) + "x" + std::to_string(height));
  }
  camera.width = static_cast<int>(width);
  camera.height = static_cast<int>(height);
  const Status valid = camera.Validate();
  if (!valid.ok()) return valid.WithContext(Quoted(path) + ": field '" + name + "'");
  return camera;
}

nlohmann::json CalibCameraJson(const PinholeCamera& c) {
  return {{"width", c.width}, {"height", c.height}, {"fx", c.fx},
          {"fy", c.fy},       {"cx", c.cx},         {"cy", c.cy}};
}

// Parses "frame-NNNNNN.color.png"; false for any other name.
bool ParseColorFileName(const std::string& name, long long* number) {
  static const std::string kPrefix = "frame-";
  static const std::string kSuffix = ".color.png";
  if (name.size() < kPrefix.size() + kSuffix.size() + 6) return false;
  if (name.compare(0, kPrefix.size(), kPrefix) != 0) return false;
  if (name.compare(name.size() - kSuffix.size(), kSuffix.size(), kSuffix) != 0) return false;
  const std::string digits =
      name.substr(kPrefix.size(), name.size() - kPrefix.size() - kSuffix.size());
  if (digits.size() > 9) return false;
  for (const char c : digits) {
    if (c < '0' || c > '9') return false;
  }
  *number = std::stoll(digits);
  return true;
}

StatusOr<Rigid3d> ReadPoseFile(const fs::path& path) {
  HM_ASSIGN_OR_RETURN(Eigen::Matrix4d m, io_internal::ReadMatrix4File(path));
  // A world_from_camera matrix in column-vector form ends in 0 0 0 1; anything else (say the
  // transpose, a row-vector matrix with its translation in the last row) is refused, not fixed.
  const Eigen::RowVector4d last = m.row(3);
  if ((last - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-6) {
    return InvalidArgumentError(fmt::format(
        "pose file '{}' line 4 is '{} {} {} {}', not '0 0 0 1': poses are 4x4 world_from_camera "
        "matrices for column vectors (a row-vector matrix is their transpose)",
        path.string(), last[0], last[1], last[2], last[3]));
  }
  m.row(3) << 0, 0, 0, 1;
  if (!io_internal::AllFinite(m)) {
    return InvalidArgumentError("pose file '" + path.string() + "' contains inf or nan");
  }
  StatusOr<Rigid3d> pose = Rigid3d::FromMatrix(m);
  if (!pose.ok()) return pose.status().WithContext("pose file '" + path.string() + "'");
  return pose;
}

StatusOr<std::map<int, double>> ReadTimestamps(const fs::path& path, int frame_count) {
  HM_ASSIGN_OR_RETURN(const std::string text, io_internal::ReadTextFile(path));
  const std::vector<std::string_view> lines = io_internal::SplitLines(text);
  std::map<int, double> timestamps;
  for (size_t l = 0; l < lines.size(); ++l) {
    const int line_number = static_cast<int>(l) + 1;
    const std::string where = path.string() + ":" + std::to_string(line_number);
    const std::vector<std::string_view> tokens = io_internal::SplitWhitespace(lines[l]);
    if (tokens.empty() || tokens.front().front() == '#') continue;
    long long index = 0;
    double t = 0;
    if (tokens.size() != 2 || !io_internal::ParseInt(tokens[0], &index) ||
        !io_internal::ParseDouble(tokens[1], &t) || !std::isfinite(t)) {
      return DataLossError(where + ": expected 'index timestamp_s', got '" + std::string(lines[l]) +
                           "'");
    }
    if (index < 0 || index >= frame_count) {
      return InvalidArgumentError(where + ": frame index " + std::to_string(index) +
                                  " is outside the sequence's " + std::to_string(frame_count) +
                                  " frames");
    }
    if (!timestamps.emplace(static_cast<int>(index), t).second) {
      return InvalidArgumentError(where + ": duplicate timestamp for frame " +
                                  std::to_string(index));
    }
  }
  for (int i = 0; i < frame_count; ++i) {
    if (!timestamps.contains(i)) {
      return InvalidArgumentError(Quoted(path) + " has no timestamp for frame " +
                                  std::to_string(i));
    }
  }
  return timestamps;
}

std::string FormatPose(const Rigid3d& pose) {
  const Eigen::Matrix4d m = pose.Matrix();
  std::string text;
  char buffer[128];
  for (int r = 0; r < 4; ++r) {
    std::snprintf(buffer, sizeof(buffer), "%.17g %.17g %.17g %.17g\n", m(r, 0), m(r, 1), m(r, 2),
                  m(r, 3));
    text += buffer;
  }
  return text;
}

Status WriteTextFile(const fs::path& path, const std::string& text, bool append) {
  std::ofstream out(path, std::ios::binary | (append ? std::ios::app : std::ios::trunc));
  if (!out) return IoError("cannot open '" + path.string() + "' for writing");
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  out.close();
  if (!out) return IoError("error while writing '" + path.string() + "'");
  return Status::Ok();
}

}  // namespace

namespace io_internal {

StatusOr<std::unique_ptr<FrameSource>> OpenHybridmapSequence(const fs::path& dir) {
  HM_RETURN_IF_ERROR(CheckDirExists(dir, "sequence folder"));
  const fs::path calib_path = dir / "calib.json";
  HM_ASSIGN_OR_RETURN(const nlohmann::json calib, ReadJsonFile(calib_path));
  if (!calib.is_object() || !calib.contains("colour")) {
    return InvalidArgumentError(
        Quoted(calib_path) + ": field 'colour' is missing" +
        (calib.is_object() && calib.contains("color") ? " (found 'color': the key is 'colour')"
                                                      : "") +
        "; the layout is {\"colour\": {\"width\": W, \"height\": H, \"fx\": .., \"fy\": .., "
        "\"cx\": .., \"cy\": ..}, \"depth\": {the same, optional}} (docs/usage.md)");
  }
  ListedSequence seq;
  seq.name = "hybridmap:" + FolderName(dir);
  seq.depth_scale = kMillimetreDepthScale;
  seq.all_zero_depth_is_absent = true;
  HM_ASSIGN_OR_RETURN(seq.color_camera, ParseCalibCamera(calib.at("colour"), calib_path, "colour"));
  seq.depth_camera = seq.color_camera;
  if (calib.contains("depth") && !calib.at("depth").is_null()) {
    HM_ASSIGN_OR_RETURN(seq.depth_camera, ParseCalibCamera(calib.at("depth"), calib_path, "depth"));
  }

  // Frame numbers from the colour files: must be 0 .. n-1.
  std::set<long long> numbers;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    long long number = 0;
    if (entry.is_regular_file(ec) &&
        ParseColorFileName(entry.path().filename().string(), &number)) {
      if (!numbers.insert(number).second) {
        return InvalidArgumentError("sequence folder '" + dir.string() +
                                    "' has two colour files for frame " + std::to_string(number));
      }
    }
  }
  if (ec) return IoError("cannot list '" + dir.string() + "': " + ec.message());
  if (numbers.empty()) {
    return NotFoundError("sequence folder '" + dir.string() +
                         "' has no frames (expected frame-000000.color.png, ...)");
  }
  const int n = static_cast<int>(numbers.size());
  if (*numbers.rbegin() != n - 1) {
    long long expected = 0;
    for (const long long number : numbers) {
      if (number != expected) break;
      ++expected;
    }
    return NotFoundError("sequence folder '" + dir.string() + "': frames must be numbered 0.." +
                         std::to_string(n - 1) + " without gaps, but '" +
                         (dir / FrameFileName(static_cast<int>(expected), "color.png")).string() +
                         "' is missing (highest frame is " + std::to_string(*numbers.rbegin()) +
                         ")");
  }

  std::map<int, double> timestamps;
  const fs::path timestamps_path = dir / "timestamps.txt";
  if (fs::exists(timestamps_path, ec)) {
    HM_ASSIGN_OR_RETURN(timestamps, ReadTimestamps(timestamps_path, n));
  } else {
    HM_LOG_WARN(
        "sequence '{}' has no timestamps.txt: its frames are taken as {:g} fps (frame i at "
        "i/{:g} s)",
        dir.string(), kDefaultFps, kDefaultFps);
  }

  int depth_count = 0;
  for (int i = 0; i < n; ++i) {
    FrameEntry entry;
    entry.index = i;
    entry.timestamp_s = timestamps.empty() ? i / kDefaultFps : timestamps.at(i);
    entry.color_path = dir / FrameFileName(i, "color.png");
    const fs::path depth_path = dir / FrameFileName(i, "depth.png");
    if (fs::is_regular_file(depth_path, ec)) {
      entry.depth_path = depth_path;
      ++depth_count;
    }
    const fs::path mask_path = dir / FrameFileName(i, "mask.png");
    if (fs::is_regular_file(mask_path, ec)) entry.mask_path = mask_path;
    const fs::path pose_path = dir / FrameFileName(i, "pose.txt");
    HM_RETURN_IF_ERROR(CheckFileExists(pose_path, "pose file"));
    HM_ASSIGN_OR_RETURN(entry.world_from_camera, ReadPoseFile(pose_path));
    seq.frames.push_back(std::move(entry));
  }
  if (depth_count != 0 && depth_count != n) {
    for (const FrameEntry& entry : seq.frames) {
      if (entry.depth_path.empty()) {
        return NotFoundError("depth file '" +
                             (dir / FrameFileName(entry.index, "depth.png")).string() +
                             "' is missing while " + std::to_string(depth_count) + " of " +
                             std::to_string(n) + " frames have depth");
      }
    }
  }
  seq.has_depth = depth_count == n;

  // Image sizes must agree with calib.json (checked here on frame 0, on every Read later).
  HM_ASSIGN_OR_RETURN(const auto color_size, ImageSize(seq.frames[0].color_path, false));
  if (color_size.first != seq.color_camera.width || color_size.second != seq.color_camera.height) {
    return InvalidArgumentError(
        "image '" + seq.frames[0].color_path.string() + "' is " + std::to_string(color_size.first) +
        "x" + std::to_string(color_size.second) + ", but '" + calib_path.string() +
        "' says colour is " + std::to_string(seq.color_camera.width) + "x" +
        std::to_string(seq.color_camera.height));
  }
  if (seq.has_depth) {
    HM_ASSIGN_OR_RETURN(const auto depth_size, ImageSize(seq.frames[0].depth_path, true));
    if (depth_size.first != seq.depth_camera.width ||
        depth_size.second != seq.depth_camera.height) {
      return InvalidArgumentError(
          "depth image '" + seq.frames[0].depth_path.string() + "' is " +
          std::to_string(depth_size.first) + "x" + std::to_string(depth_size.second) + ", but '" +
          calib_path.string() + "' says depth is " + std::to_string(seq.depth_camera.width) + "x" +
          std::to_string(seq.depth_camera.height) +
          (calib.contains("depth") ? "" : " (no 'depth' section: the colour camera is used)"));
    }
  }
  return MakeListedFrameSource(std::move(seq));
}

}  // namespace io_internal

StatusOr<SequenceWriter> SequenceWriter::Create(const fs::path& dir,
                                                const PinholeCamera& color_camera,
                                                const std::optional<PinholeCamera>& depth_camera) {
  const Status color_ok = color_camera.Validate();
  if (!color_ok.ok()) return color_ok.WithContext("SequenceWriter colour camera");
  if (depth_camera.has_value()) {
    const Status depth_ok = depth_camera->Validate();
    if (!depth_ok.ok()) return depth_ok.WithContext("SequenceWriter depth camera");
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return IoError("cannot create folder '" + dir.string() + "': " + ec.message());
  if (fs::exists(dir / FrameFileName(0, "color.png"), ec)) {
    return FailedPreconditionError("folder '" + dir.string() +
                                   "' already holds a sequence (frame-000000.color.png exists)");
  }
  nlohmann::json calib;
  calib["colour"] = CalibCameraJson(color_camera);
  if (depth_camera.has_value()) calib["depth"] = CalibCameraJson(*depth_camera);
  HM_RETURN_IF_ERROR(WriteJsonFile(dir / "calib.json", calib, 4));
  HM_RETURN_IF_ERROR(WriteTextFile(dir / "timestamps.txt", "", false));
  return SequenceWriter(dir, color_camera, depth_camera);
}

Status SequenceWriter::Write(const Frame& frame) {
  const int number = frames_written_;
  if (frame.color.width() != color_camera_.width || frame.color.height() != color_camera_.height) {
    return InvalidArgumentError("frame " + std::to_string(number) + ": colour image is " +
                                std::to_string(frame.color.width()) + "x" +
                                std::to_string(frame.color.height()) + ", the writer's camera is " +
                                color_camera_.ToString());
  }
  if (frame.depth.has_value()) {
    if (!depth_camera_.has_value()) {
      return FailedPreconditionError("frame " + std::to_string(number) +
                                     " has depth, but the SequenceWriter for '" + dir_.string() +
                                     "' was created without a depth camera");
    }
    if (frame.depth->width() != depth_camera_->width ||
        frame.depth->height() != depth_camera_->height) {
      return InvalidArgumentError("frame " + std::to_string(number) + ": depth image is " +
                                  std::to_string(frame.depth->width()) + "x" +
                                  std::to_string(frame.depth->height()) +
                                  ", the writer's depth camera is " + depth_camera_->ToString());
    }
  }
  if (!std::isfinite(frame.timestamp_s)) {
    return InvalidArgumentError("frame " + std::to_string(number) + " has a non-finite timestamp");
  }
  HM_RETURN_IF_ERROR(WriteColorPng(dir_ / FrameFileName(number, "color.png"), frame.color));
  if (depth_camera_.has_value()) {
    const fs::path depth_path = dir_ / FrameFileName(number, "depth.png");
    if (frame.depth.has_value()) {
      HM_RETURN_IF_ERROR(WriteDepthPng(depth_path, *frame.depth));
    } else {
      HM_RETURN_IF_ERROR(
          WriteDepthPng(depth_path, DepthImage(depth_camera_->width, depth_camera_->height)));
    }
  }
  HM_RETURN_IF_ERROR(WriteTextFile(dir_ / FrameFileName(number, "pose.txt"),
                                   FormatPose(frame.world_from_camera), false));
  char line[64];
  std::snprintf(line, sizeof(line), "%d %.17g\n", number, frame.timestamp_s);
  HM_RETURN_IF_ERROR(WriteTextFile(dir_ / "timestamps.txt", line, true));
  ++frames_written_;
  return Status::Ok();
}

}  // namespace hybridmap
