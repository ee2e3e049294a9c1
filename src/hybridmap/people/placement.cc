#include "hybridmap/people/placement.h"

#include <cmath>
#include <string>

namespace hybridmap::people {

Status PlacementOptions::Validate() const {
  auto positive = [](const char* name, double value) -> Status {
    if (!(value > 0.0) || !std::isfinite(value)) {
      return InvalidArgumentError(std::string("placement.") + name + " must be > 0, got " +
                                  std::to_string(value));
    }
    return Status::Ok();
  };
  HM_RETURN_IF_ERROR(positive("model_scale", model_scale));
  HM_RETURN_IF_ERROR(positive("model_sigma", model_sigma));
  HM_RETURN_IF_ERROR(positive("keypoint_sigma", keypoint_sigma));
  HM_RETURN_IF_ERROR(positive("foot_height_sigma_m", foot_height_sigma_m));
  HM_RETURN_IF_ERROR(positive("body_height_sigma_m", body_height_sigma_m));
  HM_RETURN_IF_ERROR(positive("unseen_legs_height_sigma_m", unseen_legs_height_sigma_m));
  return Status::Ok();
}

FusedScale FuseScales(const std::vector<ScaleEvidence>& evidence, bool fuse) {
  FusedScale out;
  if (evidence.empty()) return out;
  if (!fuse) {
    out.scale = evidence.front().scale;
    out.sigma = evidence.front().sigma;
    out.source = evidence.front().source;
    return out;
  }
  double sum_w = 0.0, sum = 0.0, best = -1.0;
  for (const ScaleEvidence& e : evidence) {
    const double w = 1.0 / (e.sigma * e.sigma);
    sum_w += w;
    sum += w * std::log(e.scale);
    if (w > best) best = w, out.source = e.source;
  }
  out.scale = std::exp(sum / sum_w);
  out.sigma = 1.0 / std::sqrt(sum_w);
  return out;
}

}  // namespace hybridmap::people
