#pragma once
/// The remote skeleton detector conversation (docs/protocol.md, "Remote detectors"): a detector
/// running in another process (any language) serves hybridmap over the native protocol's framing.
///   client -> detector  Hello (the colour camera; flags: depth sent, world z up with the floor
///                       at z = 0), then any number of Detect messages (a Frame payload)
///   detector -> client  HelloAck, then one Detections message per Detect, in order:
///                       u64 the Detect's sequence | string JSON (UTF-8)
///   either way          Error (code, reason), then the sender closes
/// The detections JSON (never evaluated, only parsed and checked):
///   {"people": [{"score": s, "box": [min_x, min_y, max_x, max_y],
///                "keypoint_set": "coco17", "keypoints": [[x_px, y_px, score], ...],
///                "world": {"keypoint_set": "blazepose33",
///                          "keypoints": [[x, y, z, score], ...]}}, ...]}
/// Pixels: OpenCV convention (pixel centres at integer coordinates); world: metres in the frame's
/// world frame. "world" is optional (a 2D-only detector); "box" is optional (the keypoints'
/// bounds then). Scores in [0, 1]; at most kMaxPeople people.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "hybridmap/core/status.h"
#include "hybridmap/net/wire_frame.h"
#include "hybridmap/people/skeleton_detector.h"

namespace hybridmap::net {

inline constexpr int kDefaultDetectorPort = 7870;
inline constexpr int kMaxPeople = 64;

struct Detections {
  std::uint64_t sequence = 0;
  std::vector<people::DetectedPerson> people;
};

/// The JSON text of `people` (as above).
std::string DetectionsJson(const std::vector<people::DetectedPerson>& people);
/// Parses and checks detections JSON; errors name the field ("people[1].keypoints[3]").
StatusOr<std::vector<people::DetectedPerson>> ParseDetectionsJson(const std::string& text);

std::vector<std::uint8_t> EncodeDetections(const Detections& detections);
StatusOr<Detections> DecodeDetections(std::span<const std::uint8_t> payload,
                                      const ProtocolLimits& limits);

}  // namespace hybridmap::net
