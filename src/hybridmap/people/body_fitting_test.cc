// Body fitting (the paper's three steps) on bodies posed with known rotations: the fit recovers
// the joints from SMPL-24 keypoints (exactly: every SMPL joint with a child has a frame) and
// approximately from COCO-17 ones; retargeting, the shoulder chain, independence between people
// and calls, the SMPL .npz kind, and the body-silhouette masker on a posed body.
#include "hybridmap/people/body_fitting.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "hybridmap/core/rasterizer.h"
#include "hybridmap/core/thread_pool.h"
#include "hybridmap/people/body_silhouette_masker.h"

namespace hybridmap::people {
namespace {

const BodyFitter& Mpfb2() {
  static const BodyFitter fitter = [] {
    auto f = BodyFitter::Create(BodyFittingOptions());
    HM_CHECK(f.ok()) << f.status().ToString();
    return *f;
  }();
  return fitter;
}

Eigen::Quaterniond Rotation(std::mt19937_64& rng, double max_deg) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> a(-max_deg, max_deg);
  const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  return Eigen::Quaterniond(Eigen::AngleAxisd(a(rng) * M_PI / 180.0, axis));
}

// World from model: the body standing upright (model +y -> world +z) facing `yaw`.
Eigen::Quaterniond Upright(double yaw) {
  Eigen::Matrix3d obj_to_world;
  obj_to_world << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                            obj_to_world);
}

// A random plausible pose: every SMPL-mapped joint rotated about a random axis (hips, knees,
// shoulders, elbows up to 40 degrees; ankles, feet, wrists, hands up to 20; the spine, neck,
// head and collars up to 8), the others (MPFB2's hip and neck helper bones,
// fingers) at the identity.
BodyPose RandomPose(const BodyFitter& fitter, std::mt19937_64& rng, double scale = 1.0) {
  const BodyModel& m = fitter.model();
  BodyPose pose = fitter.RestPose();
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  pose.local_rotations[0] = Upright(M_PI * u(rng)) * Rotation(rng, 10 * scale);
  pose.root_world = Eigen::Vector3d(2.0 + u(rng), 3.0 + u(rng), 0.95);
  pose.shape = 0.6 * u(rng);
  pose.torso_stretch_m = 0.06 * u(rng);  // MPFB2 only (ignored for SMPL)
  for (int k = 1; k < BodyModel::kSmpl24Joints; ++k) {
    const BodyModel::JointRef& r = m.smpl24[static_cast<size_t>(k)];
    if (r.tail) continue;
    const bool limb = k == 1 || k == 2 || k == 4 || k == 5 || (k >= 16 && k <= 19);
    const bool extremity = k == 7 || k == 8 || k == 10 || k == 11 || (k >= 20 && k <= 23);
    pose.local_rotations[static_cast<size_t>(r.joint)] = Rotation(rng, (limb        ? 40
                                                                        : extremity ? 20
                                                                                    : 8) *
                                                                           scale);
  }
  return pose;
}

struct Errors {
  double mean_m = 0, max_m = 0;
};
Errors JointErrors(const FittedBody& a, const FittedBody& b) {
  Errors e;
  for (size_t k = 0; k < a.smpl24_world.size(); ++k) {
    const double d = (a.smpl24_world[k] - b.smpl24_world[k]).norm();
    e.mean_m += d / static_cast<double>(a.smpl24_world.size());
    e.max_m = std::max(e.max_m, d);
  }
  return e;
}
double MeanVertexError(const FittedBody& a, const FittedBody& b) {
  double s = 0;
  for (size_t i = 0; i < a.vertices_world.size(); ++i)
    s += (a.vertices_world[i] - b.vertices_world[i]).norm();
  return s / static_cast<double>(a.vertices_world.size());
}

