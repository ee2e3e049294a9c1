#include "hybridmap/people/people_masker.h"

#include <gtest/gtest.h>

#include <set>

#include "hybridmap/core/config.h"
#include "hybridmap/people/masker_options.h"
#include "hybridmap/people/segmentation_masker.h"

namespace hybridmap::people {
namespace {

// A person standing 3 m in front of a camera at the origin looking along +z (camera frame =
// world frame), y down: head at y = -0.7, feet at y = +0.9.
Skeleton Standing(double x) {
  Skeleton s;
  s.keypoint_set = KeypointSetId::kCoco17;
  s.points_world.assign(17, Eigen::Vector3d(x, 0, 3));
  auto set = [&](int i, double dx, double y) { s.points_world[i] = Eigen::Vector3d(x + dx, y, 3); };
  set(coco17::kNose, 0, -0.7);
  for (int i : {coco17::kLeftEye, coco17::kRightEye, coco17::kLeftEar, coco17::kRightEar})
    set(i, 0, -0.72);
  set(coco17::kLeftShoulder, 0.2, -0.5);
  set(coco17::kRightShoulder, -0.2, -0.5);
  set(coco17::kLeftElbow, 0.25, -0.2);
  set(coco17::kRightElbow, -0.25, -0.2);
  set(coco17::kLeftWrist, 0.25, 0.05);
  set(coco17::kRightWrist, -0.25, 0.05);
  set(coco17::kLeftHip, 0.12, 0.0);
  set(coco17::kRightHip, -0.12, 0.0);
  set(coco17::kLeftKnee, 0.12, 0.45);
  set(coco17::kRightKnee, -0.12, 0.45);
  set(coco17::kLeftAnkle, 0.12, 0.85);
  set(coco17::kRightAnkle, -0.12, 0.85);
  s.scores.assign(17, 1.0f);
  return s;
}

Frame TestFrame() {
  Frame f;
  f.color_camera = {120, 90, 60.0, 60.0, 59.5, 44.5};
  return f;
}

TEST(BoundingVolumeMaskerTest, CoversTheBodyAndNothingBehindTheCamera) {
  BoundingVolumeMasker masker{BoundingVolumeOptions()};
  const Frame f = TestFrame();
  auto mask = masker.MakeMask(f, {Standing(0.0)});
  ASSERT_TRUE(mask.ok()) << mask.status().ToString();
  // The centre line from head to feet is covered; far left and right are not.
  for (double y : {-0.7, -0.3, 0.0, 0.4, 0.85}) {
    const Eigen::Vector2d uv = f.color_camera.Project(Eigen::Vector3d(0, y, 3));
    EXPECT_EQ((*mask)(static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y()))),
              kMaskOn)
        << y;
  }
  EXPECT_EQ((*mask)(2, 45), 0);
  EXPECT_EQ((*mask)(117, 45), 0);
  // A person behind the camera leaves the mask empty.
  Skeleton behind = Standing(0.0);
  for (auto& p : behind.points_world) p.z() = -3;
  auto empty = masker.MakeMask(f, {behind});
  ASSERT_TRUE(empty.ok());
  for (size_t i = 0; i < empty->size(); ++i) ASSERT_EQ(empty->data()[i], 0);
}

TEST(BoundingVolumeMaskerTest, DilationGrowsTheMaskAndBadInputIsAnError) {
  BoundingVolumeOptions options;
  BoundingVolumeMasker plain(options);
  options.dilation_px = 3;
  BoundingVolumeMasker dilated(options);
  const Frame f = TestFrame();
  auto a = plain.MakeMask(f, {Standing(0.5)});
  auto b = dilated.MakeMask(f, {Standing(0.5)});
  ASSERT_TRUE(a.ok() && b.ok());
  size_t na = 0, nb = 0;
  for (size_t i = 0; i < a->size(); ++i) {
    na += a->data()[i] != 0;
    nb += b->data()[i] != 0;
    if (a->data()[i]) {
      ASSERT_TRUE(b->data()[i]);
    }
  }
  EXPECT_GT(nb, na);
  Skeleton broken = Standing(0);
  broken.points_world.pop_back();
  EXPECT_FALSE(plain.MakeMask(f, {broken}).ok());
  options.slices = 2;
  EXPECT_NE(options.Validate().message().find("slices"), std::string::npos);
}

