#pragma once
/// Writes sequences in the original system's ("hybridmap") layout, which OpenSequence reads back
/// exactly (images bit-exact, depth to the millimetre, poses to full double precision):
///   calib.json                 {"colour": {width, height, fx, fy, cx, cy}, "depth": {...}}
///   frame-%06d.color.png       8-bit colour PNG
///   frame-%06d.depth.png       16-bit depth PNG, millimetres, 0 = invalid (all zero: no depth)
///   frame-%06d.pose.txt        4x4 world_from_camera (camera-to-world), metres, "%.17g"
///   timestamps.txt             "index timestamp_s" per frame

#include <cstdio>
#include <filesystem>
#include <optional>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/frame.h"
#include "hybridmap/core/status.h"

namespace hybridmap {

class SequenceWriter {
 public:
  /// Creates `dir` (with parents) and writes calib.json. Without `depth_camera` the sequence has
  /// no depth and frames must not carry any. Fails when `dir` already holds a sequence
  /// (frame-000000.color.png exists) or a camera is invalid.
  static StatusOr<SequenceWriter> Create(const std::filesystem::path& dir,
                                         const PinholeCamera& color_camera,
                                         const std::optional<PinholeCamera>& depth_camera);

  /// Appends `frame` as frame number frames_written() (Frame::index is not used). Its images must
  /// match the cameras' sizes; a frame without depth in a sequence with a depth camera is stored
  /// as an all-zero depth image (read back as "no depth").
  Status Write(const Frame& frame);

  int frames_written() const { return frames_written_; }
  const std::filesystem::path& dir() const { return dir_; }

 private:
  SequenceWriter(std::filesystem::path dir, const PinholeCamera& color_camera,
                 const std::optional<PinholeCamera>& depth_camera)
      : dir_(std::move(dir)), color_camera_(color_camera), depth_camera_(depth_camera) {}

  std::filesystem::path dir_;
  PinholeCamera color_camera_;
  std::optional<PinholeCamera> depth_camera_;
  int frames_written_ = 0;
};

}  // namespace hybridmap
