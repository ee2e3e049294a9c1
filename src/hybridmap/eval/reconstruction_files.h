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
  /// A sequence folder (empty: none): the reference is cropped to the part its frames' depth saw
  /// (ObservedPoints), as the paper scores a map against the surface the camera observed.
  std::string observed_by;
  ObservedPointsOptions observed;
  ReconstructionEvalOptions eval;
};

/// Reads both files, evaluates, and returns the figures as JSON (keys accuracy_m,
/// completeness_m, f_score, ... of ToJson; with observed_by also "reference_points",
/// "reference_points_observed" and "observed_by").
StatusOr<std::string> EvaluateReconstructionFiles(const ReconstructionFilesOptions& options);

}  // namespace hybridmap