TEST(PeopleMaskerFactoryTest, TypesUnionsAndDilation) {
  PeopleMaskerOptions options;
  EXPECT_TRUE(MakePeopleMasker(options).ok());
  options.type = "mask_rcnn";
  auto bad = MakePeopleMasker(options);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("mask_rcnn"), std::string::npos);
  options.type = "union";
  options.union_of = "bounding_volumes, union";
  EXPECT_NE(options.Validate().message().find("union_of"), std::string::npos);
  options.union_of = "bounding_volumes,";
  EXPECT_FALSE(options.Validate().ok());
  options.union_of = "bounding_volumes";
  options.dilation_px = 101;
  EXPECT_NE(options.Validate().message().find("dilation_px"), std::string::npos);
  options.segmentation.threshold = 1.5;
  options.dilation_px = 0;
  EXPECT_TRUE(options.Validate().ok());  // the segmentation is not used
  options.union_of = "segmentation,bounding_volumes";
  EXPECT_NE(options.Validate().message().find("threshold"), std::string::npos);
  options.segmentation.threshold = 0.5;
  // The depth volumes: a type of their own, in unions, and kept through GrabCut.
  options.union_of = "bounding_volumes,depth_volumes";
  EXPECT_TRUE(MakePeopleMasker(options).ok());
  options.depth_volumes.margin_m = -0.1;
  EXPECT_NE(options.Validate().message().find("depth_volumes.margin_m"), std::string::npos);
  options.depth_volumes.margin_m = 0.15;
  options.refine_keep = "depth_volumes";
  EXPECT_NE(options.Validate().message().find("refine = grabcut"), std::string::npos);
  options.refine = "grabcut";
  EXPECT_TRUE(MakePeopleMasker(options).ok());
  options.refine_keep = "union";
  EXPECT_NE(options.Validate().message().find("refine_keep"), std::string::npos);
  options.refine_keep = "depth_volumes";
  options.depth_volumes.floor_clearance_m = 1;
  EXPECT_NE(options.Validate().message().find("floor_clearance_m"), std::string::npos);
  options = PeopleMaskerOptions();
  // The silhouettes fit every skeleton: their fitting section has no plausibility keys.
  EXPECT_TRUE(config::ApplyOverride("body_silhouettes.fitting.fit_shape=false", &options).ok());
  EXPECT_FALSE(options.body_silhouettes.fitting.fit_shape);
  EXPECT_FALSE(
      config::ApplyOverride("body_silhouettes.fitting.plausibility.enabled=false", &options).ok());
  options = PeopleMaskerOptions();

  // A union of bounding volumes with themselves is the same mask; dilation grows it, and equals
  // the bounding volumes' own dilation.
  const Frame f = TestFrame();
  const std::vector<Skeleton> people{Standing(-0.6), Standing(0.6)};
  PeopleMaskerOptions plain;
  auto single = MakePeopleMasker(plain);
  plain.type = "union";
  plain.union_of = "bounding_volumes,bounding_volumes";
  auto both = MakePeopleMasker(plain);
  plain.dilation_px = 2;
  auto dilated = MakePeopleMasker(plain);
  BoundingVolumeOptions own;
  own.dilation_px = 2;
  BoundingVolumeMasker own_dilated(own);
  ASSERT_TRUE(single.ok() && both.ok() && dilated.ok());
  auto a = (*single)->MakeMask(f, people);
  auto b = (*both)->MakeMask(f, people);
  auto c = (*dilated)->MakeMask(f, people);
  auto d = own_dilated.MakeMask(f, people);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok() && d.ok());
  EXPECT_EQ(a->size(), b->size());
  size_t na = 0, nc = 0;
  for (size_t i = 0; i < a->size(); ++i) {
    EXPECT_EQ(a->data()[i], b->data()[i]);
    EXPECT_EQ(c->data()[i], d->data()[i]);
    na += a->data()[i] != 0;
    nc += c->data()[i] != 0;
  }
  EXPECT_GT(na, 100u);
  EXPECT_GT(nc, na);
}

