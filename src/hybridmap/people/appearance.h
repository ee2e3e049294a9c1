#pragma once
/// A person's appearance in one image, for telling people apart when their positions do not:
/// the colours of their clothes on the torso (between the shoulders and the hips) and on the
/// thighs (between the hips and the knees), each a histogram of hue and saturation for the
/// coloured pixels and of value for the grey ones (black, grey, white clothes), from the
/// detection's 2D keypoints. The regions are shrunk towards their centre so that little
/// background falls in them. Two appearances compare by the Bhattacharyya distance of their
/// histograms, over the regions both saw.

#include <array>
#include <optional>

#include "hybridmap/core/image.h"

namespace hybridmap::people {

struct Skeleton2d;

inline constexpr int kHueBins = 8, kSaturationBins = 3, kGreyBins = 4;
inline constexpr int kAppearanceBins = kHueBins * kSaturationBins + kGreyBins;
using ColourHistogram = std::array<float, kAppearanceBins>;  // sums to 1

struct Appearance {
  /// Torso and thighs; each empty when its keypoints were not scored or too few of its pixels
  /// were in the image.
  std::optional<ColourHistogram> torso, thighs;
};

/// The appearance of `person` (keypoints of COCO-17 or BlazePose-33, scored at least
/// `min_score`) in `image`; empty when neither region can be measured.
std::optional<Appearance> MeasureAppearance(const ColorImage& image, const Skeleton2d& person,
                                            double min_score = 0.3);

/// The mean Bhattacharyya distance (0 = the same colours, 1 = none in common) over the regions
/// measured in both; empty when none is.
std::optional<double> AppearanceDistance(const Appearance& a, const Appearance& b);

/// `model` moved towards `seen` by `weight` (0-1) region by region: a track's running
/// appearance. A region `model` lacks is taken from `seen`.
void BlendAppearance(const Appearance& seen, double weight, Appearance* model);

}  // namespace hybridmap::people
