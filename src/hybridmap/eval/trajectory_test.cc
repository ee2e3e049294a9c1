#include "hybridmap/eval/trajectory.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <random>

namespace hybridmap {
namespace {

namespace fs = std::filesystem;
const fs::path kData = fs::path(HYBRIDMAP_SOURCE_DIR) / "data" / "tum-trajectories";

// A helix with the camera looking along its tangent, 10 Hz.
Trajectory Helix(int n) {
  Trajectory t;
  for (int i = 0; i < n; ++i) {
    const double a = 0.05 * i;
    const Eigen::Vector3d p(2.0 * std::cos(a), 2.0 * std::sin(a), 0.02 * i);
    const Eigen::Quaterniond q(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.3 * std::sin(a), Eigen::Vector3d::UnitX()));
    t.push_back({10.0 + 0.1 * i, Rigid3d(q, p)});
  }
  return t;
}

// `t` moved by the similarity (scale s, rotation r, translation d): world' = s r world + d.
Trajectory Transformed(const Trajectory& t, double s, const Eigen::Quaterniond& r,
                       const Eigen::Vector3d& d) {
  Trajectory out;
  for (const TimedPose& p : t) {
    out.push_back({p.t, Rigid3d(r * p.pose.rotation(), s * (r * p.pose.translation()) + d)});
  }
  return out;
}

TEST(TrajectoryEval, AnEstimateOfArbitraryScaleAlignsExactlyUnderSim3) {
  const Trajectory reference = Helix(200);
  const Eigen::Quaterniond r(Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, 2, 3).normalized()));
  const Trajectory estimate = Transformed(reference, 0.37, r, Eigen::Vector3d(5, -1, 2));
  StatusOr<TrajectoryEval> e = EvaluateTrajectory(estimate, reference);
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  EXPECT_EQ(e->matched, 200u);
  EXPECT_DOUBLE_EQ(e->tracked_fraction, 1.0);
  EXPECT_NEAR(e->longest_gap_s, 0.1, 1e-9);
  EXPECT_LT(e->ate_sim3_m.rmse, 1e-9);
  EXPECT_NEAR(e->scale, 1 / 0.37, 1e-9);
  EXPECT_NEAR(e->scale_error, 0.37 - 1.0, 1e-9);
  EXPECT_GT(e->ate_se3_m.rmse, 0.5) << "without the scale the shapes do not match";
  EXPECT_LT(e->rpe_translation_per_m.max, 1e-9);
  EXPECT_LT(e->rpe_rotation_deg_per_m.max, 1e-6);
  EXPECT_GT(e->rpe_translation_per_m.count, 100u);
  EXPECT_NEAR(e->path_length_m, 199 * std::hypot(2.0 * 2 * std::sin(0.025), 0.02), 1e-6);
}

TEST(TrajectoryEval, TheUpErrorIsTheTiltOfTheEstimatesWorld) {
  const Trajectory reference = Helix(100);
  // A yaw and a shift leave the up axis; a tilt of 3 degrees about x is the up error everywhere.
  const Eigen::Quaterniond yaw(Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitZ()));
  StatusOr<TrajectoryEval> e =
      EvaluateTrajectory(Transformed(reference, 1.0, yaw, Eigen::Vector3d(1, 2, 0)), reference);
  ASSERT_TRUE(e.ok());
  EXPECT_LT(e->up_error_deg.max, 1e-6);
  const Eigen::Quaterniond tilt(Eigen::AngleAxisd(3.0 * M_PI / 180, Eigen::Vector3d::UnitX()));
  e = EvaluateTrajectory(Transformed(reference, 1.0, tilt, Eigen::Vector3d::Zero()), reference);
  ASSERT_TRUE(e.ok());
  EXPECT_NEAR(e->up_error_deg.median, 3.0, 1e-6);
  EXPECT_NEAR(e->up_error_deg.max, 3.0, 1e-6);
}