TEST(PeopleMaskerFactoryTest, DilateMaskIsASquare) {
  Mask m(9, 7, 0);
  m(4, 3) = kMaskOn;
  const Mask d = DilateMask(m, 2);
  for (int y = 0; y < 7; ++y) {
    for (int x = 0; x < 9; ++x) {
      EXPECT_EQ(d(x, y) != 0, std::abs(x - 4) <= 2 && std::abs(y - 3) <= 2) << x << "," << y;
    }
  }
  m(0, 0) = kMaskOn;
  EXPECT_EQ(DilateMask(m, 1)(1, 1), kMaskOn);
  EXPECT_EQ(DilateMask(m, 0)(1, 1), 0);
}

// Masks only the people left of x = 0 (world), with their bounding volumes.
class LeftOnlyMasker final : public PeopleMasker {
 public:
  StatusOr<Mask> MakeMask(const Frame& frame,
                          const std::vector<Skeleton>& skeletons) const override {
    std::vector<Skeleton> left;
    for (const Skeleton& s : skeletons) {
      if (s.points_world[0].x() < 0) left.push_back(s);
    }
    return volumes_.MakeMask(frame, left);
  }

 private:
  BoundingVolumeMasker volumes_{BoundingVolumeOptions()};
};

size_t Count(const Mask& m) {
  size_t n = 0;
  for (size_t i = 0; i < m.size(); ++i) n += m.data()[i] != 0;
  return n;
}

TEST(UnionMaskerTest, FallbackJoinsOnlyForThePeopleTheFirstMisses) {
  const Frame f = TestFrame();
  const std::vector<Skeleton> people{Standing(-0.6), Standing(0.6)};
  BoundingVolumeMasker volumes{BoundingVolumeOptions()};
  auto all = volumes.MakeMask(f, people);
  auto right = volumes.MakeMask(f, {people[1]});
  ASSERT_TRUE(all.ok() && right.ok());
  auto make = [](double share) {
    std::vector<std::unique_ptr<PeopleMasker>> parts;
    parts.push_back(std::make_unique<LeftOnlyMasker>());
    parts.push_back(std::make_unique<BoundingVolumeMasker>(BoundingVolumeOptions()));
    return UnionMasker(std::move(parts), share);
  };
  // The left person is covered by the first part; the right one falls back to the volumes:
  // the union is all the volumes, as the plain OR.
  auto fallback = make(0.5).MakeMask(f, people);
  auto plain = make(0.0).MakeMask(f, people);
  ASSERT_TRUE(fallback.ok() && plain.ok());
  EXPECT_EQ(Count(*fallback), Count(*all));
  EXPECT_EQ(Count(*plain), Count(*all));
  // Only the right person: the first part gives nothing, the volumes fall back.
  auto alone = make(0.5).MakeMask(f, {people[1]});
  ASSERT_TRUE(alone.ok());
  EXPECT_EQ(Count(*alone), Count(*right));
  EXPECT_GT(Count(*right), 100u);
}

// Returns a fixed mask (a fake for the refinement's tests).
class FixedMasker final : public PeopleMasker {
 public:
  explicit FixedMasker(Mask mask) : mask_(std::move(mask)) {}
  StatusOr<Mask> MakeMask(const Frame&, const std::vector<Skeleton>&) const override {
    return mask_;
  }

 private:
  Mask mask_;
};

// A 160x120 frame: a reddish ellipse (the person, `truth`) on a blue-green textured
// background; the person's rows from `person_coloured_rows` down have the background's colours.
std::pair<Frame, Mask> EllipsePerson(std::uint32_t seed, int person_coloured_rows) {
  Frame f;
  f.color_camera = {160, 120, 100.0, 100.0, 79.5, 59.5};
  f.color = ColorImage(160, 120);
  Mask truth(160, 120, 0);
  auto noise = [&seed] {
    seed = seed * 1664525u + 1013904223u;
    return static_cast<std::uint8_t>((seed >> 24) % 40);
  };
  for (int y = 0; y < 120; ++y) {
    for (int x = 0; x < 160; ++x) {
      const double ex = (x - 80) / 22.0, ey = (y - 60) / 45.0;
      const bool in = ex * ex + ey * ey <= 1.0;
      truth(x, y) = in ? kMaskOn : 0;
      const bool like_background = !in || y >= person_coloured_rows;
      f.color(x, y) = like_background ? Rgb8{static_cast<std::uint8_t>(40 + noise()),
                                             static_cast<std::uint8_t>(110 + noise()),
                                             static_cast<std::uint8_t>(150 + noise())}
                                      : Rgb8{static_cast<std::uint8_t>(190 + noise()),
                                             static_cast<std::uint8_t>(90 + noise()),
                                             static_cast<std::uint8_t>(70 + noise())};
    }
  }
  return {std::move(f), std::move(truth)};
}