TEST(BodyFittingTest, RecoversKnownPosesFromSmpl24Keypoints) {
  const BodyFitter& fitter = Mpfb2();
  std::mt19937_64 rng(11);
  double worst_mean = 0, worst_max = 0, worst_vertex = 0, worst_shape = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const FittedBody truth = fitter.Pose(RandomPose(fitter, rng));
    auto keypoints = fitter.Keypoints(truth, KeypointSetId::kSmpl24);
    ASSERT_TRUE(keypoints.ok());
    auto fit = fitter.Fit(*keypoints);
    ASSERT_TRUE(fit.ok()) << fit.status().ToString();
    const Errors e = JointErrors(*fit, truth);
    worst_mean = std::max(worst_mean, e.mean_m);
    worst_max = std::max(worst_max, e.max_m);
    worst_vertex = std::max(worst_vertex, MeanVertexError(*fit, truth));
    worst_shape = std::max({worst_shape, std::abs(fit->pose.shape - truth.pose.shape),
                            std::abs(fit->pose.torso_stretch_m - truth.pose.torso_stretch_m)});
  }
  std::printf(
      "SMPL-24 keypoints of 20 random poses: worst mean joint error %.2f mm, worst joint "
      "%.2f mm, worst mean vertex error %.2f mm, worst shape error %.4f\n",
      1e3 * worst_mean, 1e3 * worst_max, 1e3 * worst_vertex, worst_shape);
  EXPECT_LT(worst_mean, 0.002);
  EXPECT_LT(worst_max, 0.005);
  EXPECT_LT(worst_shape, 0.02);
  // The twist about the bones is not in the keypoints (upper arms, thighs): the skin may turn.
  EXPECT_LT(worst_vertex, 0.03);
}

TEST(BodyFittingTest, RecoversKnownPosesFromCoco17Keypoints) {
  const BodyFitter& fitter = Mpfb2();
  std::mt19937_64 rng(12);
  double mean = 0, worst = 0, limbs = 0;
  const int trials = 20;
  for (int trial = 0; trial < trials; ++trial) {
    const FittedBody truth = fitter.Pose(RandomPose(fitter, rng));
    auto keypoints = fitter.Keypoints(truth, KeypointSetId::kCoco17);
    ASSERT_TRUE(keypoints.ok());
    auto fit = fitter.Fit(*keypoints);
    ASSERT_TRUE(fit.ok()) << fit.status().ToString();
    const Errors e = JointErrors(*fit, truth);
    mean += e.mean_m / trials;
    worst = std::max(worst, e.mean_m);
    // The joints COCO observes (shoulders .. wrists, hips .. ankles).
    double l = 0;
    for (int k : {1, 2, 4, 5, 7, 8, 16, 17, 18, 19, 20, 21})
      l += (fit->smpl24_world[static_cast<size_t>(k)] - truth.smpl24_world[static_cast<size_t>(k)])
               .norm() /
           12.0;
    limbs += l / trials;
  }
  std::printf(
      "COCO-17 keypoints of %d random poses: mean joint error %.1f mm (worst pose %.1f), "
      "observed joints %.1f mm\n",
      trials, 1e3 * mean, 1e3 * worst, 1e3 * limbs);
  // COCO-17 has no keypoints for the spine, neck and head, collars, ankles and wrists: those
  // joints keep their rest pose relative to their parents, so the feet (about 15 cm from the
  // ankle, turned by up to 20 degrees) miss by about 5 cm and the head by 1-2 cm, and the
  // shoulders move with the unobserved spine; measured 9.6 mm mean, 5.8 mm on the observed
  // joints.
  EXPECT_LT(mean, 0.02);
  EXPECT_LT(limbs, 0.012);
}

