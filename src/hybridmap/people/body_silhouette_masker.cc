#include "hybridmap/people/body_silhouette_masker.h"

#include <fmt/format.h>

#include <opencv2/imgproc.hpp>

#include "hybridmap/core/rasterizer.h"

namespace hybridmap::people {

Status BodySilhouetteOptions::Validate() const {
  HM_RETURN_IF_ERROR(fitting.Validate());
  if (dilation_px < 0 || dilation_px > 100)
    return InvalidArgumentError(fmt::format("dilation_px = {} must be in 0..100", dilation_px));
  return Status::Ok();
}

StatusOr<std::unique_ptr<BodySilhouetteMasker>> BodySilhouetteMasker::Create(
    const BodySilhouetteOptions& options) {
  HM_RETURN_IF_ERROR(options.Validate().WithContext("body silhouette masker"));
  HM_ASSIGN_OR_RETURN(BodyFitter fitter, BodyFitter::Create(options.fitting));
  return std::make_unique<BodySilhouetteMasker>(std::move(fitter), options);
}

BodySilhouetteMasker::BodySilhouetteMasker(BodyFitter fitter, const BodySilhouetteOptions& options)
    : fitter_(std::move(fitter)), options_(options) {
  HM_CHECK(options.Validate().ok()) << options.Validate().ToString();
}

StatusOr<Mask> BodySilhouetteMasker::MakeMask(const Frame& frame,
                                              const std::vector<Skeleton>& skeletons) const {
  HM_RETURN_IF_ERROR(frame.color_camera.Validate().WithContext("body silhouette masker"));
  Rasterizer raster(frame.color_camera);
  const Rigid3d camera_from_world = frame.world_from_camera.Inverse();
  const Eigen::Matrix3f r = camera_from_world.rotation().toRotationMatrix().cast<float>();
  const Eigen::Vector3f t = camera_from_world.translation().cast<float>();
  std::vector<Eigen::Vector3f> v_camera;
  for (const Skeleton& s : skeletons) {
    StatusOr<FittedBody> body = fitter_.Fit(s);
    if (!body.ok()) {
      // Too few keypoints to place a body: this person is not masked.
      if (body.status().code() == StatusCode::kFailedPrecondition) continue;
      return body.status().WithContext("body silhouette masker");
    }
    v_camera.resize(body->vertices_world.size());
    for (size_t i = 0; i < v_camera.size(); ++i) v_camera[i] = r * body->vertices_world[i] + t;
    for (const Eigen::Vector3i& tri : fitter_.model().triangles)
      raster.DrawTriangle(v_camera[tri[0]], v_camera[tri[1]], v_camera[tri[2]], 0);
  }
  Mask mask(frame.color_camera.width, frame.color_camera.height, 0);
  const Image<int>& ids = raster.ids();
  for (size_t i = 0; i < mask.size(); ++i) mask.data()[i] = ids.data()[i] >= 0 ? kMaskOn : 0;
  if (options_.dilation_px > 0) {
    cv::Mat m(mask.height(), mask.width(), CV_8U, mask.data());
    const int k = 2 * options_.dilation_px + 1;
    cv::dilate(m, m, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
  }
  return mask;
}

StatusOr<std::unique_ptr<PeopleMasker>> MakeBodySilhouetteMasker(
    const BodySilhouetteOptions& options) {
  HM_ASSIGN_OR_RETURN(std::unique_ptr<BodySilhouetteMasker> masker,
                      BodySilhouetteMasker::Create(options));
  return std::unique_ptr<PeopleMasker>(std::move(masker));
}

}  // namespace hybridmap::people