// A person whose lower half (dark trousers) has the background's colours: GrabCut alone gives
// it to the background, with keep_px it keeps the mask's inside and trims only the rim.
TEST(GrabCutRefinedMaskerTest, KeepsTheMasksInsideWhereThePersonLooksLikeTheBackground) {
  auto [f, truth] = EllipsePerson(11, /*person_coloured_rows=*/61);
  const Mask loose = DilateMask(truth, 4);
  auto coverage = [&truth](const Mask& m) {
    size_t inter = 0, t = 0;
    for (size_t i = 0; i < m.size(); ++i) {
      inter += m.data()[i] != 0 && truth.data()[i] != 0;
      t += truth.data()[i] != 0;
    }
    return static_cast<double>(inter) / t;
  };
  GrabCutRefinedMasker plain(std::make_unique<FixedMasker>(loose), 12, 1);
  GrabCutRefinedMasker keep(std::make_unique<FixedMasker>(loose), 12, 1, 0, 6);
  auto a = plain.MakeMask(f, {});
  auto b = keep.MakeMask(f, {});
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_LT(coverage(*a), 0.8) << "the trousers lost";
  EXPECT_GT(coverage(*b), 0.9) << "the trousers kept";
  EXPECT_LT(Count(*b), Count(loose)) << "the rim still trimmed";
  // Every pixel deeper than 6 px inside the mask is kept (checked on those whose 15x15 square
  // lies in the mask, all of them that deep).
  for (int y = 7; y < 113; ++y) {
    for (int x = 7; x < 153; ++x) {
      bool deep = true;
      for (int dy = -7; dy <= 7 && deep; ++dy)
        for (int dx = -7; dx <= 7 && deep; ++dx) deep = loose(x + dx, y + dy) != 0;
      if (deep) {
        ASSERT_NE((*b)(x, y), 0) << x << ", " << y;
      }
    }
  }
}

TEST(GrabCutRefinedMaskerTest, TrimsTheLooseMaskAndFillsWhatItMissed) {
  auto [f, truth] = EllipsePerson(7, /*person_coloured_rows=*/120);
  // The inner mask: the ellipse grown by 6 px, less its left 5 columns (a missed arm).
  Mask loose = DilateMask(truth, 6);
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 63; ++x) loose(x, y) = 0;
  auto score = [&truth](const Mask& m) {
    size_t inter = 0, uni = 0, t = 0;
    for (size_t i = 0; i < m.size(); ++i) {
      const bool a = m.data()[i] != 0, b = truth.data()[i] != 0;
      inter += a && b;
      uni += a || b;
      t += b;
    }
    return std::pair<double, double>(static_cast<double>(inter) / uni,
                                     static_cast<double>(inter) / t);
  };
  const auto [loose_iou, loose_coverage] = score(loose);
  GrabCutRefinedMasker refined(std::make_unique<FixedMasker>(loose), 12, 3);
  auto m = refined.MakeMask(f, {});
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  const auto [iou, coverage] = score(*m);
  EXPECT_LT(loose_iou, 0.8);
  EXPECT_LT(loose_coverage, 0.97);
  EXPECT_GT(iou, 0.9) << "trimmed to the person";
  EXPECT_GT(coverage, 0.98) << "and the missed strip filled";
  // The same cut at a smaller scale (the piece's box is about 12 000 pixels, cut at 2000).
  GrabCutRefinedMasker small(std::make_unique<FixedMasker>(loose), 12, 3, 2000);
  auto ms = small.MakeMask(f, {});
  ASSERT_TRUE(ms.ok()) << ms.status().ToString();
  const auto [small_iou, small_coverage] = score(*ms);
  EXPECT_GT(small_iou, 0.85);
  EXPECT_GT(small_coverage, 0.95);

  // Nothing to refine: an empty mask stays empty; a mask with no background around it (the
  // whole frame) is kept as it is.
  GrabCutRefinedMasker empty(std::make_unique<FixedMasker>(Mask(160, 120, 0)), 12, 1);
  auto e = empty.MakeMask(f, {});
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(Count(*e), 0u);
  GrabCutRefinedMasker full(std::make_unique<FixedMasker>(Mask(160, 120, kMaskOn)), 12, 1);
  auto w = full.MakeMask(f, {});
  ASSERT_TRUE(w.ok());
  EXPECT_EQ(Count(*w), 160u * 120u);

  // The factory's options.
  PeopleMaskerOptions options;
  options.refine = "crf";
  EXPECT_NE(options.Validate().message().find("refine"), std::string::npos);
  options.refine = "grabcut";
  EXPECT_TRUE(MakePeopleMasker(options).ok());
  options.refine_band_px = 0;
  EXPECT_NE(options.Validate().message().find("refine_band_px"), std::string::npos);
  options.refine_band_px = 12;
  options.refine_iterations = 21;
  EXPECT_NE(options.Validate().message().find("refine_iterations"), std::string::npos);
  options.refine_iterations = 1;
  options.refine_max_pixels = 10;
  EXPECT_NE(options.Validate().message().find("refine_max_pixels"), std::string::npos);
  options.refine_max_pixels = 0;
  options.refine_keep_px = -1;
  EXPECT_NE(options.Validate().message().find("refine_keep_px"), std::string::npos);
  options.refine_keep_px = 0;
}