// A pose whose upper body is twisted 30 degrees about the spine and the head bowed 40,
// arms raised forward.
BodyPose TwistedTorso(const BodyFitter& fitter) {
  const BodyModel& m = fitter.model();
  BodyPose pose = fitter.RestPose();
  pose.local_rotations[0] = Upright(0.3);
  pose.root_world = Eigen::Vector3d(1, 1, 0.95);
  auto set = [&](int smpl, const Eigen::Quaterniond& q) {
    pose.local_rotations[static_cast<size_t>(m.smpl24[static_cast<size_t>(smpl)].joint)] = q;
  };
  set(3, Eigen::Quaterniond(Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d::UnitY())));
  set(12, Eigen::Quaterniond(Eigen::AngleAxisd(40 * M_PI / 180, Eigen::Vector3d::UnitX())));
  set(16, Eigen::Quaterniond(Eigen::AngleAxisd(-60 * M_PI / 180, Eigen::Vector3d::UnitX())));
  set(17, Eigen::Quaterniond(Eigen::AngleAxisd(-45 * M_PI / 180, Eigen::Vector3d::UnitX())));
  set(18, Eigen::Quaterniond(Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d::UnitY())));
  return pose;
}

double ArmError(const FittedBody& a, const FittedBody& b) {
  double e = 0;
  for (int k : {18, 19, 20, 21})
    e += (a.smpl24_world[static_cast<size_t>(k)] - b.smpl24_world[static_cast<size_t>(k)]).norm() /
         4;
  return e;
}

TEST(BodyFittingTest, ShouldersFollowTheBodysChainNotTheNeckFrame) {
  const BodyFitter& fitter = Mpfb2();
  const FittedBody truth = fitter.Pose(TwistedTorso(fitter));
  BodyFittingOptions original;
  original.original_shoulder_chain = true;
  auto original_fitter = BodyFitter::Create(fitter.shared_model(), original);
  ASSERT_TRUE(original_fitter.ok());
  for (KeypointSetId set : {KeypointSetId::kCoco17, KeypointSetId::kSmpl24}) {
    auto keypoints = fitter.Keypoints(truth, set);
    ASSERT_TRUE(keypoints.ok());
    auto ours = fitter.Fit(*keypoints);
    auto theirs = original_fitter->Fit(*keypoints);
    ASSERT_TRUE(ours.ok() && theirs.ok());
    const double e_ours = ArmError(*ours, truth), e_theirs = ArmError(*theirs, truth);
    std::printf(
        "%s, torso twisted 30 degrees: elbows and wrists miss by %.1f mm (the original's "
        "shoulder chain: %.1f mm)\n",
        std::string(GetKeypointSet(set).name).c_str(), 1e3 * e_ours, 1e3 * e_theirs);
    EXPECT_LT(e_ours, set == KeypointSetId::kSmpl24 ? 0.001 : 0.03);
    EXPECT_GT(e_theirs, 0.05);
  }
}

