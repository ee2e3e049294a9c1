#include "hybridmap/people/appearance.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "hybridmap/people/skeleton.h"

namespace hybridmap::people {

namespace {

// A region's corners are moved this share of the way from its centre to where the keypoints
// are: the clothes, little background.
constexpr double kShrink = 0.7;
constexpr int kMinPixels = 40;
// Pixels less saturated than this (of 255), or darker, count by their value alone.
constexpr int kGreySaturation = 50;
constexpr int kDarkValue = 35;

int Bin(const Rgb8& p) {
  const int r = p.r, g = p.g, b = p.b;
  const int hi = std::max({r, g, b}), lo = std::min({r, g, b});
  const int value = hi;
  const int saturation = hi == 0 ? 0 : 255 * (hi - lo) / hi;
  if (value < kDarkValue || saturation < kGreySaturation)
    return kHueBins * kSaturationBins + std::min(kGreyBins - 1, value * kGreyBins / 256);
  const double c = hi - lo;
  double hue;  // degrees
  if (hi == r) {
    hue = 60.0 * std::fmod((g - b) / c + 6.0, 6.0);
  } else if (hi == g) {
    hue = 60.0 * ((b - r) / c + 2.0);
  } else {
    hue = 60.0 * ((r - g) / c + 4.0);
  }
  const int h = std::min(kHueBins - 1, static_cast<int>(hue / 360.0 * kHueBins));
  const int s = std::min(kSaturationBins - 1, (saturation - kGreySaturation) * kSaturationBins /
                                                  (256 - kGreySaturation));
  return h * kSaturationBins + s;
}

// The histogram of the pixels inside the convex quadrilateral `corners` (either winding),
// shrunk towards its centre; empty with too few pixels in the image.
std::optional<ColourHistogram> RegionHistogram(const ColorImage& image,
                                               std::array<Eigen::Vector2d, 4> corners) {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& c : corners) centre += c / 4.0;
  for (Eigen::Vector2d& c : corners) c = centre + kShrink * (c - centre);
  double min_x = corners[0].x(), max_x = min_x, min_y = corners[0].y(), max_y = min_y;
  for (const Eigen::Vector2d& c : corners) {
    min_x = std::min(min_x, c.x());
    max_x = std::max(max_x, c.x());
    min_y = std::min(min_y, c.y());
    max_y = std::max(max_y, c.y());
  }
  const int x0 = std::max(0, static_cast<int>(std::floor(min_x)));
  const int x1 = std::min(image.width() - 1, static_cast<int>(std::ceil(max_x)));
  const int y0 = std::max(0, static_cast<int>(std::floor(min_y)));
  const int y1 = std::min(image.height() - 1, static_cast<int>(std::ceil(max_y)));
  if (x0 > x1 || y0 > y1) return std::nullopt;
  // Large regions are sampled every other pixel.
  const int step = (x1 - x0 + 1) * (y1 - y0 + 1) > 20000 ? 2 : 1;
  ColourHistogram h{};
  int count = 0;
  for (int y = y0; y <= y1; y += step) {
    for (int x = x0; x <= x1; x += step) {
      int positive = 0, negative = 0;
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector2d e = corners[(k + 1) % 4] - corners[k];
        const Eigen::Vector2d q = Eigen::Vector2d(x, y) - corners[k];
        const double cross = e.x() * q.y() - e.y() * q.x();
        positive += cross > 0;
        negative += cross < 0;
      }
      if (positive > 0 && negative > 0) continue;
      h[static_cast<size_t>(Bin(image(x, y)))] += 1.0f;
      ++count;
    }
  }
  if (count < kMinPixels / (step * step)) return std::nullopt;
  for (float& v : h) v /= static_cast<float>(count);
  return h;
}

double Bhattacharyya(const ColourHistogram& a, const ColourHistogram& b) {
  double overlap = 0;
  for (size_t k = 0; k < a.size(); ++k) overlap += std::sqrt(static_cast<double>(a[k]) * b[k]);
  return std::sqrt(std::max(0.0, 1.0 - overlap));
}

}  // namespace

std::optional<Appearance> MeasureAppearance(const ColorImage& image, const Skeleton2d& person,
                                            double min_score) {
  const KeypointSet& set = GetKeypointSet(person.keypoint_set);
  const auto point = [&](std::string_view name) -> std::optional<Eigen::Vector2d> {
    const int i = set.Find(name);
    if (i < 0 || i >= static_cast<int>(person.points_px.size()) ||
        i >= static_cast<int>(person.scores.size()) ||
        person.scores[static_cast<size_t>(i)] < min_score)
      return std::nullopt;
    return person.points_px[static_cast<size_t>(i)];
  };
  const auto ls = point("left_shoulder"), rs = point("right_shoulder");
  const auto lh = point("left_hip"), rh = point("right_hip");
  const auto lk = point("left_knee"), rk = point("right_knee");
  Appearance a;
  if (ls && rs && lh && rh) a.torso = RegionHistogram(image, {*ls, *rs, *rh, *lh});
  if (lh && rh && lk && rk) a.thighs = RegionHistogram(image, {*lh, *rh, *rk, *lk});
  if (!a.torso && !a.thighs) return std::nullopt;
  return a;
}

std::optional<double> AppearanceDistance(const Appearance& a, const Appearance& b) {
  double sum = 0;
  int n = 0;
  if (a.torso && b.torso) {
    sum += Bhattacharyya(*a.torso, *b.torso);
    ++n;
  }
  if (a.thighs && b.thighs) {
    sum += Bhattacharyya(*a.thighs, *b.thighs);
    ++n;
  }
  if (n == 0) return std::nullopt;
  return sum / n;
}

void BlendAppearance(const Appearance& seen, double weight, Appearance* model) {
  const auto blend = [&](const std::optional<ColourHistogram>& s,
                         std::optional<ColourHistogram>* m) {
    if (!s) return;
    if (!*m) {
      *m = s;
      return;
    }
    for (size_t k = 0; k < s->size(); ++k)
      (**m)[k] = static_cast<float>(weight * (*s)[k] + (1 - weight) * (**m)[k]);
  };
  blend(seen.torso, &model->torso);
  blend(seen.thighs, &model->thighs);
}

}  // namespace hybridmap::people