// The trousers case with the depth volumes' share kept: GrabCut keeps every kept pixel (and
// learns the person's colours from them) where alone it gives the trousers away.
TEST(GrabCutRefinedMaskerTest, KeepsTheKeepMaskersPixels) {
  auto [f, truth] = EllipsePerson(11, /*person_coloured_rows=*/61);
  const Mask loose = DilateMask(truth, 4);
  Mask lower = truth;  // the trousers: the person's rows from 61 down
  for (int y = 0; y < 61; ++y)
    for (int x = 0; x < 160; ++x) lower(x, y) = 0;
  GrabCutRefinedMasker plain(std::make_unique<FixedMasker>(loose), 12, 1);
  GrabCutRefinedMasker keep(std::make_unique<FixedMasker>(loose), 12, 1, 0, 0,
                            std::make_unique<FixedMasker>(lower));
  auto a = plain.MakeMask(f, {});
  auto b = keep.MakeMask(f, {});
  ASSERT_TRUE(a.ok() && b.ok());
  size_t lost_plain = 0;
  for (size_t i = 0; i < lower.size(); ++i) {
    if (lower.data()[i] == 0) continue;
    lost_plain += a->data()[i] == 0;
    ASSERT_NE(b->data()[i], 0) << "kept pixel " << i << " dropped";
  }
  EXPECT_GT(lost_plain, Count(lower) / 2) << "without keep GrabCut gives the trousers away";
  EXPECT_LT(Count(*b), Count(loose)) << "the rim above still trimmed";
  // A kept mask alone (the inner mask empty) is refined too and keeps its pixels.
  GrabCutRefinedMasker only(std::make_unique<FixedMasker>(Mask(160, 120, 0)), 12, 1, 0, 0,
                            std::make_unique<FixedMasker>(lower));
  auto c = only.MakeMask(f, {});
  ASSERT_TRUE(c.ok());
  EXPECT_GE(Count(*c), Count(lower));
  // A kept mask of the wrong size is an error, not a crash.
  GrabCutRefinedMasker wrong(std::make_unique<FixedMasker>(loose), 12, 1, 0, 0,
                             std::make_unique<FixedMasker>(Mask(80, 60, kMaskOn)));
  EXPECT_FALSE(wrong.MakeMask(f, {}).ok());
}

// A room seen by a camera 1 m above the floor looking along world +y (world z up, the floor at
// z = 0): a wall at y = 6 and a person-sized board at y = 3 (|x| < 0.25, z up to 1.75), the
// depth ray-cast; and the standing skeleton in front of it, in world coordinates.
struct DepthScene {
  Frame frame;
  Mask board;  // the board's pixels
};

