#pragma once
/// The "ground_truth" SkeletonDetector: replays a simulator sequence's skeletons.json (see
/// sim/simulator.h, WriteSimSequence) as if it had detected the people, for testing what uses
/// detections (masking, body fitting, tracking, the evaluation) without a model's errors.
///
/// Detect returns the people of DetectorFrame::frame_index (which it needs) that have at least
/// `min_visible` COCO-17 keypoints visible, in the file's order: `world` the COCO-17 world
/// points (plus optional seeded Gaussian noise of `noise_m` per coordinate, a function of the
/// seed, the frame and the person only, so runs repeat), `image` those points projected into
/// the frame with its camera and pose. Scores: 1 for keypoints the file marks visible, 0 (not
/// observed) for the others. Thread-safe (Detect is const and keeps no state).

#include <filesystem>
#include <memory>
#include <vector>

#include "hybridmap/people/skeleton_detector.h"

namespace hybridmap::people {

struct GroundTruthDetectorOptions {
  std::filesystem::path file;  // skeletons.json
  double noise_m = 0.0;
  std::uint64_t seed = 1;
  int min_visible = 5;
};

/// Reads the file (errors name it, the frame and the field).
StatusOr<std::unique_ptr<SkeletonDetector>> MakeGroundTruthDetector(
    const GroundTruthDetectorOptions& options);

}  // namespace hybridmap::people
