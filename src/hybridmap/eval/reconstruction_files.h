#pragma once
/// Reconstruction evaluation of two PLY files (what `hybridmap eval-reconstruction` runs).

#include <string>

#include "hybridmap/core/status.h"
#include "hybridmap/eval/reconstruction.h"

namespace hybridmap {

struct ReconstructionFilesOptions {
  std::string reference_path;
  std::string estimate_path;
  /// > 0: meshes are sampled on their triangles at this spacing (m); 0: their vertices are used.
  /// Files without faces are always used as point clouds.
  double sample_spacing_m = 0.0;
  ReconstructionEvalOptions eval;
};

/// Reads both files, evaluates, and returns the figures as JSON (keys accuracy_m,
/// completeness_m, f_score, ... of ToJson).
StatusOr<std::string> EvaluateReconstructionFiles(const ReconstructionFilesOptions& options);

}  // namespace hybridmap
