#include "hybridmap/eval/reconstruction_files.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "hybridmap/io/ply.h"

namespace hybridmap {
namespace {

StatusOr<PointCloud> LoadPoints(const std::string& path, double spacing_m) {
  HM_ASSIGN_OR_RETURN(TriangleMesh mesh, ReadPlyMesh(path));
  if (mesh.vertices.empty()) return InvalidArgumentError("'" + path + "' has no vertices");
  if (spacing_m > 0 && !mesh.triangles.empty()) return mesh.SampleSurface(spacing_m);
  return mesh.ToPointCloud();
}

}  // namespace

StatusOr<std::string> EvaluateReconstructionFiles(const ReconstructionFilesOptions& options) {
  if (options.sample_spacing_m < 0) {
    return InvalidArgumentError(
        fmt::format("sample spacing {} m must be >= 0", options.sample_spacing_m));
  }
  HM_ASSIGN_OR_RETURN(PointCloud reference,
                      LoadPoints(options.reference_path, options.sample_spacing_m));
  HM_ASSIGN_OR_RETURN(PointCloud estimate,
                      LoadPoints(options.estimate_path, options.sample_spacing_m));
  const size_t reference_points = reference.size();
  if (!options.observed_by.empty()) {
    HM_ASSIGN_OR_RETURN(std::unique_ptr<FrameSource> source, OpenSequence(options.observed_by));
    HM_ASSIGN_OR_RETURN(reference, ObservedPoints(reference, *source, options.observed));
    if (reference.empty()) {
      return FailedPreconditionError("no point of '" + options.reference_path +
                                     "' was seen by the frames of '" + options.observed_by + "'");
    }
  }
  HM_ASSIGN_OR_RETURN(ReconstructionEval eval,
                      EvaluateReconstruction(reference, estimate, options.eval));
  if (options.observed_by.empty()) return ToJson(eval);
  nlohmann::json j = nlohmann::json::parse(ToJson(eval));
  j["observed_by"] = options.observed_by;
  j["reference_points"] = reference_points;
  j["reference_points_observed"] = reference.size();
  return j.dump(2);
}

}  // namespace hybridmap
