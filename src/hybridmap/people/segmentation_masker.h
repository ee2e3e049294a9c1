#pragma once
/// The learned-segmentation people masker (type "segmentation" of MakePeopleMasker): a person
/// segmentation network run on a crop around each person, the person probabilities pasted back
/// into the frame, kept inside the person's box and thresholded. The people's boxes come from
/// the world skeletons given to MakeMask, projected with the frame's camera and pose (for a
/// detector's skeletons these are its 2D keypoints again). Options: SegmentationMaskerOptions
/// (people_masker.h).
///
/// Models (tools/models, Apache-2.0, MediaPipe): "blazepose" runs blazepose-full.onnx (BlazePose
/// GHUM full with its `segmentation` output, 256x256) on MediaPipe's rotated square region of
/// the person; "selfie" runs selfie-segmentation.onnx (256x256) on the square around the box's
/// part in the image; "blazepose+selfie" runs both and keeps the larger probability. With
/// `full_frame` the selfie network also sees the whole frame, which finds the people the
/// skeleton detector missed (and needs no skeleton at all).

#include <memory>
#include <vector>

#include "hybridmap/core/camera.h"
#include "hybridmap/core/image.h"
#include "hybridmap/core/transform.h"
#include "hybridmap/people/blazepose.h"
#include "hybridmap/people/onnx_model.h"
#include "hybridmap/people/people_masker.h"

namespace hybridmap::people {

/// Where one person is segmented: the grown box of its projected keypoints (clipped to the
/// image; the mask stays inside it) and the squares that may be given to a network.
struct SegmentationCrop {
  Box2d box_px;
  PersonRoi body;            // MediaPipe's region (with hips and shoulders), else box_square
  PersonRoi box_square;      // the square around the grown box (before clipping), upright
  PersonRoi visible;         // the square around the clipped box, upright
  bool whole_frame = false;  // the frame itself (SegmentationMaskerOptions::full_frame)
};

/// The crops of the skeletons in an image of `camera` at `world_from_camera`, largest box first,
/// at most options.max_people; people with fewer than 3 usable keypoints or whose box misses
/// the image are left out. Fails when a skeleton's point count does not match its set.
StatusOr<std::vector<SegmentationCrop>> SegmentationCrops(const PinholeCamera& camera,
                                                          const Rigid3d& world_from_camera,
                                                          const std::vector<Skeleton>& skeletons,
                                                          const SegmentationMaskerOptions& options);

class SegmentationMasker final : public PeopleMasker {
 public:
  /// Loads the model(s) of options.model; NotFound naming the missing file, FailedPrecondition
  /// without ONNX Runtime, InvalidArgument for bad options or a model of the wrong shape.
  static StatusOr<std::unique_ptr<SegmentationMasker>> Create(
      const SegmentationMaskerOptions& options);

  StatusOr<Mask> MakeMask(const Frame& frame,
                          const std::vector<Skeleton>& skeletons) const override;

  /// The person probability of every pixel (0..1, the colour image's size; the maximum over
  /// the people; 0 outside every box). MakeMask thresholds it.
  StatusOr<Image<float>> Probabilities(const Frame& frame,
                                       const std::vector<Skeleton>& skeletons) const;

 private:
  struct Network {
    std::unique_ptr<OnnxModel> model;
    size_t output_index = 0;  // of the `segmentation` output
    bool blazepose = false;
  };
  SegmentationMasker(const SegmentationMaskerOptions& options, std::vector<Network> networks)
      : options_(options), networks_(std::move(networks)) {}
  /// The square that `network` is given for `crop`.
  const PersonRoi& Square(const Network& network, const SegmentationCrop& crop) const;

  SegmentationMaskerOptions options_;
  std::vector<Network> networks_;
};

}  // namespace hybridmap::people
