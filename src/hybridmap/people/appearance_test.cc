#include "hybridmap/people/appearance.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "hybridmap/people/skeleton.h"

namespace hybridmap::people {
namespace {

// A person standing in a 320x240 image with the hips at (cx, 150): a torso of `torso` from the
// shoulders (y 90) to the hips, thighs of `thighs` to the knees (y 200), on a grey wall with
// noise; and their COCO-17 keypoints (shoulders, hips, knees scored).
struct Drawn {
  ColorImage image{320, 240};
  Skeleton2d person;
};

Drawn Draw(int cx, Rgb8 torso, Rgb8 thighs, unsigned seed, double brightness = 1.0) {
  Drawn d;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 4.0);
  const auto shade = [&](Rgb8 c) {
    const auto f = [&](int v) {
      return static_cast<std::uint8_t>(std::clamp(brightness * v + noise(rng), 0.0, 255.0));
    };
    return Rgb8{f(c.r), f(c.g), f(c.b)};
  };
  for (int y = 0; y < 240; ++y) {
    for (int x = 0; x < 320; ++x) {
      Rgb8 c{150, 150, 145};
      if (std::abs(x - cx) <= 30 && y >= 85 && y < 150) c = torso;
      if (std::abs(x - cx) <= 25 && y >= 150 && y < 205) c = thighs;
      d.image(x, y) = shade(c);
    }
  }
  d.person.keypoint_set = KeypointSetId::kCoco17;
  d.person.points_px.assign(coco17::kCount, Eigen::Vector2d(cx, 40));
  d.person.scores.assign(coco17::kCount, 0.0f);
  const auto set = [&](int k, double x, double y) {
    d.person.points_px[static_cast<size_t>(k)] = {x, y};
    d.person.scores[static_cast<size_t>(k)] = 0.9f;
  };
  set(coco17::kLeftShoulder, cx + 28, 90);
  set(coco17::kRightShoulder, cx - 28, 90);
  set(coco17::kLeftHip, cx + 18, 150);
  set(coco17::kRightHip, cx - 18, 150);
  set(coco17::kLeftKnee, cx + 16, 200);
  set(coco17::kRightKnee, cx - 16, 200);
  return d;
}

TEST(AppearanceTest, TheSameClothesAreCloseOtherClothesFar) {
  const Rgb8 red{200, 30, 40}, blue{30, 40, 170}, green{40, 160, 60}, black{20, 20, 25};
  const Drawn a1 = Draw(100, red, blue, 1);
  const Drawn a2 = Draw(220, red, blue, 2, 0.8);  // elsewhere, in dimmer light
  const Drawn b = Draw(160, green, black, 3);
  const std::optional<Appearance> pa1 = MeasureAppearance(a1.image, a1.person);
  const std::optional<Appearance> pa2 = MeasureAppearance(a2.image, a2.person);
  const std::optional<Appearance> pb = MeasureAppearance(b.image, b.person);
  ASSERT_TRUE(pa1 && pa2 && pb);
  ASSERT_TRUE(pa1->torso && pa1->thighs);
  const double same = *AppearanceDistance(*pa1, *pa2);
  const double other = *AppearanceDistance(*pa1, *pb);
  EXPECT_LT(same, 0.25);
  EXPECT_GT(other, 0.7);
  // Same shirt, other trousers: in between.
  const Drawn c = Draw(160, red, black, 4);
  const double half = *AppearanceDistance(*pa1, *MeasureAppearance(c.image, c.person));
  EXPECT_GT(half, same);
  EXPECT_LT(half, other);
}

TEST(AppearanceTest, UnscoredRegionsAreNotMeasured) {
  Drawn d = Draw(100, {200, 30, 40}, {30, 40, 170}, 1);
  d.person.scores[coco17::kLeftKnee] = 0.1f;
  std::optional<Appearance> a = MeasureAppearance(d.image, d.person);
  ASSERT_TRUE(a.has_value());
  EXPECT_TRUE(a->torso.has_value());
  EXPECT_FALSE(a->thighs.has_value());
  d.person.scores[coco17::kLeftShoulder] = 0.1f;
  EXPECT_FALSE(MeasureAppearance(d.image, d.person).has_value());
  // A person outside the image: nothing to measure.
  Drawn out = Draw(100, {200, 30, 40}, {30, 40, 170}, 1);
  for (Eigen::Vector2d& p : out.person.points_px) p.x() += 1000;
  EXPECT_FALSE(MeasureAppearance(out.image, out.person).has_value());
}

TEST(AppearanceTest, BlendingMovesTheModelTowardsWhatIsSeen) {
  const Drawn a = Draw(100, {200, 30, 40}, {30, 40, 170}, 1);
  const Drawn b = Draw(100, {40, 160, 60}, {20, 20, 25}, 2);
  const Appearance pa = *MeasureAppearance(a.image, a.person);
  const Appearance pb = *MeasureAppearance(b.image, b.person);
  Appearance model;
  BlendAppearance(pa, 0.2, &model);  // an empty model takes what is seen
  EXPECT_NEAR(*AppearanceDistance(model, pa), 0.0, 1e-3);
  BlendAppearance(pb, 0.5, &model);
  EXPECT_LT(*AppearanceDistance(model, pb), *AppearanceDistance(pa, pb));
  EXPECT_GT(*AppearanceDistance(model, pa), 0.1);
}

}  // namespace
}  // namespace hybridmap::people
