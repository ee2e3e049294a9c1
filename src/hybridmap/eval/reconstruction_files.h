#pragma once
/// Reconstruction evaluation of two PLY files (what `hybridmap eval-reconstruction` runs).

#include <string>

#include "hybridmap/core/status.h"
#include "hybridmap/eval/observed_points.h"
#include "hybridmap/eval/reconstruction.h"

namespace hybridmap {

struct ReconstructionFilesOptions {
  std::string reference_path;
  std::string estimate_path;
  /// > 0: meshes are sampled on their triangles at this spacing (m); 0: their vertices are used.
  /// Files without faces are always used as point clouds.
  double sample_spacing_m = 0.0;
  /// A sequence folder (empty: none): completeness and recall are scored against the part of the
  /// reference its frames' depth saw (ObservedPoints), as the paper scores a map against the
  /// surface the camera observed; accuracy and precision still against the whole reference.
  std::string observed_by;
  /// A JSON file (empty: none) with a similarity that moves the estimate onto the reference
  /// first (ReadSimilarityFile, eval/trajectory.h): a map made in its client's own world frame
  /// is scored where its trajectory aligns.
  std::string align;
  ObservedPointsOptions observed;
  ReconstructionEvalOptions eval;
};

/// Reads both files, evaluates, and returns the figures as JSON (keys accuracy_m,
/// completeness_m, f_score, ... of ToJson; with observed_by, "reference_points" counts the
/// observed part, "reference_points_total" the whole, and "observed_by" names the sequence).
StatusOr<std::string> EvaluateReconstructionFiles(const ReconstructionFilesOptions& options);

}  // namespace hybridmap
