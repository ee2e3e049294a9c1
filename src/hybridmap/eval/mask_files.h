#pragma once
/// Mask evaluation of two folders (what `hybridmap eval-masks` runs): estimated people masks
/// against a sequence's ground-truth ones, both named frame-%06d.mask.png (0 / non-zero).

#include <string>

#include "hybridmap/core/status.h"
#include "hybridmap/eval/mask_metrics.h"

namespace hybridmap {

struct MaskFilesResult {
  MaskMetrics mean;    // per frame, averaged over the frames compared
  MaskMetrics pooled;  // over the pixels of all the frames compared
  size_t frames = 0;   // frames with both masks
  size_t missing = 0;  // ground-truth masks without an estimate (scored as an empty mask)
};

/// Compares every ground-truth mask in `truth_dir` with the estimate of the same name in
/// `estimate_dir`; a missing estimate counts as an empty mask. Fails when `truth_dir` has none.
StatusOr<MaskFilesResult> EvaluateMaskFolders(const std::string& truth_dir,
                                              const std::string& estimate_dir);

/// JSON with keys frames, missing, iou, f1, coverage, precision (means per frame) and pooled
/// (the same four over the pixels of all frames).
std::string ToJson(const MaskFilesResult& result);

}  // namespace hybridmap
