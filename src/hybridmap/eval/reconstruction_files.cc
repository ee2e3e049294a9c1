#include "hybridmap/eval/reconstruction_files.h"

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "hybridmap/eval/trajectory.h"
#include "hybridmap/io/json_io.h"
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
  if (!options.align.empty()) {
    HM_ASSIGN_OR_RETURN(const Similarity3 a, ReadSimilarityFile(options.align));
    for (Eigen::Vector3f& p : estimate.points) p = a.Apply(p.cast<double>()).cast<float>();
    // Normals turn with the map (a similarity keeps them normal).
    for (Eigen::Vector3f& n : estimate.normals) n = (a.rotation * n.cast<double>()).cast<float>();
  }
  HM_ASSIGN_OR_RETURN(ReconstructionEval eval,
                      EvaluateReconstruction(reference, estimate, options.eval));
  if (options.observed_by.empty()) return ToJson(eval);
  // Completeness and recall against the part the sequence saw; accuracy and precision against
  // the whole reference (an estimate on the true surface is right wherever that is).
  HM_ASSIGN_OR_RETURN(std::unique_ptr<FrameSource> source, OpenSequence(options.observed_by));
  HM_ASSIGN_OR_RETURN(const PointCloud observed,
                      ObservedPoints(reference, *source, options.observed));
  if (observed.empty()) {
    return FailedPreconditionError("no point of '" + options.reference_path +
                                   "' was seen by the frames of '" + options.observed_by + "'");
  }
  HM_ASSIGN_OR_RETURN(const ReconstructionEval seen,
                      EvaluateReconstruction(observed, estimate, options.eval));
  eval.completeness = seen.completeness;
  eval.recall = seen.recall;
  const double sum = eval.precision + eval.recall;
  eval.f_score = sum > 0 ? 2.0 * eval.precision * eval.recall / sum : 0.0;
  eval.reference_points = seen.reference_points;
  nlohmann::json j = nlohmann::json::parse(ToJson(eval));
  j["observed_by"] = options.observed_by;
  j["reference_points_total"] = reference.size();
  return j.dump(2);
}

}  // namespace hybridmap
