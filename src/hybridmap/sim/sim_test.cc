#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <sstream>

#include "hybridmap/core/render.h"
#include "hybridmap/io/sequence.h"
#include "hybridmap/sim/activity_plan.h"
#include "hybridmap/sim/camera_path.h"
#include "hybridmap/sim/room.h"
#include "hybridmap/sim/simulator.h"

namespace hybridmap::sim {
namespace {

namespace fs = std::filesystem;

SimOptions SmallOptions(int seed, const std::string& trajectory) {
  SimOptions o;
  o.seed = seed;
  o.people = 0;
  o.frames = 12;
  o.width = 160;
  o.height = 120;
  o.trajectory = trajectory;
  o.noise_sigma = 0;
  return o;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 1e9;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Depth of `depth` at a sub-pixel position by bilinear interpolation of inverse depth (exact on a
// plane); false when a neighbour is invalid or the neighbours disagree by more than 2 cm.
bool SampleDepth(const DepthImage& depth, double u, double v, double* z) {
  const int x0 = static_cast<int>(std::floor(u)), y0 = static_cast<int>(std::floor(v));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= depth.width() || y0 + 1 >= depth.height()) return false;
  const double d[4] = {depth(x0, y0), depth(x0 + 1, y0), depth(x0, y0 + 1), depth(x0 + 1, y0 + 1)};
  const double lo = *std::min_element(d, d + 4), hi = *std::max_element(d, d + 4);
  if (lo <= 0 || hi - lo > 0.02) return false;
  const double a = u - x0, b = v - y0;
  const double inv =
      (1 - a) * (1 - b) / d[0] + a * (1 - b) / d[1] + (1 - a) * b / d[2] + a * b / d[3];
  *z = 1.0 / inv;
  return true;
}

// Median |reprojected depth of frame i - depth of frame j| over the pixels seen in both.
double ReprojectionMedianM(const SimFrame& fi, const SimFrame& fj, const PinholeCamera& camera,
                           int* count) {
  const Rigid3d j_from_i = fj.world_from_camera.Inverse() * fi.world_from_camera;
  std::vector<double> errors;
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      const float z = fi.static_depth(x, y);
      if (z <= 0) continue;
      const Eigen::Vector3d pj = j_from_i * camera.Unproject(x, y, z);
      if (pj.z() < 0.05) continue;
      const Eigen::Vector2d uv = camera.Project(pj);
      double zj;
      if (!SampleDepth(fj.static_depth, uv.x(), uv.y(), &zj)) continue;
      errors.push_back(std::abs(zj - pj.z()));
    }
  }
  *count = static_cast<int>(errors.size());
  return Median(errors);
}

TEST(RoomTest, SameSeedSameRoomOtherSeedOtherRoom) {
  RoomOptions options;
  std::mt19937_64 a(7), b(7), c(8);
  const Room ra = GenerateRoom(options, a), rb = GenerateRoom(options, b),
             rc = GenerateRoom(options, c);
  EXPECT_EQ(ra.mesh.vertices, rb.mesh.vertices);
  EXPECT_NE(
      ra.mesh.vertices.size() == rc.mesh.vertices.size() && ra.mesh.vertices == rc.mesh.vertices,
      true);
  EXPECT_EQ(ra.triangle_material.size(), ra.mesh.triangles.size());
  EXPECT_GE(ra.furniture.size(), 4u);
  EXPECT_GE(ra.width_m, 4.0);
  EXPECT_LE(ra.width_m, 7.0);
}

TEST(RoomTest, PathsAvoidFurniture) {
  RoomOptions options;
  options.furniture_count = 8;
  std::mt19937_64 rng(3);
  const Room room = GenerateRoom(options, rng);
  FloorGrid grid(room, 0.1, 0.4);
  for (int k = 0; k < 10; ++k) {
    Eigen::Vector2d a, b;
    ASSERT_TRUE(grid.RandomFree(rng, &a));
    ASSERT_TRUE(grid.RandomFree(rng, &b));
    const auto path = grid.Path(a, b);
    for (size_t i = 1; i < path.size(); ++i) {
      EXPECT_TRUE(grid.SegmentFree(path[i - 1], path[i]));
      for (const Footprint& f : room.furniture) {
        const Eigen::Vector2d p = path[i];
        EXPECT_FALSE(p.x() > f.min.x() && p.x() < f.max.x() && p.y() > f.min.y() &&
                     p.y() < f.max.y());
      }
    }
  }
}

TEST(RoomTest, OptionsValidate) {
  RoomOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.width_m = 1.0;
  EXPECT_NE(o.Validate().message().find("width_m"), std::string::npos);
  SimOptions s;
  s.people = 2;
  EXPECT_NE(s.Validate().message().find("body_model_dir"), std::string::npos);
  s.people = 0;
  s.trajectory = "car";
  EXPECT_NE(s.Validate().message().find("car"), std::string::npos);
}

TEST(ActivityPlanTest, ParsesTheActivitiesOption) {
  EXPECT_TRUE(ParseActivities("walk")->empty());
  EXPECT_EQ(ParseActivities("mixed")->size(), 5u);
  const auto some = ParseActivities("walk, sit,bend ,sit");
  ASSERT_TRUE(some.ok());
  EXPECT_EQ(*some, (std::vector<ActivityKind>{ActivityKind::kSit, ActivityKind::kBend}));
  EXPECT_NE(ParseActivities("walk,dance").status().message().find("'dance'"), std::string::npos);
  EXPECT_FALSE(ParseActivities("").ok());
  SimOptions o;
  o.people = 0;
  EXPECT_TRUE(o.Validate().ok());
  EXPECT_FALSE(o.PlansActivities());
  o.activities = "crouch";
  EXPECT_TRUE(o.Validate().ok());
  EXPECT_TRUE(o.PlansActivities());
  o.activities = "jump";
  EXPECT_NE(o.Validate().message().find("activities"), std::string::npos);
  o.activities = "walk";
  o.near_camera_stops = 2;
  EXPECT_TRUE(o.PlansActivities());
  o.near_camera_stops = -1;
  EXPECT_NE(o.Validate().message().find("near_camera_stops"), std::string::npos);
  o.near_camera_stops = 0;
  o.activity_interval_s = 0.1;
  EXPECT_NE(o.Validate().message().find("activity_interval_s"), std::string::npos);
  o.activity_interval_s = 6;
  o.activity_duration_s = 0;
  EXPECT_NE(o.Validate().message().find("activity_duration_s"), std::string::npos);
  EXPECT_STREQ(ActivityLabel(ActivityKind::kSit), "sitting");
  EXPECT_STREQ(ActivityLabel(ActivityKind::kGesture), "standing");
}

TEST(ActivityPlanTest, FloorPathsWalkAndCut) {
  const FloorPath path({{0, 0}, {2, 0}, {2, 1}});
  EXPECT_DOUBLE_EQ(path.length(), 3.0);
  EXPECT_LT((path.At(2.5) - Eigen::Vector2d(2, 0.5)).norm(), 1e-12);
  EXPECT_LT((path.At(-1) - Eigen::Vector2d(0, 0)).norm(), 1e-12);
  EXPECT_NEAR(path.Yaw(1.0), 0.0, 1e-12);
  EXPECT_NEAR(path.Yaw(2.7), M_PI / 2, 1e-12);
  EXPECT_NEAR(path.Yaw(2.0), M_PI / 4, 1e-9);  // smoothed round the corner
  const FloorPath cut = path.Prefix(2.5);
  EXPECT_DOUBLE_EQ(cut.length(), 2.5);
  EXPECT_EQ(cut.points.size(), 3u);
}

TEST(ActivityPlanTest, SofasOfferSeatsFacingAwayFromTheirBacks) {
  int sofas = 0;
  for (int seed = 1; seed <= 10; ++seed) {
    RoomOptions options;
    std::mt19937_64 rng(seed);
    const Room room = GenerateRoom(options, rng);
    for (const SeatSlot& slot : FindSeatSlots(room)) {
      const Footprint& f = room.furniture[static_cast<size_t>(slot.furniture)];
      ASSERT_GT(f.seat_height_m, 0.3);
      EXPECT_DOUBLE_EQ(slot.height_m, f.seat_height_m);
      // The edge is on the footprint's boundary, the front points out of it.
      const Eigen::Vector2d out = slot.edge + 0.05 * slot.front, in = slot.edge - 0.05 * slot.front;
      EXPECT_TRUE(in.x() > f.min.x() && in.x() < f.max.x() && in.y() > f.min.y() &&
                  in.y() < f.max.y());
      EXPECT_FALSE(out.x() > f.min.x() && out.x() < f.max.x() && out.y() > f.min.y() &&
                   out.y() < f.max.y());
      if (f.kind == "sofa") {
        ++sofas;
        // Sofas stand against a wall: the front faces into the room.
        const Eigen::Vector2d centre = 0.5 * (f.min + f.max);
        const Eigen::Vector2d room_centre(room.width_m / 2, room.depth_m / 2);
        EXPECT_GT(slot.front.dot(room_centre - centre), 0.0);
        EXPECT_NEAR(slot.depth_m, std::min(f.max.x() - f.min.x(), f.max.y() - f.min.y()) - 0.2,
                    1e-6);
      } else {
        EXPECT_EQ(f.kind, "box");
      }
    }
  }
  EXPECT_GE(sofas, 10);  // two or three slots a sofa, most rooms have one
}

TEST(TrajectoryTest, DroneTakesOffTrainsAndFliesInTheRoom) {
  RoomOptions options;
  std::mt19937_64 rng(5);
  const Room room = GenerateRoom(options, rng);
  const auto poses = MakeTrajectory(TrajectoryKind::kDrone, room, 600, 30.0, {}, rng);
  ASSERT_EQ(poses.size(), 600u);
  EXPECT_LT(poses[0].translation().z(), 0.3);           // on the ground
  EXPECT_NEAR(poses[60].translation().z(), 1.0, 0.05);  // taken off after 2 s
  double lo = 1e9, hi = -1e9;
  for (int i = 60; i < 180; ++i) {
    lo = std::min(lo, poses[i].translation().z());
    hi = std::max(hi, poses[i].translation().z());
  }
  EXPECT_GT(hi - lo, 0.4);  // the up-and-down training motion
  for (int i = 200; i < 600; ++i) {
    const Eigen::Vector3d p = poses[i].translation();
    EXPECT_GT(p.z(), 0.5);
    EXPECT_LT(p.z(), 2.3);
    EXPECT_GT(p.x(), 0.0);
    EXPECT_LT(p.x(), room.width_m);
  }
  // The camera's y axis (down) points down: no roll.
  EXPECT_LT((poses[300].RotationMatrix() * Eigen::Vector3d::UnitY()).z(), 0.0);
}

TEST(TrajectoryTest, FlyingAroundAPersonWhoCrossesThePathNeverJumps) {
  RoomOptions options;
  std::mt19937_64 rng(5);
  const Room room = GenerateRoom(options, rng);
  std::mt19937_64 plan_rng = rng, push_rng = rng, fly_rng = rng;
  const double fps = 30.0;
  const auto plan = MakeTrajectory(TrajectoryKind::kDrone, room, 600, fps, {}, plan_rng);
  // A person walks at 1 m/s across the planned path, through the camera's planned place at
  // frame 400.
  const Eigen::Vector2d crossing = plan[400].translation().head<2>();
  Eigen::Vector2d motion = (plan[401].translation() - plan[399].translation()).head<2>();
  const Eigen::Vector2d across = motion.norm() > 1e-6
                                     ? Eigen::Vector2d(-motion.y(), motion.x()).normalized()
                                     : Eigen::Vector2d(1, 0);
  const PeopleAt person = [&](double t) {
    return std::vector<Eigen::Vector2d>{crossing + (t - 400 / fps) * across};
  };
  const auto push = MakeTrajectory(TrajectoryKind::kDrone, room, 600, fps, {}, push_rng, person,
                                   Avoidance::kPush);
  const auto fly =
      MakeTrajectory(TrajectoryKind::kDrone, room, 600, fps, {}, fly_rng, person, Avoidance::kFly);
  const auto largest_step = [](const std::vector<Rigid3d>& poses) {
    double largest = 0;
    for (size_t i = 1; i < poses.size(); ++i)
      largest = std::max(largest, (poses[i].translation() - poses[i - 1].translation()).norm());
    return largest;
  };
  EXPECT_GT(largest_step(push), 0.5);  // pushed from one side of the person to the other
  EXPECT_LT(largest_step(fly), 0.12);  // the plan's speed and 1.5 m/s more, at most
  int close = 0;
  for (int i = 0; i < 600; ++i)
    close += (fly[i].translation().head<2>() - person(i / fps)[0]).norm() < 1.0;
  EXPECT_LT(close, 15);  // half a second within 1 m at most
}

TEST(SimTest, TheAltitudeStreamIsATellosTimeOfFlightSensor) {
  SimOptions options;
  options.people = 0;
  std::vector<double> times, heights;
  for (int i = 0; i < 300; ++i) {  // 10 s at 30 fps, climbing from 0.1 m to 2.1 m
    times.push_back(i / 30.0);
    heights.push_back(0.1 + 2.0 * i / 299.0);
  }
  const std::string csv = SimulatedAltitudeCsv(options, times, heights);
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t,height_m,tof_cm");
  int samples = 0, off = 0;
  double last_t = -1;
  while (std::getline(in, line)) {
    double t = 0, h = 0;
    int tof = 0;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%d", &t, &h, &tof), 3) << line;
    EXPECT_GE(tof, 10);                                     // it reads 10 on the floor
    EXPECT_NEAR(h, (tof - 10) * 1.1 / 100, 1e-3);           // the original client's correction
    EXPECT_NEAR(t - last_t, 0.1, last_t < 0 ? 1e9 : 0.02);  // 10 Hz
    const double truth = 0.1 + 2.0 * t / (299.0 / 30.0);
    off += std::abs(h - truth) > 0.05;  // the glitches
    EXPECT_LT(std::abs(h - truth), 0.8);
    last_t = t;
    ++samples;
  }
  EXPECT_EQ(samples, 100);
  EXPECT_LE(off, 5) << "about 1 % glitches";
  options.altitude_rate_hz = 0;
  EXPECT_EQ(SimulatedAltitudeCsv(options, times, heights), "t,height_m,tof_cm\n");
  options.altitude_noise_cm = -1;
  EXPECT_FALSE(options.Validate().ok());
}

TEST(SimTest, StaticDepthReprojectsBetweenFramesWithinAMillimetre) {
  for (const char* trajectory : {"drone", "handheld", "orbit"}) {
    auto sim = Simulator::Create(SmallOptions(11, trajectory));
    ASSERT_TRUE(sim.ok()) << sim.status().ToString();
    SimFrame a, b;
    const int n = (*sim)->frame_count();
    ASSERT_TRUE((*sim)->Render(n - 4, &a).ok());
    ASSERT_TRUE((*sim)->Render(n - 1, &b).ok());
    int count = 0;
    const double median = ReprojectionMedianM(a, b, (*sim)->camera(), &count);
    EXPECT_GT(count, 1500) << trajectory << " median " << median;
    EXPECT_LT(median, 1e-3) << trajectory;
    // Without people, the depth is the static depth.
    EXPECT_EQ(a.depth, a.static_depth);
    EXPECT_GT(CountValid(a.depth), a.depth.size() * 9 / 10);
  }
}

TEST(SimTest, StaticMeshAgreesWithStaticDepth) {
  auto sim = Simulator::Create(SmallOptions(12, "drone"));
  ASSERT_TRUE(sim.ok());
  SimFrame f;
  ASSERT_TRUE((*sim)->Render(8, &f).ok());
  const MeshRender r =
      RenderMeshWithDepth((*sim)->room().mesh, (*sim)->camera(), f.world_from_camera);
  std::vector<double> diff;
  for (size_t p = 0; p < f.static_depth.size(); ++p) {
    if (f.static_depth.data()[p] > 0 && r.depth.data()[p] > 0) {
      diff.push_back(std::abs(f.static_depth.data()[p] - r.depth.data()[p]));
    }
  }
  EXPECT_GT(diff.size(), f.static_depth.size() * 9 / 10);
  EXPECT_LT(Median(diff), 1e-3);
}

TEST(SimTest, TexturedColourAndDeterminism) {
  auto a = Simulator::Create(SmallOptions(21, "orbit"));
  auto b = Simulator::Create(SmallOptions(21, "orbit"));
  auto c = Simulator::Create(SmallOptions(22, "orbit"));
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  SimFrame fa, fb, fc;
  ASSERT_TRUE((*a)->Render(3, &fa).ok());
  ASSERT_TRUE((*b)->Render(5, &fb).ok());  // order does not matter
  ASSERT_TRUE((*b)->Render(3, &fb).ok());
  ASSERT_TRUE((*c)->Render(3, &fc).ok());
  EXPECT_EQ(fa.color, fb.color);
  EXPECT_EQ(fa.depth, fb.depth);
  EXPECT_NE(fa.color, fc.color);
  // The thread budget does not change the output.
  SimOptions one_thread = SmallOptions(21, "orbit");
  one_thread.threads = 1;
  auto d = Simulator::Create(one_thread);
  ASSERT_TRUE(d.ok());
  SimFrame fd;
  ASSERT_TRUE((*d)->Render(3, &fd).ok());
  EXPECT_EQ(fa.color, fd.color);
  // Texture: a good share of neighbouring pixels differ.
  int differing = 0, total = 0;
  for (int y = 0; y < fa.color.height(); ++y) {
    for (int x = 1; x < fa.color.width(); ++x) {
      const Rgb8 p = fa.color(x, y), q = fa.color(x - 1, y);
      differing += std::abs(p.g - q.g) > 2;
      ++total;
    }
  }
  EXPECT_GT(differing, total / 10);
}

TEST(SimTest, MotionBlurNoiseAndExposureKeepGroundTruthExact) {
  SimOptions plain = SmallOptions(41, "handheld");
  SimOptions effects = plain;
  effects.blur_samples = 3;
  effects.noise_sigma = 3.0;
  effects.exposure_variation = 0.3;
  auto a = Simulator::Create(plain);
  auto b = Simulator::Create(effects);
  auto c = Simulator::Create(effects);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  SimFrame fa, fb, fc;
  ASSERT_TRUE((*a)->Render(6, &fa).ok());
  ASSERT_TRUE((*b)->Render(6, &fb).ok());
  ASSERT_TRUE((*c)->Render(6, &fc).ok());
  EXPECT_EQ(fa.depth, fb.depth);  // ground truth is the frame's own instant
  EXPECT_NE(fa.color, fb.color);
  EXPECT_EQ(fb.color, fc.color);  // noise is seeded
}

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(SimTest, WritesAReadableSequenceByteIdenticallyForASeed) {
  const fs::path root = fs::temp_directory_path() / "hybridmap_sim_test";
  fs::remove_all(root);
  SimOptions o = SmallOptions(31, "drone");
  o.frames = 3;
  o.width = 64;
  o.height = 48;
  o.noise_sigma = 2.0;
  ASSERT_TRUE(WriteSimSequence(o, root / "a").ok());
  ASSERT_TRUE(WriteSimSequence(o, root / "b").ok());
  o.seed = 32;
  ASSERT_TRUE(WriteSimSequence(o, root / "c").ok());
  EXPECT_FALSE(WriteSimSequence(o, root / "c").ok());  // refuses to overwrite
  for (const char* name :
       {"frame-000002.color.png", "frame-000002.depth.png", "frame-000002.pose.txt",
        "frame-000001.static_depth.png", "frame-000001.instances.png", "static_mesh.ply",
        "scene.json", "skeletons.json", "calib.json"}) {
    ASSERT_TRUE(fs::exists(root / "a" / name)) << name;
    EXPECT_EQ(ReadAll(root / "a" / name), ReadAll(root / "b" / name)) << name;
  }
  EXPECT_NE(ReadAll(root / "a" / "static_mesh.ply"), ReadAll(root / "c" / "static_mesh.ply"));
  auto seq = OpenSequence(root / "a");
  ASSERT_TRUE(seq.ok()) << seq.status().ToString();
  EXPECT_EQ((*seq)->size(), 3);
  EXPECT_TRUE((*seq)->has_depth());
  auto frame = (*seq)->Read(2);
  ASSERT_TRUE(frame.ok());
  auto sim = Simulator::Create(SmallOptions(31, "drone"));
  ASSERT_TRUE(sim.ok());
  EXPECT_LT(TranslationBetweenM(frame->world_from_camera, (*sim)->poses()[2]), 1e-9);
  fs::remove_all(root);
}

}  // namespace
}  // namespace hybridmap::sim
