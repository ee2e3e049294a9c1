// Tests of the synthetic people (they load the body model and BVH clips from data/).
#include "hybridmap/sim/body.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "hybridmap/sim/activity_plan.h"
#include "hybridmap/sim/bvh.h"
#include "hybridmap/sim/simulator.h"

namespace hybridmap::sim {
namespace {

const std::filesystem::path kData = std::filesystem::path(HYBRIDMAP_SOURCE_DIR) / "data";

SimOptions PeopleOptions(int seed) {
  SimOptions o;
  o.seed = seed;
  o.people = 3;
  o.frames = 40;
  o.width = 160;
  o.height = 120;
  o.trajectory = "orbit";
  o.body_model_dir = (kData / "body-model").string();
  o.mocap_dir = (kData / "cmu-mocap").string();
  return o;
}

TEST(BodyTest, LoadsSkinsAndStandsOnTheFloor) {
  auto model = LoadMpfb2BodyModel(kData / "body-model");
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  EXPECT_EQ(model->joints.size(), 31u);
  EXPECT_GT(model->triangles.size(), 20000u);
  auto clip = ReadBvh(kData / "cmu-mocap" / "scaled_131_01.bvh");
  ASSERT_TRUE(clip.ok()) << clip.status().ToString();
  EXPECT_EQ(clip->joints.size(), 31u);
  auto walk = FindWalkCycle(*clip);
  ASSERT_TRUE(walk.ok());
  EXPECT_GT(walk->speed_mps, 0.6);
  EXPECT_LT(walk->speed_mps, 2.0);
  EXPECT_GT(walk->last - walk->first, 120);
  Person person(*model, BodyShape{}, Appearance{}, *walk);
  EXPECT_GT(person.height_m(), 1.5);
  EXPECT_LT(person.height_m(), 1.95);
  PosedBody pose;
  for (double t : {0.0, 0.4, 1.1}) {
    person.Pose(t, Eigen::Vector2d(2.0, 3.0), 0.5 * M_PI, &pose);  // facing +y
    float min_z = 1e9f, max_z = -1e9f;
    for (const auto& v : pose.vertices) {
      min_z = std::min(min_z, v.z());
      max_z = std::max(max_z, v.z());
    }
    EXPECT_NEAR(min_z, 0.0, 1e-5);
    EXPECT_GT(max_z, 1.4);
    const auto& s = pose.smpl24;
    const auto& c = pose.coco17;
    EXPECT_GT(s[15].z(), s[12].z());  // head above neck
    EXPECT_GT(s[12].z(), s[0].z());   // neck above pelvis
    EXPECT_GT(s[0].z(), s[4].z());    // pelvis above knee
    EXPECT_NEAR((s[0].head<2>() - Eigen::Vector2d(2.0, 3.0)).norm(), 0.0, 0.25);
    EXPECT_GT(c[0].y() - s[15].y(), 0.03);  // nose in front of the head (facing +y)
    EXPECT_LT(c[1].x(), c[2].x());          // left of a person facing +y is -x
    EXPECT_GT(c[11].z(), s[1].z());         // COCO hips above the femoral heads
  }
}

TEST(BodyTest, KeypointsInTheirMasksAndStaticDepthOutsidePeople) {
  auto sim = Simulator::Create(PeopleOptions(4));
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  int visible = 0, people_seen = 0;
  for (int i = 0; i < (*sim)->frame_count(); i += 13) {
    SimFrame f;
    ASSERT_TRUE((*sim)->Render(i, &f).ok());
    ASSERT_EQ(f.people.size(), 3u);
    for (size_t p = 0; p < f.depth.size(); ++p) {
      if (f.instances.data()[p] == 0) {
        ASSERT_EQ(f.depth.data()[p], f.static_depth.data()[p]);
      } else {
        ASSERT_LE(f.depth.data()[p], f.static_depth.data()[p]);
        ASSERT_EQ(f.people_mask.data()[p], kMaskOn);
      }
    }
    for (const PersonTruth& t : f.people) {
      people_seen += t.mask_pixels > 50;
      for (int j = 0; j < kCoco17Count; ++j) {
        if (!t.coco17_visible[j]) continue;
        ++visible;
        const int u = static_cast<int>(std::lround(t.coco17_px[j].x()));
        const int v = static_cast<int>(std::lround(t.coco17_px[j].y()));
        ASSERT_TRUE(f.instances.Contains(u, v));
        EXPECT_EQ(f.instances(u, v), t.id + 1);
      }
      for (int j = 0; j < kSmpl24Count; ++j) {
        if (!t.smpl24_visible[j]) continue;
        const int u = static_cast<int>(std::lround(t.smpl24_px[j].x()));
        const int v = static_cast<int>(std::lround(t.smpl24_px[j].y()));
        EXPECT_EQ(f.instances(u, v), t.id + 1);
      }
    }
  }
  EXPECT_GT(people_seen, 0);
  EXPECT_GT(visible, 10);
}

TEST(BodyTest, PeopleAreDeterministicAndVary) {
  auto a = Simulator::Create(PeopleOptions(9));
  auto b = Simulator::Create(PeopleOptions(9));
  ASSERT_TRUE(a.ok() && b.ok()) << a.status().ToString();
  SimFrame fa, fb;
  ASSERT_TRUE((*a)->Render(20, &fa).ok());
  ASSERT_TRUE((*b)->Render(20, &fb).ok());
  EXPECT_EQ(fa.color, fb.color);
  EXPECT_EQ(fa.instances, fb.instances);
  const auto scene = (*a)->SceneJson();
  ASSERT_EQ(scene["people"].size(), 3u);
  EXPECT_NE(scene["people"][0]["appearance"]["shirt"], scene["people"][1]["appearance"]["shirt"]);
  // The people move: positions differ a second apart.
  const auto p0 = (*a)->PeopleAt(0.0), p1 = (*a)->PeopleAt(1.0);
  EXPECT_GT((p0[0] - p1[0]).norm(), 0.5);
}

// SMPL-24 indices.
constexpr int kPelvis = 0, kLeftHip = 1, kRightHip = 2, kLeftKnee = 4, kRightKnee = 5,
              kLeftAnkle = 7, kRightAnkle = 8, kNeck = 12, kHead = 15, kRightWrist = 21;

Eigen::Vector3d MidHip(const std::array<Eigen::Vector3d, kSmpl24Count>& s) {
  return 0.5 * (s[kLeftHip] + s[kRightHip]);
}
// Angle (deg) of the pelvis-to-neck line from the vertical.
double TorsoTiltDeg(const std::array<Eigen::Vector3d, kSmpl24Count>& s) {
  return std::acos((s[kNeck] - s[kPelvis]).normalized().z()) * 180.0 / M_PI;
}
// Angle (deg) of a segment from the horizontal.
double ElevationDeg(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  const Eigen::Vector3d d = to - from;
  return std::atan2(d.z(), d.head<2>().norm()) * 180.0 / M_PI;
}
// Knee flexion (deg): 0 for a straight leg.
double KneeFlexDeg(const std::array<Eigen::Vector3d, kSmpl24Count>& s, int hip, int knee,
                   int ankle) {
  const Eigen::Vector3d a = (s[knee] - s[hip]).normalized(), b = (s[ankle] - s[knee]).normalized();
  return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180.0 / M_PI;
}

struct Rig {
  BodyModel model;
  BvhClip clip;
  WalkCycle walk;
};
const Rig& LoadRig() {
  static const Rig* rig = [] {
    auto model = LoadMpfb2BodyModel(kData / "body-model");
    auto clip = ReadBvh(kData / "cmu-mocap" / "scaled_131_01.bvh");
    auto* r = new Rig{std::move(*model), std::move(*clip), {}};
    r->walk = *FindWalkCycle(r->clip);
    return r;
  }();
  return *rig;
}

TEST(ActivityPoseTest, SittingOnTheSeatFeetOnTheFloor) {
  const Rig& rig = LoadRig();
  for (const BodyShape shape : {BodyShape{0, 0.0, 0.0}, BodyShape{1, 0.8, 0.8},
                                BodyShape{0, -0.8, -0.8}, BodyShape{1, -0.5, 0.6}}) {
    Person person(rig.model, shape, Appearance{}, rig.walk);
    PosedBody standing;
    person.Pose(0.0, Eigen::Vector2d::Zero(), 0.0, ActivityPose{}, &standing);
    const double knee_height = standing.smpl24[kLeftKnee].z();
    for (double seat : {0.40, 0.45, 0.55}) {
      // Feet on the floor, unless the seat is about as high as the knees (a short person).
      const double hanging = seat + 0.05 > knee_height ? 0.2 : 1e-3;
      ActivityPose a;
      a.kind = ActivityKind::kSit;
      a.seat_height_m = seat;
      const SitLayout layout = person.SitLayoutFor(seat);
      EXPECT_GT(layout.stance_ahead_m, 0.2);
      EXPECT_LT(layout.stance_ahead_m, 0.85);
      EXPECT_GT(layout.edge_ahead_m, 0.12);
      EXPECT_LT(layout.edge_ahead_m, layout.stance_ahead_m);
      for (double t : {0.0, 2.0, 5.5}) {
        a.time_s = t;
        PosedBody pose;
        person.Pose(0.4, Eigen::Vector2d(2.0, 3.0), 0.0, a, &pose);  // facing +x
        const auto& s = pose.smpl24;
        const Eigen::Vector3d hip = MidHip(s);
        EXPECT_GE(hip.z(), seat) << "weight " << shape.weight << " seat " << seat;
        EXPECT_NEAR(hip.z(), seat, 0.10) << "weight " << shape.weight << " seat " << seat;
        // The pelvis over the seat, behind the feet (the stance at x = 2).
        EXPECT_NEAR(s[kPelvis].x(), 2.0 - layout.stance_ahead_m, 0.02);
        for (int ankle : {kLeftAnkle, kRightAnkle}) EXPECT_LT(s[ankle].z(), 0.12 + hanging);
        float min_z = 1e9f;
        for (const auto& v : pose.vertices) min_z = std::min(min_z, v.z());
        EXPECT_GT(min_z, -1e-3);  // the soles on the floor, not below it
        EXPECT_LT(min_z, hanging);
        for (auto [hip_j, knee, ankle] : {std::array{kLeftHip, kLeftKnee, kLeftAnkle},
                                          std::array{kRightHip, kRightKnee, kRightAnkle}}) {
          EXPECT_LT(std::abs(ElevationDeg(s[hip_j], s[knee])), 30.0);  // thighs about level
          EXPECT_LT(ElevationDeg(s[knee], s[ankle]), -60.0);           // shins down
          EXPECT_GT(s[knee].x(), s[hip_j].x() + 0.2);                  // knees forward
        }
        EXPECT_LT(TorsoTiltDeg(s), 30.0);  // sitting up
        // Nothing of the seated body over the seat (up to its front edge, where the simulator
        // puts it) is below its top.
        const double edge = 2.0 - layout.stance_ahead_m + layout.edge_ahead_m;
        int under = 0;
        for (const auto& v : pose.vertices) under += v.x() < edge - 0.02 && v.z() < seat - 0.03;
        EXPECT_LT(under, static_cast<int>(pose.vertices.size()) / 100);
      }
    }
  }
}

TEST(ActivityPoseTest, BendingCrouchingAndGesturing) {
  const Rig& rig = LoadRig();
  Person person(rig.model, BodyShape{1, 0.2, 0.1}, Appearance{}, rig.walk);
  PosedBody pose;
  ActivityPose a;
  for (double bend : {0.8, 1.2, 1.5}) {
    for (bool reach : {false, true}) {
      a.kind = ActivityKind::kBend;
      a.bend_rad = bend;
      a.reach = reach;
      person.Pose(0.0, Eigen::Vector2d(1.0, 1.0), 0.3, a, &pose);
      const auto& s = pose.smpl24;
      EXPECT_GT(TorsoTiltDeg(s), 40.0) << bend;
      EXPECT_NEAR(TorsoTiltDeg(s), bend * 180 / M_PI, 8.0);
      const double flex = KneeFlexDeg(s, kLeftHip, kLeftKnee, kLeftAnkle);
      EXPECT_GT(flex, 5.0);  // knees slightly bent
      EXPECT_LT(flex, 50.0);
      EXPECT_LT(s[kHead].z(), s[kNeck].z() + 0.15);  // the head forward, not up
      EXPECT_LT(s[kRightWrist].z(), MidHip(s).z());  // hands hanging or reaching down
      float min_z = 1e9f;
      for (const auto& v : pose.vertices) min_z = std::min(min_z, v.z());
      EXPECT_NEAR(min_z, 0.0, 1e-3);
    }
  }
  a = ActivityPose{};
  a.kind = ActivityKind::kCrouch;
  person.Pose(0.0, Eigen::Vector2d(1.0, 1.0), 0.3, a, &pose);
  EXPECT_LT(MidHip(pose.smpl24).z(), 0.7);
  EXPECT_LT(MidHip(pose.smpl24).z(), 0.35 * person.height_m());
  EXPECT_GT(KneeFlexDeg(pose.smpl24, kRightHip, kRightKnee, kRightAnkle), 80.0);
  for (int ankle : {kLeftAnkle, kRightAnkle}) EXPECT_LT(pose.smpl24[ankle].z(), 0.12);
  a = ActivityPose{};
  a.kind = ActivityKind::kGesture;
  a.gesture = Gesture::kWaveRight;
  person.Pose(0.0, Eigen::Vector2d(1.0, 1.0), 0.3, a, &pose);
  EXPECT_GT(pose.smpl24[kRightWrist].z(), pose.smpl24[kHead].z());  // the hand up, waving
  a.gesture = Gesture::kArmsUp;
  person.Pose(0.0, Eigen::Vector2d(1.0, 1.0), 0.3, a, &pose);
  EXPECT_GT(pose.smpl24[20].z(), pose.smpl24[kHead].z());
  EXPECT_GT(pose.smpl24[kRightWrist].z(), pose.smpl24[kHead].z());
  a.gesture = Gesture::kLookAround;  // the head turns
  a.time_s = 0.0;
  person.Pose(0.0, Eigen::Vector2d(1.0, 1.0), 0.3, a, &pose);
  const Eigen::Vector3d nose0 = pose.coco17[0] - pose.smpl24[kHead];
  a.time_s = 1.2;
  person.Pose(0.0, Eigen::Vector2d(1.0, 1.0), 0.3, a, &pose);
  const Eigen::Vector3d nose1 = pose.coco17[0] - pose.smpl24[kHead];
  EXPECT_GT(std::acos(nose0.head<2>().normalized().dot(nose1.head<2>().normalized())), 0.5);
}

TEST(ActivityPoseTest, BlendsAreSmoothAndKeepTheFeetInPlace) {
  const Rig& rig = LoadRig();
  Person person(rig.model, BodyShape{}, Appearance{}, rig.walk);
  const Eigen::Vector2d at(2.0, 2.0);
  PosedBody walking, blended;
  person.Pose(0.7, at, 1.0, &walking);
  ActivityPose a;
  a.walk_weight = 1.0;  // exactly the walking pose
  person.Pose(0.7, at, 1.0, a, &blended);
  EXPECT_EQ(walking.vertices, blended.vertices);
  EXPECT_EQ(walking.coco17, blended.coco17);
  auto max_move = [](const PosedBody& p, const PosedBody& q) {
    double m = 0.0;
    for (size_t i = 0; i < p.vertices.size(); ++i) {
      m = std::max(m, double{(p.vertices[i] - q.vertices[i]).norm()});
    }
    return m;
  };
  // Walking -> standing by small steps: no jumps.
  PosedBody previous = walking;
  for (int k = 1; k <= 20; ++k) {
    a.walk_weight = 1.0 - k / 20.0;
    a.weight = 0.0;
    person.Pose(0.7, at, 1.0, a, &blended);
    EXPECT_LT(max_move(previous, blended), 0.08) << a.walk_weight;
    previous = blended;
  }
  // Standing -> each activity: no jumps, the point between the feet stays, each foot within
  // a few centimetres of where it stood.
  for (ActivityKind kind : {ActivityKind::kSit, ActivityKind::kBend, ActivityKind::kCrouch,
                            ActivityKind::kGesture, ActivityKind::kStand}) {
    a = ActivityPose{};
    a.kind = kind;
    a.weight = 0.0;
    PosedBody standing;
    person.Pose(0.7, at, 1.0, a, &standing);
    previous = standing;
    for (int k = 1; k <= 20; ++k) {
      a.weight = k / 20.0;
      person.Pose(0.7, at, 1.0, a, &blended);
      EXPECT_LT(max_move(previous, blended), 0.15) << ActivityKindName(kind) << " " << a.weight;
      const auto& s = blended.smpl24;
      const Eigen::Vector2d feet = 0.5 * (s[kLeftAnkle] + s[kRightAnkle]).head<2>();
      EXPECT_LT(
          (feet - 0.5 * (standing.smpl24[kLeftAnkle] + standing.smpl24[kRightAnkle]).head<2>())
              .norm(),
          0.02)
          << ActivityKindName(kind);
      for (int ankle : {kLeftAnkle, kRightAnkle}) {
        EXPECT_LT((s[ankle] - standing.smpl24[ankle]).head<2>().norm(), 0.09)
            << ActivityKindName(kind);
      }
      previous = blended;
    }
  }
}

SimOptions ActivityOptions(int seed, int people, const std::string& activities, int stops) {
  SimOptions o = PeopleOptions(seed);
  o.people = people;
  o.activities = activities;
  o.near_camera_stops = stops;
  o.fps = 5.0;
  o.frames = 100;  // 20 s
  o.width = 96;
  o.height = 72;
  o.noise_sigma = 0.0;
  return o;
}

TEST(SimActivityTest, DefaultOptionsGiveTheWalkingOnlySimulator) {
  // The keypoints of the simulator before activities (commit 8f676fb: `hybridmap sim --set
  // seed=3 --set frames=20`, skeletons.json frame 15, person 1); the image size does not move
  // the people.
  SimOptions o = PeopleOptions(3);
  o.frames = 20;
  o.trajectory = "drone";
  EXPECT_FALSE(o.PlansActivities());
  auto sim = Simulator::Create(o);
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  SimFrame f;
  ASSERT_TRUE((*sim)->Render(15, &f).ok());
  ASSERT_EQ(f.people.size(), 3u);
  const PersonTruth& p = f.people[1];
  EXPECT_TRUE(p.activity.empty());
  EXPECT_LT((p.smpl24[0] - Eigen::Vector3d(3.170749, 1.760676, 0.941469)).norm(), 2e-6);
  EXPECT_LT((p.smpl24[20] - Eigen::Vector3d(3.045359, 1.920991, 1.038833)).norm(), 2e-6);
  EXPECT_LT((p.coco17[0] - Eigen::Vector3d(3.337018, 1.908886, 1.421435)).norm(), 2e-6);
  EXPECT_LT((p.coco17[15] - Eigen::Vector3d(3.104953, 1.701223, 0.08144)).norm(), 2e-6);
  const auto scene = (*sim)->SceneJson();
  EXPECT_FALSE(scene.contains("activities"));
  EXPECT_FALSE(scene["people"][0].contains("actions"));
  // "walk" named explicitly is the default.
  o.activities = "walk";
  EXPECT_FALSE(o.PlansActivities());
  o.activities = "walk,sit";
  EXPECT_TRUE(o.PlansActivities());
}

// The planned actions of a sim's scene.json.
struct Planned {
  std::string kind;
  double hold_start, hold_end, seat_height = 0;
  int seat = -1;
  bool near_camera = false;
};
std::vector<std::vector<Planned>> PlannedActions(const nlohmann::json& scene) {
  std::vector<std::vector<Planned>> out;
  for (const auto& person : scene["people"]) {
    out.emplace_back();
    if (!person.contains("actions")) continue;
    for (const auto& a : person["actions"]) {
      Planned p{a["kind"], a["hold_start_s"], a["hold_end_s"]};
      p.near_camera = a["near_camera"];
      if (a.contains("seat")) {
        p.seat = a["seat"]["furniture"];
        p.seat_height = a["seat"]["height_m"];
      }
      out.back().push_back(p);
    }
  }
  return out;
}

TEST(SimActivityTest, FivePeopleSitBendCrouchAndKeepOffTheFurniture) {
  std::map<std::string, int> held, labels;
  for (int seed : {5, 12}) {
    auto sim = Simulator::Create(ActivityOptions(seed, 5, "mixed", 0));
    ASSERT_TRUE(sim.ok()) << sim.status().ToString();
    const Room& room = (*sim)->room();
    const auto plans = PlannedActions((*sim)->SceneJson());
    ASSERT_EQ(plans.size(), 5u);
    std::vector<std::array<Eigen::Vector3d, kSmpl24Count>> last(5);
    std::vector<std::string> last_activity(5);
    for (int i = 0; i < (*sim)->frame_count(); ++i) {
      SimFrame f;
      ASSERT_TRUE((*sim)->Render(i, &f).ok());
      ASSERT_EQ(f.people.size(), 5u);
      for (size_t k = 0; k < 5; ++k) {
        const PersonTruth& p = f.people[k];
        const auto& s = p.smpl24;
        ++labels[p.activity];
        // Smooth: no keypoint jumps between frames (0.2 s apart) in or out of activities.
        if (i > 0 && (p.activity != "walking" || last_activity[k] != "walking")) {
          for (int j = 0; j < kSmpl24Count; ++j) {
            EXPECT_LT((s[j] - last[k][j]).norm(), 0.7)
                << "seed " << seed << " frame " << i << " person " << k << " joint " << j << " "
                << p.activity;
          }
        }
        last[k] = s;
        last_activity[k] = p.activity;
        if (p.activity == "walking") {  // the legs keep off the furniture
          for (int j : {0, 1, 2, 4, 5, 7, 8, 10, 11}) {
            for (const Footprint& fp : room.furniture) {
              const bool inside = s[j].x() > fp.min.x() && s[j].x() < fp.max.x() &&
                                  s[j].y() > fp.min.y() && s[j].y() < fp.max.y() &&
                                  s[j].z() < fp.height_m;
              EXPECT_FALSE(inside) << "seed " << seed << " frame " << i << " person " << k
                                   << " joint " << j << " in a " << fp.kind;
            }
          }
        }
        for (const Planned& a : plans[k]) {
          if (f.timestamp_s < a.hold_start || f.timestamp_s > a.hold_end) continue;
          ++held[a.kind];
          if (a.kind == "sit") {
            EXPECT_EQ(p.activity, "sitting");
            const Eigen::Vector3d hip = MidHip(s);
            EXPECT_NEAR(hip.z(), a.seat_height, 0.10);
            EXPECT_GE(hip.z(), a.seat_height);
            const Footprint& seat = room.furniture[static_cast<size_t>(a.seat)];
            EXPECT_TRUE(hip.x() > seat.min.x() && hip.x() < seat.max.x() &&
                        hip.y() > seat.min.y() && hip.y() < seat.max.y());
            // The feet on the floor (a short person's may hang a little from a sofa).
            for (int ankle : {kLeftAnkle, kRightAnkle}) EXPECT_LT(s[ankle].z(), 0.2);
          } else if (a.kind == "bend") {
            EXPECT_EQ(p.activity, "bending");
            EXPECT_GT(TorsoTiltDeg(s), 40.0);
          } else if (a.kind == "crouch") {
            EXPECT_EQ(p.activity, "crouching");
            EXPECT_LT(MidHip(s).z(), 0.7);
          } else {
            EXPECT_EQ(p.activity, "standing");
          }
        }
      }
    }
  }
  EXPECT_GT(labels["walking"], 0);
  EXPECT_EQ(labels[""], 0);
  for (const char* kind : {"sit", "bend", "crouch"}) EXPECT_GT(held[kind], 0) << kind;
  EXPECT_GT(held["stand"] + held["gesture"], 0);
}

TEST(SimActivityTest, DeterministicAndOnTheirOwnStreams) {
  const SimOptions o = ActivityOptions(7, 3, "mixed", 2);
  auto a = Simulator::Create(o);
  auto b = Simulator::Create(o);
  ASSERT_TRUE(a.ok() && b.ok()) << a.status().ToString();
  EXPECT_EQ((*a)->SceneJson(), (*b)->SceneJson());
  SimFrame fa, fb;
  ASSERT_TRUE((*a)->Render(61, &fa).ok());
  ASSERT_TRUE((*b)->Render(30, &fb).ok());  // order does not matter
  ASSERT_TRUE((*b)->Render(61, &fb).ok());
  EXPECT_EQ(fa.color, fb.color);
  EXPECT_EQ(fa.instances, fb.instances);
  for (size_t k = 0; k < fa.people.size(); ++k) {
    EXPECT_EQ(fa.people[k].smpl24, fb.people[k].smpl24);
    EXPECT_EQ(fa.people[k].activity, fb.people[k].activity);
  }
  // The people look as they do walking only: the activities draw from their own streams.
  SimOptions walking = o;
  walking.activities = "walk";
  walking.near_camera_stops = 0;
  auto w = Simulator::Create(walking);
  ASSERT_TRUE(w.ok());
  const auto sa = (*a)->SceneJson(), sw = (*w)->SceneJson();
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(sa["people"][k]["appearance"], sw["people"][k]["appearance"]);
    EXPECT_EQ(sa["people"][k]["shape"], sw["people"][k]["shape"]);
  }
  EXPECT_EQ(sa["furniture"].size(), sw["furniture"].size());
}

TEST(SimActivityTest, NearCameraStopsShowPeopleCutByTheImageBorder) {
  // Frames with a person close (over 8 % of the image) and cut by its border (a keypoint in
  // front of the camera but outside the image).
  auto cut_frames = [](const SimOptions& o, int* stops) {
    auto sim = Simulator::Create(o);
    EXPECT_TRUE(sim.ok()) << sim.status().ToString();
    if (!sim.ok()) return 0;
    *stops = 0;
    for (const auto& person : PlannedActions((*sim)->SceneJson())) {
      for (const Planned& a : person) *stops += a.near_camera;
    }
    const PinholeCamera& camera = (*sim)->camera();
    int cut = 0;
    for (int i = 0; i < (*sim)->frame_count(); ++i) {
      SimFrame f;
      EXPECT_TRUE((*sim)->Render(i, &f).ok());
      const Rigid3d camera_from_world = f.world_from_camera.Inverse();
      for (const PersonTruth& p : f.people) {
        if (p.mask_pixels < 0.08 * camera.width * camera.height) continue;
        bool outside = false;
        for (int j = 0; j < kCoco17Count; ++j) {
          const Eigen::Vector2d& px = p.coco17_px[j];
          outside =
              outside ||
              ((camera_from_world * p.coco17[j]).z() > 0.05 &&
               (px.x() < 0 || px.y() < 0 || px.x() >= camera.width || px.y() >= camera.height));
        }
        cut += outside;
      }
    }
    return cut;
  };
  int with_stops = 0, without = 0;
  for (int seed : {4, 7}) {
    SimOptions o = ActivityOptions(seed, 2, "walk", 3);
    o.trajectory = "handheld";
    o.frames = 60;
    int stops = 0, none = 0;
    const int cut = cut_frames(o, &stops);
    EXPECT_GE(stops, 2) << seed;
    EXPECT_GE(cut, 8) << seed;
    with_stops += cut;
    o.near_camera_stops = 0;
    without += cut_frames(o, &none);
    EXPECT_EQ(none, 0);
  }
  EXPECT_GT(with_stops, without + 10);
}

}  // namespace
}  // namespace hybridmap::sim