TEST(BodyFittingTest, RetargetingLeavesJointsWithoutKeypointsAtTheIdentity) {
  const BodyFitter& fitter = Mpfb2();
  const BodyModel& m = fitter.model();
  std::mt19937_64 rng(3);
  const FittedBody truth = fitter.Pose(RandomPose(fitter, rng));
  auto angle = [](const Eigen::Quaterniond& q) {
    return q.angularDistance(Eigen::Quaterniond::Identity());
  };
  // COCO-17: the spine above spine1, neck, head, collars, wrists, ankles and the fingers have
  // no keypoints.
  auto coco = fitter.Keypoints(truth, KeypointSetId::kCoco17);
  ASSERT_TRUE(coco.ok());
  auto fit = fitter.Fit(*coco);
  ASSERT_TRUE(fit.ok());
  for (const char* bone :
       {"Spine", "Spine1", "Neck", "Neck1", "Head", "LeftShoulder", "RightShoulder", "LeftHand",
        "RightHand", "LeftFoot", "RightFoot", "LeftToeBase", "RThumb"}) {
    const int j = m.JointIndex(bone);
    ASSERT_GE(j, 0) << bone;
    EXPECT_LT(angle(fit->pose.local_rotations[static_cast<size_t>(j)]), 1e-9) << bone;
  }
  // Driven: the pelvis' children take the hips (MPFB2's hip bones), and the limbs.
  for (const char* bone :
       {"LowerBack", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftArm", "RightForeArm"}) {
    EXPECT_GT(angle(fit->pose.local_rotations[static_cast<size_t>(m.JointIndex(bone))]), 1e-3)
        << bone;
  }
  // BlazePose-33 holds COCO-17: the same fit.
  auto blaze = fitter.Keypoints(truth, KeypointSetId::kBlazePose33);
  ASSERT_TRUE(blaze.ok());
  auto fit_blaze = fitter.Fit(*blaze);
  ASSERT_TRUE(fit_blaze.ok());
  EXPECT_LT(JointErrors(*fit_blaze, *fit).max_m, 1e-9);
  // LCR-Net 15 by name (no hip lift: its hips are the joints).
  const KeypointSet& lcr = GetKeypointSet(KeypointSetId::kLcrNet15);
  Skeleton l;
  l.keypoint_set = KeypointSetId::kLcrNet15;
  const auto& j = truth.smpl24_world;
  const std::pair<const char*, Eigen::Vector3d> named[] = {{"RAnkle", j[8]},
                                                           {"LAnkle", j[7]},
                                                           {"RKnee", j[5]},
                                                           {"LKnee", j[4]},
                                                           {"RHip", j[2]},
                                                           {"LHip", j[1]},
                                                           {"RWrist", j[21]},
                                                           {"LWrist", j[20]},
                                                           {"RElbow", j[19]},
                                                           {"LElbow", j[18]},
                                                           {"RShoulder", j[17]},
                                                           {"LShoulder", j[16]},
                                                           {"Nose", j[15]},
                                                           {"Neck", 0.5 * (j[16] + j[17])},
                                                           {"MidHip", 0.5 * (j[1] + j[2])}};
  l.points_world.assign(static_cast<size_t>(lcr.size()), Eigen::Vector3d::Zero());
  for (const auto& [name, point] : named)
    l.points_world[static_cast<size_t>(lcr.Find(name))] = point;
  auto fit_lcr = fitter.Fit(l);
  ASSERT_TRUE(fit_lcr.ok()) << fit_lcr.status().ToString();
  EXPECT_LT(JointErrors(*fit_lcr, truth).mean_m, 0.03);
  // SMPL-24 without the left wrist: no forearm frame, so the forearm keeps the elbow's rotation
  // (identity local) while the upper arm still points at the elbow.
  auto smpl = fitter.Keypoints(truth, KeypointSetId::kSmpl24);
  ASSERT_TRUE(smpl.ok());
  smpl->scores[20] = 0.0f;
  BodyFittingOptions options;
  options.min_score = 0.5;
  auto strict = BodyFitter::Create(fitter.shared_model(), options);
  ASSERT_TRUE(strict.ok());
  auto partial = strict->Fit(*smpl);
  ASSERT_TRUE(partial.ok());
  EXPECT_LT(angle(partial->pose.local_rotations[static_cast<size_t>(m.JointIndex("LeftForeArm"))]),
            1e-9);
  EXPECT_LT((partial->smpl24_world[18] - truth.smpl24_world[18]).norm(), 1e-4);
  EXPECT_LT((partial->smpl24_world[19] - truth.smpl24_world[19]).norm(), 1e-4);
}

TEST(BodyFittingTest, PeopleAndCallsAreIndependent) {
  const BodyFitter& fitter = Mpfb2();
  std::mt19937_64 rng(5);
  std::vector<Skeleton> people;
  for (int i = 0; i < 6; ++i) {
    auto k = fitter.Keypoints(fitter.Pose(RandomPose(fitter, rng)),
                              i % 2 ? KeypointSetId::kCoco17 : KeypointSetId::kSmpl24);
    ASSERT_TRUE(k.ok());
    people.push_back(*k);
  }
  // A person with a missing elbow after one with all keypoints: the original's shared pose
  // state would hand it the previous person's rotation.
  people[3].scores[coco17::kLeftElbow] = 0.0f;
  people[3].points_world[coco17::kLeftElbow] = Eigen::Vector3d::Constant(NAN);
  std::vector<std::vector<Eigen::Vector3f>> alone;
  for (const Skeleton& s : people) {
    auto body = fitter.Fit(s);
    ASSERT_TRUE(body.ok()) << body.status().ToString();
    alone.push_back(body->vertices_world);
  }
  std::vector<Skeleton> reversed(people.rbegin(), people.rend());
  auto together = PosedBodyMeshes(fitter, people);
  auto backwards = PosedBodyMeshes(fitter, reversed);
  ASSERT_TRUE(together.ok() && backwards.ok());
  ASSERT_EQ(together->size(), people.size());
  for (size_t i = 0; i < people.size(); ++i) {
    EXPECT_EQ((*together)[i].vertices, alone[i]) << i;
    EXPECT_EQ((*backwards)[people.size() - 1 - i].vertices, alone[i]) << i;
    EXPECT_EQ((*together)[i].triangles.size(), fitter.model().triangles.size());
  }
  // Concurrent fits by one fitter give the same bodies.
  ThreadPool pool(2);
  std::vector<std::vector<Eigen::Vector3f>> parallel(24);
  pool.ParallelFor(24, [&](int begin, int end) {
    for (int i = begin; i < end; ++i) {
      auto body = fitter.Fit(people[static_cast<size_t>(i) % people.size()]);
      if (body.ok()) parallel[static_cast<size_t>(i)] = body->vertices_world;
    }
  });
  for (size_t i = 0; i < parallel.size(); ++i) EXPECT_EQ(parallel[i], alone[i % people.size()]);
}

TEST(BodyFittingTest, FitsAnSmplModelAndItsTorsoLength) {
  auto model = LoadSmplNpz(std::string(HYBRIDMAP_SOURCE_DIR) +
                           "/tests/fixtures/smpl/tiny_smpl_compressed.npz");
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  auto fitter = BodyFitter::Create(std::make_shared<const BodyModel>(std::move(*model)),
                                   BodyFittingOptions());
  ASSERT_TRUE(fitter.ok()) << fitter.status().ToString();
  std::mt19937_64 rng(8);
  double worst_joint = 0, worst_beta = 0, worst_coco = 0;
  for (int trial = 0; trial < 5; ++trial) {
    BodyPose pose = RandomPose(*fitter, rng);
    pose.shape = 3.0 * (trial - 2);  // beta_2: the fixture's torso grows 1 cm per unit
    const FittedBody truth = fitter->Pose(pose);
    auto keypoints = fitter->Keypoints(truth, KeypointSetId::kSmpl24);
    ASSERT_TRUE(keypoints.ok());
    auto fit = fitter->Fit(*keypoints);
    ASSERT_TRUE(fit.ok()) << fit.status().ToString();
    // kappa = 100 is the fixture's vertical torso growth; its spine is slightly tilted (2 %).
    EXPECT_NEAR(fit->pose.shape, pose.shape, 0.03 * std::abs(pose.shape) + 0.01);
    EXPECT_LT(JointErrors(*fit, truth).max_m, 0.003);
    EXPECT_LT(MeanVertexError(*fit, truth), 0.01);
    auto coco = fitter->Keypoints(truth, KeypointSetId::kCoco17);
    ASSERT_TRUE(coco.ok());
    auto fit_coco = fitter->Fit(*coco);
    ASSERT_TRUE(fit_coco.ok());
    EXPECT_LT(JointErrors(*fit_coco, truth).mean_m, 0.03);
    worst_joint = std::max(worst_joint, JointErrors(*fit, truth).max_m);
    worst_beta = std::max(worst_beta, std::abs(fit->pose.shape - pose.shape));
    worst_coco = std::max(worst_coco, JointErrors(*fit_coco, truth).mean_m);
  }
  std::printf(
      "SMPL fixture, beta_2 in [-6, 6]: SMPL-24 worst joint %.2f mm, worst beta_2 error "
      "%.3f; COCO-17 worst mean joint error %.1f mm\n",
      1e3 * worst_joint, worst_beta, 1e3 * worst_coco);
}

TEST(BodyFittingTest, BadInputIsAnError) {
  const BodyFitter& fitter = Mpfb2();
  Skeleton s;
  s.keypoint_set = KeypointSetId::kCoco17;
  s.points_world.assign(16, Eigen::Vector3d::Zero());
  auto short_skeleton = fitter.Fit(s);
  EXPECT_EQ(short_skeleton.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(short_skeleton.status().message().find("16 keypoints"), std::string::npos);
  s.points_world.assign(17, Eigen::Vector3d::Constant(NAN));
  EXPECT_EQ(fitter.Fit(s).status().code(), StatusCode::kFailedPrecondition);
  auto meshes = PosedBodyMeshes(fitter, {s});
  ASSERT_TRUE(meshes.ok());
  EXPECT_TRUE((*meshes)[0].empty());
  BodyFittingOptions options;
  options.smpl_kappa = -1;
  EXPECT_NE(options.Validate().message().find("smpl_kappa"), std::string::npos);
  options = BodyFittingOptions();
  options.body_model = "/nonexistent/model.npz";
  auto missing = BodyFitter::Create(options);
  EXPECT_NE(missing.status().message().find("/nonexistent/model.npz"), std::string::npos);
}

// An independent check of the fit: keypoints made by hand from the model's own rest joints (not
// by the fitter's forward kinematics), the whole body turned and moved and the left forearm
// bent about the elbow by hand; the fitted joints land on them.
TEST(BodyFittingTest, LandsOnHandMadeKeypointsOfTheRestJoints) {
  const BodyFitter& fitter = Mpfb2();
  const BodyModel& m = fitter.model();
  std::vector<Eigen::Vector3d> rest(BodyModel::kSmpl24Joints);
  for (int k = 0; k < BodyModel::kSmpl24Joints; ++k) {
    const BodyModel::JointRef& r = m.smpl24[static_cast<size_t>(k)];
    const BodyJoint& j = m.joints[static_cast<size_t>(r.joint)];
    rest[static_cast<size_t>(k)] = r.tail ? j.tail_rest : j.head_rest;
  }
  // The left forearm (elbow 18 -> wrist 20 -> hand 22) bent 60 degrees about the axis across
  // the arm and the body's up.
  const Eigen::Vector3d elbow = rest[18];
  const Eigen::Vector3d forearm = (rest[20] - elbow).normalized();
  const Eigen::Vector3d up = (rest[12] - rest[0]).normalized();
  const Eigen::AngleAxisd bend(60 * M_PI / 180, forearm.cross(up).normalized());
  for (int k : {20, 22})
    rest[static_cast<size_t>(k)] = elbow + bend * (rest[static_cast<size_t>(k)] - elbow);
  // The whole body turned 90 degrees about its up axis and moved.
  const Eigen::AngleAxisd turn(M_PI / 2, up);
  const Eigen::Vector3d moved(1.5, -0.5, 0.2);
  Skeleton s;
  s.keypoint_set = KeypointSetId::kSmpl24;
  for (const Eigen::Vector3d& p : rest) s.points_world.push_back(turn * p + moved);
  s.scores.assign(s.points_world.size(), 1.0f);
  auto fit = fitter.Fit(s);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  double worst = 0;
  for (size_t k = 0; k < s.points_world.size(); ++k)
    worst = std::max(worst, (fit->smpl24_world[k] - s.points_world[k]).norm());
  std::printf("hand-made keypoints: worst fitted joint %.2f mm away\n", 1e3 * worst);
  // The same bound as for the fitter's own poses (RecoversKnownPosesFromSmpl24Keypoints).
  EXPECT_LT(worst, 0.005);
  EXPECT_NEAR(fit->pose.shape, 0.0, 0.02) << "the rest body's own shape";
}

// The silhouette masker on a body 3 m in front of a camera (camera frame = world frame).
TEST(BodySilhouetteMaskerTest, MasksTheFittedBody) {
  const BodyFitter& fitter = Mpfb2();
  BodyPose pose = fitter.RestPose();
  pose.local_rotations[0] =
      Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()));  // facing us
  pose.root_world = Eigen::Vector3d(0.2, 0.0, 3.0);
  const FittedBody truth = fitter.Pose(pose);
  Frame frame;
  frame.color_camera = {160, 120, 100.0, 100.0, 79.5, 59.5};
  Rasterizer raster(frame.color_camera);
  for (const Eigen::Vector3i& t : fitter.model().triangles)
    raster.DrawTriangle(truth.vertices_world[t[0]], truth.vertices_world[t[1]],
                        truth.vertices_world[t[2]]);
  auto keypoints = fitter.Keypoints(truth, KeypointSetId::kCoco17);
  ASSERT_TRUE(keypoints.ok());
  BodySilhouetteMasker masker(fitter, BodySilhouetteOptions());
  auto mask = masker.MakeMask(frame, {*keypoints});
  ASSERT_TRUE(mask.ok()) << mask.status().ToString();
  size_t both = 0, either = 0, on = 0;
  for (size_t i = 0; i < mask->size(); ++i) {
    const bool a = mask->data()[i] != 0, b = raster.ids().data()[i] >= 0;
    both += a && b;
    either += a || b;
    on += a;
  }
  ASSERT_GT(either, 500u);
  EXPECT_GT(static_cast<double>(both) / static_cast<double>(either), 0.9);
  // Independently of the rasterizer: the mask spans the rows between the pinhole projections of
  // the nose and the ankles (COCO 0, 15, 16), and not much more (the crown is about 0.12 m above
  // the nose, the soles about 0.08 m below the ankles: some 13 % of the 1.5 m span; bound 30 %).
  int top = frame.color_camera.height, bottom = -1;
  for (int y = 0; y < mask->height(); ++y) {
    for (int x = 0; x < mask->width(); ++x) {
      if ((*mask)(x, y) == 0) continue;
      top = std::min(top, y);
      bottom = std::max(bottom, y);
    }
  }
  const auto row = [&](int k) {
    return frame.color_camera.Project(keypoints->points_world[static_cast<size_t>(k)]).y();
  };
  const double nose = row(0), ankles = std::max(row(15), row(16));
  const double span = std::abs(ankles - nose);
  EXPECT_LE(top, std::min(nose, ankles) + 1);
  EXPECT_GE(bottom, std::max(nose, ankles) - 1);
  EXPECT_LE(bottom - top, 1.3 * span + 2) << "nose at row " << nose << ", ankles at " << ankles
                                          << ", mask rows " << top << ".." << bottom;
  // Dilation grows it; an unplaceable skeleton leaves the mask empty; bad input is an error.
  BodySilhouetteOptions dilated;
  dilated.dilation_px = 2;
  auto grown = BodySilhouetteMasker(fitter, dilated).MakeMask(frame, {*keypoints});
  ASSERT_TRUE(grown.ok());
  size_t on_grown = 0;
  for (size_t i = 0; i < grown->size(); ++i) {
    on_grown += grown->data()[i] != 0;
    if (mask->data()[i]) {
      ASSERT_TRUE(grown->data()[i]);
    }
  }
  EXPECT_GT(on_grown, on);
  Skeleton nobody = *keypoints;
  for (auto& p : nobody.points_world) p = Eigen::Vector3d::Constant(NAN);
  auto empty = masker.MakeMask(frame, {nobody});
  ASSERT_TRUE(empty.ok());
  for (size_t i = 0; i < empty->size(); ++i) ASSERT_EQ(empty->data()[i], 0);
  Skeleton broken = *keypoints;
  broken.points_world.pop_back();
  EXPECT_FALSE(masker.MakeMask(frame, {broken}).ok());
  auto factory = MakePeopleMasker("body_silhouettes", BoundingVolumeOptions());
  ASSERT_TRUE(factory.ok()) << factory.status().ToString();
  auto from_factory = (*factory)->MakeMask(frame, {*keypoints});
  ASSERT_TRUE(from_factory.ok());
  EXPECT_EQ(from_factory->size(), mask->size());
  for (size_t i = 0; i < mask->size(); ++i) ASSERT_EQ(from_factory->data()[i], mask->data()[i]);
}

}  // namespace
}  // namespace hybridmap::people