TEST(TrajectoryEval, ErrorsOfAMetricEstimateAreItsNoise) {
  const Trajectory reference = Helix(400);
  Trajectory estimate = reference;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.01);
  for (TimedPose& p : estimate) {
    p.t += 0.004;  // another clock tick, within the association window
    p.pose = Rigid3d(p.pose.rotation(),
                     p.pose.translation() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  StatusOr<TrajectoryEval> e = EvaluateTrajectory(estimate, reference);
  ASSERT_TRUE(e.ok());
  EXPECT_NEAR(e->ate_se3_m.rmse, 0.01 * std::sqrt(3.0), 0.002);
  EXPECT_NEAR(e->scale, 1.0, 0.01);
  // Every second pose missing is still tracked; 3 s without a pose are a loss.
  Trajectory half, lost;
  for (size_t i = 0; i < estimate.size(); i += 2) half.push_back(estimate[i]);
  EXPECT_DOUBLE_EQ(EvaluateTrajectory(half, reference)->tracked_fraction, 1.0);
  for (size_t i = 0; i < estimate.size(); ++i) {
    if (i < 100 || i >= 130) lost.push_back(estimate[i]);
  }
  StatusOr<TrajectoryEval> l = EvaluateTrajectory(lost, reference);
  ASSERT_TRUE(l.ok());
  EXPECT_NEAR(l->longest_gap_s, 3.1, 1e-6);
  EXPECT_NEAR(l->tracked_fraction, 1.0 - 3.1 / 39.9, 1e-3);
}

// Horn's closed-form absolute orientation (unit quaternions, JOSA A 1987), with the scale that
// minimises the same error as Umeyama's: an independent check of the alignment.
Similarity3 Horn(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to) {
  Eigen::Vector3d ma = Eigen::Vector3d::Zero(), mb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < from.size(); ++i) {
    ma += from[i];
    mb += to[i];
  }
  ma /= from.size();
  mb /= to.size();
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < from.size(); ++i) m += (from[i] - ma) * (to[i] - mb).transpose();
  const double sxx = m(0, 0), sxy = m(0, 1), sxz = m(0, 2), syx = m(1, 0), syy = m(1, 1),
               syz = m(1, 2), szx = m(2, 0), szy = m(2, 1), szz = m(2, 2);
  Eigen::Matrix4d n;
  n << sxx + syy + szz, syz - szy, szx - sxz, sxy - syx,  //
      syz - szy, sxx - syy - szz, sxy + syx, szx + sxz,   //
      szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy,  //
      sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> solver(n);
  const Eigen::Vector4d v = solver.eigenvectors().col(3);  // the largest eigenvalue's
  Similarity3 s;
  s.rotation = Eigen::Quaterniond(v(0), v(1), v(2), v(3)).normalized().toRotationMatrix();
  double num = 0, den = 0;
  for (size_t i = 0; i < from.size(); ++i) {
    num += (to[i] - mb).dot(s.rotation * (from[i] - ma));
    den += (from[i] - ma).squaredNorm();
  }
  s.scale = num / den;
  s.translation = mb - s.scale * s.rotation * ma;
  return s;
}

