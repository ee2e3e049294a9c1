// A folder of images without poses (`--format images`): PNG or JPEG files in natural name order
// (frame2 before frame10), their times from a timestamp file or a rate, undistorted with the
// calibration as they are read.

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>

#include "hybridmap/core/log.h"
#include "hybridmap/io/file_io.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/io/sequence_internal.h"
#include "hybridmap/io/text_util.h"
#include "hybridmap/io/trajectory_io.h"

namespace hybridmap::io_internal {

namespace fs = std::filesystem;

namespace {

// The timestamp file: one "t" or "name t" line per image, in the images' order.
StatusOr<std::vector<double>> ReadImageTimestamps(const fs::path& path,
                                                  const std::vector<fs::path>& images) {
  HM_ASSIGN_OR_RETURN(const std::string text, ReadTextFile(path));
  std::vector<double> times;
  std::map<std::string, double> by_name;
  for (const auto& [line, tokens] : DataLines(text)) {
    double t = 0;
    const std::string where = path.string() + ":" + std::to_string(line);
    if (tokens.size() == 1 && ParseDouble(tokens[0], &t) && std::isfinite(t)) {
      times.push_back(t);
    } else if (tokens.size() == 2 && ParseDouble(tokens[1], &t) && std::isfinite(t)) {
      by_name[std::string(tokens[0])] = t;
    } else {
      return DataLossError(where + ": expected 't' or 'image_name t'");
    }
  }
  if (!by_name.empty()) {
    if (!times.empty()) return DataLossError(Quoted(path) + " mixes 't' and 'name t' lines");
    for (const fs::path& image : images) {
      const auto it = by_name.find(image.filename().string());
      if (it == by_name.end())
        return NotFoundError(Quoted(path) + " has no time for " + Quoted(image.filename()));
      times.push_back(it->second);
    }
  }
  if (times.size() != images.size()) {
    return InvalidArgumentError(
        fmt::format("{} has {} times for {} images", Quoted(path), times.size(), images.size()));
  }
  for (size_t i = 1; i < times.size(); ++i) {
    if (!(times[i] > times[i - 1])) {
      return InvalidArgumentError(
          fmt::format("{}: the time of {} ({}) is not after the time of the image before it ({})",
                      Quoted(path), Quoted(images[i].filename()), times[i], times[i - 1]));
    }
  }
  return times;
}

}  // namespace

StatusOr<std::unique_ptr<FrameSource>> OpenImageFolder(const fs::path& dir,
                                                       const UnposedInputOptions& options) {
  HM_RETURN_IF_ERROR(CheckDirExists(dir, "image folder"));
  std::vector<fs::path> images;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file(ec)) continue;
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") images.push_back(e.path());
  }
  if (ec) return IoError("cannot list " + Quoted(dir) + ": " + ec.message());
  if (images.empty()) return NotFoundError(Quoted(dir) + " holds no images (*.png, *.jpg, *.jpeg)");
  std::sort(images.begin(), images.end(), [](const fs::path& a, const fs::path& b) {
    return NaturalNameLess(a.filename().string(), b.filename().string());
  });
  HM_ASSIGN_OR_RETURN(const CameraCalibration calibration,
                      LoadCameraCalibration(options.calibration));
  HM_ASSIGN_OR_RETURN(const ColorImage first, ReadColorImage(images.front()));
  HM_RETURN_IF_ERROR(
      calibration.CheckImageSize(first.width(), first.height(), Quoted(images.front())));
  std::vector<double> times;
  if (!options.timestamps.empty()) {
    HM_ASSIGN_OR_RETURN(times, ReadImageTimestamps(options.timestamps, images));
  } else {
    if (!(options.fps > 0))
      return InvalidArgumentError(fmt::format("the frame rate must be > 0, got {}", options.fps));
    HM_LOG_WARN("image folder '{}' has no timestamp file: its images are taken as {:g} fps",
                dir.string(), options.fps);
    for (size_t i = 0; i < images.size(); ++i) times.push_back(i / options.fps);
  }
  HM_ASSIGN_OR_RETURN(Undistorter undistorter, Undistorter::Make(calibration));
  ListedSequence seq;
  seq.name = "images:" + FolderName(dir);
  seq.color_camera = undistorter.camera();
  seq.depth_camera = seq.color_camera;
  seq.has_poses = false;
  if (calibration.HasDistortion())
    seq.undistorter = std::make_shared<const Undistorter>(std::move(undistorter));
  for (size_t i = 0; i < images.size(); ++i) {
    FrameEntry entry;
    entry.index = static_cast<int>(i);
    entry.timestamp_s = times[i];
    entry.color_path = images[i];
    seq.frames.push_back(std::move(entry));
  }
  return MakeListedFrameSource(std::move(seq));
}

}  // namespace hybridmap::io_internal
