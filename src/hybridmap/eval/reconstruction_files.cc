#include "hybridmap/eval/reconstruction_files.h"

#include <fmt/format.h>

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
  HM_ASSIGN_OR_RETURN(ReconstructionEval eval,
                      EvaluateReconstruction(reference, estimate, options.eval));
  return ToJson(eval);
}

}  // namespace hybridmap