TEST(TrajectoryEval, MonocularOrbSlamOnTumFr1XyzAgreesWithHornsMethod) {
  StatusOr<Trajectory> reference = ReadTumTrajectory(kData / "freiburg1_xyz-groundtruth.txt");
  StatusOr<Trajectory> estimate = ReadTumTrajectory(kData / "freiburg1_xyz-ORB_kf_mono.txt");
  ASSERT_TRUE(reference.ok() && estimate.ok());
  StatusOr<TrajectoryEval> e = EvaluateTrajectory(*estimate, *reference);
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  EXPECT_EQ(e->matched, estimate->size()) << "every keyframe has a ground-truth pose within 20 ms";
  std::vector<Eigen::Vector3d> from, to;
  for (const auto& [est, ref] : e->pairs) {
    EXPECT_LE(std::abs(est.t - ref.t), 0.02);
    from.push_back(est.pose.translation());
    to.push_back(ref.pose.translation());
  }
  const Similarity3 horn = Horn(from, to);
  double sum2 = 0;
  for (size_t i = 0; i < from.size(); ++i) sum2 += (horn.Apply(from[i]) - to[i]).squaredNorm();
  EXPECT_NEAR(e->ate_sim3_m.rmse, std::sqrt(sum2 / from.size()), 1e-9);
  EXPECT_NEAR(e->scale, horn.scale, 1e-9);
  EXPECT_LT((e->sim3.rotation - horn.rotation).norm(), 1e-9);
  // What a working monocular SLAM gives on this sequence: centimetres, at its own scale.
  EXPECT_LT(e->ate_sim3_m.rmse, 0.03);
  EXPECT_GT(std::abs(e->scale_error), 0.05) << "ORB-SLAM's monocular scale is arbitrary";
}

TEST(TrajectoryEval, AMetricRgbdEstimateHasAScaleNearOne) {
  StatusOr<Trajectory> reference = ReadTumTrajectory(kData / "freiburg1_xyz-groundtruth.txt");
  StatusOr<Trajectory> estimate = ReadTumTrajectory(kData / "freiburg1_xyz-rgbdslam.txt");
  ASSERT_TRUE(reference.ok() && estimate.ok());
  StatusOr<TrajectoryEval> e = EvaluateTrajectory(*estimate, *reference);
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  EXPECT_GT(e->matched, 700u);
  EXPECT_NEAR(e->scale, 1.0, 0.1);
  EXPECT_LT(e->ate_se3_m.rmse, 0.1);
  EXPECT_LE(e->ate_sim3_m.rmse, e->ate_se3_m.rmse) << "Sim(3) has one freedom more";
}

TEST(TrajectoryEval, BadInputIsAClearError) {
  const Trajectory reference = Helix(50);
  Trajectory shifted = reference;
  for (TimedPose& p : shifted) p.t += 1000;  // another clock
  const Status s = EvaluateTrajectory(shifted, reference).status();
  EXPECT_NE(s.message().find("same clock"), std::string::npos) << s.ToString();
  Trajectory line;
  for (int i = 0; i < 10; ++i)
    line.push_back({0.1 * i, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(i, 0, 0))});
  EXPECT_NE(EvaluateTrajectory(line, line).status().message().find("degenerate"),
            std::string::npos);
  TrajectoryEvalOptions bad;
  bad.rpe_delta_m = 0;
  EXPECT_NE(EvaluateTrajectory(reference, reference, bad).status().message().find("rpe_delta_m"),
            std::string::npos);
}

TEST(TrajectoryEval, ThePlotShowsBothTrajectories) {
  const Trajectory reference = Helix(120);
  const Trajectory estimate =
      Transformed(reference, 2.0, Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 1, 0));
  StatusOr<TrajectoryEval> e = EvaluateTrajectory(estimate, reference);
  ASSERT_TRUE(e.ok());
  const fs::path path =
      fs::temp_directory_path() / ("trajectory_plot_" + std::to_string(getpid()) + ".png");
  // Aligned without the scale, so that the two lines lie apart.
  ASSERT_TRUE(WriteTrajectoryPlot(*e, e->se3, path).ok());
  const cv::Mat image = cv::imread(path.string());
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.cols, 1200);
  int red = 0, black = 0;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b c = image.at<cv::Vec3b>(y, x);
      red += c[2] > 180 && c[1] < 90 && c[0] < 90;
      black += c[0] < 30 && c[1] < 30 && c[2] < 30;
    }
  }
  EXPECT_GT(red, 500) << "the aligned estimate";
  EXPECT_GT(black, 500) << "the reference";
  fs::remove(path);
}

}  // namespace
}  // namespace hybridmap