DepthScene BoardScene(int depth_width, int depth_height, double board_x = 0.0) {
  DepthScene scene;
  Frame& f = scene.frame;
  f.color_camera = {120, 90, 60.0, 60.0, 59.5, 44.5};
  f.color = ColorImage(120, 90);
  Eigen::Matrix3d r;
  r << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // camera x, y (down), z (forward) in the world
  f.world_from_camera = Rigid3d(r, Eigen::Vector3d(0, 0, 1.0));
  f.depth_camera = f.color_camera.Scaled(depth_width, depth_height);
  DepthImage depth(depth_width, depth_height, 0.0f);
  scene.board = Mask(120, 90, 0);
  auto cast = [&](const PinholeCamera& cam, int x, int y, bool* on_board) {
    const Eigen::Vector3d d = r * cam.Unproject(x, y, 1.0);  // world ray, camera z = 1
    double t = 6.0 / d.y();                                  // the wall
    if (d.z() < 0) t = std::min(t, -1.0 / d.z());            // the floor
    const double tb = 3.0 / d.y();
    const Eigen::Vector3d pb = Eigen::Vector3d(0, 0, 1.0) + tb * d;
    *on_board = std::abs(pb.x() - board_x) < 0.25 && pb.z() > 0 && pb.z() < 1.75;
    return *on_board ? tb : t;
  };
  bool on = false;
  for (int y = 0; y < depth_height; ++y)
    for (int x = 0; x < depth_width; ++x)
      depth(x, y) = static_cast<float>(cast(f.depth_camera, x, y, &on));
  for (int y = 0; y < 90; ++y) {
    for (int x = 0; x < 120; ++x) {
      cast(f.color_camera, x, y, &on);
      scene.board(x, y) = on ? kMaskOn : 0;
    }
  }
  f.depth = std::move(depth);
  return scene;
}

// Standing(x) turned upright in a world with z up: 3 m ahead becomes world y = `y`, the ankles
// 8 cm above the floor.
Skeleton StandingWorld(double x, double y) {
  Skeleton s = Standing(x);
  for (Eigen::Vector3d& p : s.points_world) p = Eigen::Vector3d(p.x(), y + p.z() - 3, 0.93 - p.y());
  return s;
}

// Share of `truth` covered by `m`, and the pixels of `m` off `truth`.
std::pair<double, size_t> CoverageAndExtra(const Mask& m, const Mask& truth) {
  size_t inter = 0, t = 0, extra = 0;
  for (size_t i = 0; i < m.size(); ++i) {
    inter += m.data()[i] != 0 && truth.data()[i] != 0;
    t += truth.data()[i] != 0;
    extra += m.data()[i] != 0 && truth.data()[i] == 0;
  }
  return {t > 0 ? static_cast<double>(inter) / t : 0.0, extra};
}

TEST(DepthVolumeMaskerTest, MasksTheDepthInsideTheVolumesAndNotTheWallBehind) {
  DepthScene scene = BoardScene(120, 90);
  scene.frame.floor_known = true;
  DepthVolumeMasker masker{DepthVolumeOptions()};
  auto mask = masker.MakeMask(scene.frame, {StandingWorld(0, 3)});
  ASSERT_TRUE(mask.ok()) << mask.status().ToString();
  const auto [coverage, extra] = CoverageAndExtra(*mask, scene.board);
  EXPECT_GT(coverage, 0.97);
  EXPECT_EQ(extra, 0u) << "neither the wall behind nor the floor";
  // The rendered volumes cover the board too, but with the wall and floor around it.
  BoundingVolumeMasker rendered{BoundingVolumeOptions()};
  auto loose = rendered.MakeMask(scene.frame, {StandingWorld(0, 3)});
  ASSERT_TRUE(loose.ok());
  EXPECT_GT(CoverageAndExtra(*loose, scene.board).second, Count(scene.board) / 2);
  // A skeleton placed 0.2 m beside the person still finds it (the margin); one 1.5 m away
  // masks nothing: there is only the wall and the floor there.
  auto beside = masker.MakeMask(scene.frame, {StandingWorld(0.2, 3.1)});
  ASSERT_TRUE(beside.ok());
  EXPECT_GT(CoverageAndExtra(*beside, scene.board).first, 0.9);
  auto away = masker.MakeMask(scene.frame, {StandingWorld(1.5, 3)});
  ASSERT_TRUE(away.ok());
  EXPECT_EQ(Count(*away), 0u);
  // The volumes' dilation dilates the mask.
  DepthVolumeOptions dilate;
  dilate.volumes.dilation_px = 2;
  auto dilated = DepthVolumeMasker(dilate).MakeMask(scene.frame, {StandingWorld(0, 3)});
  ASSERT_TRUE(dilated.ok());
  EXPECT_GT(Count(*dilated), Count(*mask));
  // Without the floor known the floor around the feet joins the mask.
  scene.frame.floor_known = false;
  auto with_floor = masker.MakeMask(scene.frame, {StandingWorld(0, 3)});
  ASSERT_TRUE(with_floor.ok());
  EXPECT_GT(CoverageAndExtra(*with_floor, scene.board).second, 10u);
}

