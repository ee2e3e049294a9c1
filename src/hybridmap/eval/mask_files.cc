#include "hybridmap/eval/mask_files.h"

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <vector>

#include "hybridmap/io/image_io.h"

namespace hybridmap {

namespace fs = std::filesystem;

StatusOr<MaskFilesResult> EvaluateMaskFolders(const std::string& truth_dir,
                                              const std::string& estimate_dir) {
  std::error_code ec;
  if (!fs::is_directory(truth_dir, ec))
    return NotFoundError("ground-truth folder '" + truth_dir + "' does not exist");
  if (!fs::is_directory(estimate_dir, ec))
    return NotFoundError("estimate folder '" + estimate_dir + "' does not exist");
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(truth_dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.starts_with("frame-") && name.ends_with(".mask.png")) names.push_back(name);
  }
  if (names.empty()) return NotFoundError("no frame-NNNNNN.mask.png in '" + truth_dir + "'");
  std::sort(names.begin(), names.end());
  MaskFilesResult result;
  MaskMetricsAccumulator acc;
  for (const std::string& name : names) {
    HM_ASSIGN_OR_RETURN(Mask truth, ReadMaskPng(fs::path(truth_dir) / name));
    Mask estimate(truth.width(), truth.height(), 0);
    const fs::path estimate_path = fs::path(estimate_dir) / name;
    if (fs::exists(estimate_path, ec)) {
      HM_ASSIGN_OR_RETURN(estimate, ReadMaskPng(estimate_path));
    } else {
      ++result.missing;
    }
    StatusOr<MaskMetrics> m = CompareMasks(estimate, truth);
    if (!m.ok()) return m.status().WithContext(estimate_path.string());
    acc.Add(*m);
  }
  result.frames = acc.frames();
  result.mean = acc.Mean();
  result.pooled = acc.Pooled();
  return result;
}

std::string ToJson(const MaskFilesResult& r) {
  const nlohmann::json j = {{"frames", r.frames},
                            {"missing", r.missing},
                            {"iou", r.mean.iou},
                            {"f1", r.mean.f1},
                            {"coverage", r.mean.coverage},
                            {"precision", r.mean.precision},
                            {"pooled",
                             {{"iou", r.pooled.iou},
                              {"f1", r.pooled.f1},
                              {"coverage", r.pooled.coverage},
                              {"precision", r.pooled.precision}}}};
  return j.dump(2);
}

}  // namespace hybridmap
