#pragma once
/// Frame sequences on disk: one interface (FrameSource) over the supported dataset layouts.
/// Every reader validates the whole sequence when it is opened (files exist, intrinsics valid,
/// poses rigid, counts agree), so Read() only fails on unreadable or inconsistent image files.
/// Poses are `world_from_camera` (camera-to-world, metres); colour is RGB; depth is metres with
/// 0 = invalid.

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "hybridmap/core/frame.h"
#include "hybridmap/core/status.h"
#include "hybridmap/io/trajectory_io.h"

namespace hybridmap {

/// A random-access, read-only sequence of frames. Read() is const and thread-safe.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// Number of frames (positions 0 .. size() - 1).
  virtual int size() const = 0;
  /// The frame at position `i` in [0, size()). Frame::index is the dataset's own frame number,
  /// which may differ from `i` (e.g. gaps in file numbering). Frame::depth is absent when the
  /// sequence has no depth (or, for the hybridmap layout, the stored depth is all zero).
  virtual StatusOr<Frame> Read(int i) const = 0;
  /// A short human-readable name: "<format>:<folder name>".
  virtual std::string name() const = 0;
  /// Whether frames carry sensor depth.
  virtual bool has_depth() const = 0;
  /// The time and world_from_camera of the frame at position `i`, without its images (the
  /// default reads the frame).
  virtual StatusOr<TimedPose> ReadPose(int i) const;
  /// Whether frames carry camera poses; a video or a folder of images does not (their
  /// world_from_camera is the identity until a tracker gives them one).
  virtual bool has_poses() const { return true; }
};

/// Every frame's time and pose, in order (a sequence's trajectory).
StatusOr<Trajectory> SequenceTrajectory(const FrameSource& source);

enum class SequenceFormat {
  kAuto,
  /// The original system's layout: calib.json, frame-%06d.{color,depth}.png, frame-%06d.pose.txt.
  kHybridmap,
  /// TUM RGB-D: rgb.txt, depth.txt, groundtruth.txt.
  kTumRgbd,
  /// ScanNet exported (SensReader) layout: color/, depth/, pose/, intrinsic/.
  kScanNet,
  /// DeepVideoMVS layout: images/, depth/, poses.txt, K.txt.
  kDeepVideoMvs,
  /// A folder of images (PNG or JPEG) in name order, without poses; needs a calibration.
  kImages,
  /// A video file (mp4, mkv, mov, avi, raw H.264) through FFmpeg, without poses; needs a
  /// calibration.
  kVideo,
};

/// What a source without poses needs: its camera, and its frames' times.
struct UnposedInputOptions {
  /// A calibration file or preset name (io/camera_calibration.h); images are undistorted with
  /// it as they are read.
  std::string calibration;
  /// For a folder of images: a file of timestamps (one per image in name order, "t" or
  /// "name t" per line; '#' comments), else `fps`.
  std::filesystem::path timestamps;
  double fps = 30.0;
};

/// "auto", "hybridmap", "tum", "scannet", "dvmvs", "images", "video" (the inverse of
/// SequenceFormatName).
StatusOr<SequenceFormat> ParseSequenceFormat(std::string_view name);
std::string_view SequenceFormatName(SequenceFormat format);

/// Inspects `dir` and returns the one layout it holds (never kAuto). NotFound, listing the
/// files looked for, when no layout matches.
StatusOr<SequenceFormat> DetectSequenceFormat(const std::filesystem::path& dir);

/// Opens the sequence in `dir` (kAuto: detected first; a file with a video's extension is a
/// video). kImages and kVideo need `unposed.calibration`.
StatusOr<std::unique_ptr<FrameSource>> OpenSequence(const std::filesystem::path& dir,
                                                    SequenceFormat format = SequenceFormat::kAuto,
                                                    const UnposedInputOptions& unposed = {});

/// Whether `path` names a video file by its extension (mp4, mkv, mov, avi, h264, 264, ...).
bool IsVideoFile(const std::filesystem::path& path);

}  // namespace hybridmap