TEST(DepthVolumeMaskerTest, AMarginThatGrowsWhileAPersonIsUnseen) {
  DepthScene scene = BoardScene(120, 90, /*board_x=*/0.5);  // the person walked on 0.5 m
  scene.frame.floor_known = true;
  DepthVolumeOptions options;
  options.volumes.forearm_radius_m = options.volumes.upper_arm_radius_m = 0.08;
  options.volumes.thigh_base_radius_m = options.volumes.thigh_top_radius_m = 0.1;
  options.volumes.shin_radius_m = 0.08;
  options.volumes.torso_radius_m = 0.2;
  options.margin_growth_mps = 0.5;
  DepthVolumeMasker masker{options};
  Skeleton predicted = StandingWorld(0, 3);
  auto seen = masker.MakeMask(scene.frame, {predicted});
  predicted.unseen_s = 1.0;  // margin 0.15 + 0.5
  auto unseen = masker.MakeMask(scene.frame, {predicted});
  ASSERT_TRUE(seen.ok() && unseen.ok());
  const double seen_coverage = CoverageAndExtra(*seen, scene.board).first;
  EXPECT_LT(seen_coverage, 0.6);
  EXPECT_GT(CoverageAndExtra(*unseen, scene.board).first, seen_coverage + 0.3);
  EXPECT_EQ(CoverageAndExtra(*unseen, scene.board).second, 0u);
}

TEST(DepthVolumeMaskerTest, SmallerDepthNoDepthAndBadDepth) {
  // Depth at half the colour size: the mask is the colour image's and still covers most of the
  // board (10 px wide here: each depth pixel is 2x2 colour pixels, so the edges are coarse).
  DepthScene half = BoardScene(60, 45);
  half.frame.floor_known = true;
  DepthVolumeMasker masker{DepthVolumeOptions()};
  auto mask = masker.MakeMask(half.frame, {StandingWorld(0, 3)});
  ASSERT_TRUE(mask.ok()) << mask.status().ToString();
  EXPECT_EQ(mask->width(), 120);
  EXPECT_EQ(mask->height(), 90);
  EXPECT_GT(CoverageAndExtra(*mask, half.board).first, 0.7);
  EXPECT_LT(CoverageAndExtra(*mask, half.board).second, Count(half.board) / 4);
  // No depth: an empty mask (the other maskers of a union still mask).
  Frame none = half.frame;
  none.depth.reset();
  auto empty = masker.MakeMask(none, {StandingWorld(0, 3)});
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ(Count(*empty), 0u);
  // A depth camera that is not the depth image's size is an error naming both.
  Frame bad = half.frame;
  bad.depth_camera = bad.color_camera;
  auto err = masker.MakeMask(bad, {StandingWorld(0, 3)});
  ASSERT_FALSE(err.ok());
  EXPECT_NE(err.status().message().find("60x45"), std::string::npos) << err.status().ToString();
  // MakeMaskWithDepth lends the depth and the floor to the frame and gives them back.
  Frame plain = half.frame;
  std::optional<DepthImage> lent = std::move(plain.depth);
  plain.depth.reset();
  plain.floor_known = false;
  auto with = MakeMaskWithDepth(masker, &plain, &lent, half.frame.depth_camera, true,
                                {StandingWorld(0, 3)});
  ASSERT_TRUE(with.ok());
  EXPECT_EQ(Count(*with), Count(*mask));
  EXPECT_FALSE(plain.depth.has_value());
  EXPECT_FALSE(plain.floor_known);
  ASSERT_TRUE(lent.has_value());
  EXPECT_EQ(lent->width(), 60);
}

