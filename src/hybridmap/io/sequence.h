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
};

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
};

/// "auto", "hybridmap", "tum", "scannet", "dvmvs" (the inverse of SequenceFormatName).
StatusOr<SequenceFormat> ParseSequenceFormat(std::string_view name);
std::string_view SequenceFormatName(SequenceFormat format);

/// Inspects `dir` and returns the one layout it holds (never kAuto). NotFound, listing the
/// files looked for, when no layout matches.
StatusOr<SequenceFormat> DetectSequenceFormat(const std::filesystem::path& dir);

/// Opens the sequence in `dir` (kAuto: detected first).
StatusOr<std::unique_ptr<FrameSource>> OpenSequence(const std::filesystem::path& dir,
                                                    SequenceFormat format = SequenceFormat::kAuto);

}  // namespace hybridmap
