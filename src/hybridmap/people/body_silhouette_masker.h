#pragma once
/// The body-silhouette people masker: fits a body (body_fitting.h) to each skeleton and
/// rasterises the posed meshes (core Rasterizer) into the mask, optionally dilated. Tighter than
/// the bounding volumes (people_masker.h) where the skeletons are right; a skeleton without the
/// keypoints of its pelvis frame is not masked.

#include <memory>

#include "hybridmap/people/body_fitting.h"
#include "hybridmap/people/people_masker.h"

namespace hybridmap::people {

struct BodySilhouetteOptions {
  BodyFittingOptions fitting;
  /// Square dilation of the mask, in pixels (0: none).
  int dilation_px = 0;

  /// The masker fits every skeleton it is given (a person is masked whether or not the body
  /// would be drawn), so `fitting.plausibility` is not a key of its section.
  template <typename V>
  void Visit(V& v) {
    BodyFittingSelection fit{&fitting};
    v("fitting", fit, "body model and fitting");
    v("dilation_px", dilation_px, "square dilation of the mask (pixels)");
  }
  Status Validate() const;
};

class BodySilhouetteMasker final : public PeopleMasker {
 public:
  /// Loads the body model of `options.fitting`.
  static StatusOr<std::unique_ptr<BodySilhouetteMasker>> Create(
      const BodySilhouetteOptions& options);
  /// With a fitter already made; options must be valid.
  BodySilhouetteMasker(BodyFitter fitter, const BodySilhouetteOptions& options);

  StatusOr<Mask> MakeMask(const Frame& frame,
                          const std::vector<Skeleton>& skeletons) const override;
  const BodyFitter& fitter() const { return fitter_; }

 private:
  BodyFitter fitter_;
  BodySilhouetteOptions options_;
};

/// MakePeopleMasker's "body_silhouettes".
StatusOr<std::unique_ptr<PeopleMasker>> MakeBodySilhouetteMasker(
    const BodySilhouetteOptions& options);

}  // namespace hybridmap::people