TEST(BoundingVolumeMaskerTest, PartsAreTheVolumesOfEachPerson) {
  const Frame f = TestFrame();
  BoundingVolumeMasker volumes{BoundingVolumeOptions()};
  const std::vector<Skeleton> people{Standing(-0.6), Standing(0.6)};
  auto mask = volumes.MakeMask(f, people);
  auto parts = volumes.MakeParts(f, people);
  ASSERT_TRUE(mask.ok() && parts.ok());
  std::set<int> labels;
  for (size_t i = 0; i < mask->size(); ++i) {
    ASSERT_EQ(mask->data()[i] != 0, parts->data()[i] >= 0);
    if (parts->data()[i] >= 0) labels.insert(parts->data()[i]);
  }
  // Both torsos (8, 18) and heads (9, 19), and limbs of both people.
  for (int l : {8, 9, 18, 19}) EXPECT_TRUE(labels.count(l)) << l;
  EXPECT_LT(*labels.rbegin(), 2 * kBoundingVolumeParts);
  EXPECT_GT(labels.size(), 10u);
  PeopleMaskerOptions options;
  options.type = "union";
  options.union_fallback_pieces = "limbs";
  EXPECT_NE(options.Validate().message().find("union_fallback_pieces"), std::string::npos);
}

TEST(SegmentationCropsTest, BoxesOfTheProjectedKeypoints) {
  const Frame f = TestFrame();  // 120x90, f = 60 px, people 3 m ahead: 1 m = 20 px
  SegmentationMaskerOptions options;
  options.box_margin = 0.1;
  Skeleton hidden = Standing(0.0);
  hidden.scores.assign(17, 0.1f);  // nobody sees this one
  Skeleton behind = Standing(0.0);
  for (auto& p : behind.points_world) p.z() = -3;
  auto crops = SegmentationCrops(f.color_camera, f.world_from_camera,
                                 {Standing(-1.0), hidden, behind, Standing(2.9)}, options);
  ASSERT_TRUE(crops.ok()) << crops.status().ToString();
  ASSERT_EQ(crops->size(), 2u);
  // Largest first: the person at x = -1 m (the other is cut by the image border).
  const SegmentationCrop& c = (*crops)[0];
  // Keypoints from x -1.25..-0.75 m, y -0.72..0.85 m: 10 x 31.4 px, margin 3.14 px.
  EXPECT_NEAR(c.box_px.min_x, 59.5 - 25 - 3.14, 0.05);
  EXPECT_NEAR(c.box_px.max_x, 59.5 - 15 + 3.14, 0.05);
  EXPECT_NEAR(c.box_px.min_y, 44.5 - 14.4 - 3.14, 0.05);
  EXPECT_NEAR(c.box_px.max_y, 44.5 + 17 + 3.14, 0.05);
  // MediaPipe's region: centred on the mid-hip, upright.
  EXPECT_NEAR(c.body.centre_px.x(), 59.5 - 20, 1e-6);
  EXPECT_NEAR(c.body.centre_px.y(), 44.5, 1e-6);
  EXPECT_NEAR(c.body.rotation_rad, 0.0, 1e-9);
  EXPECT_GT(c.body.side_px, c.box_px.height());
  // The one cut by the right border is clipped to the image.
  EXPECT_EQ((*crops)[1].box_px.max_x, 120.0);
  EXPECT_NEAR((*crops)[1].visible.side_px, (*crops)[1].box_px.height(), 1e-9);
  options.max_people = 1;
  crops = SegmentationCrops(f.color_camera, f.world_from_camera, {Standing(2.9), Standing(-1.0)},
                            options);
  ASSERT_TRUE(crops.ok());
  ASSERT_EQ(crops->size(), 1u);
  EXPECT_LT((*crops)[0].box_px.max_x, 60.0);
  Skeleton broken = Standing(0);
  broken.points_world.pop_back();
  EXPECT_FALSE(SegmentationCrops(f.color_camera, f.world_from_camera, {broken}, options).ok());
}

}  // namespace
}  // namespace hybridmap::people
