#include "hybridmap/io/trajectory_io.h"

#include <gtest/gtest.h>

#include "hybridmap/io/io_test_util.h"

namespace hybridmap {
namespace {

using testing::TempDir;
using testing::WriteFile;

TEST(TrajectoryIo, TumRoundTripsAndSortsByTime) {
  TempDir dir;
  Trajectory t;
  for (int i = 2; i >= 0; --i) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d(0, 0.6, 0.8)));
    t.push_back({100.0 + 0.5 * i, Rigid3d(q, Eigen::Vector3d(i, -2.0 * i, 0.25))});
  }
  ASSERT_TRUE(WriteTumTrajectory(dir / "t.txt", t).ok());
  StatusOr<Trajectory> back = ReadTrajectoryFile(dir / "t.txt");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const TimedPose& p = (*back)[i];
    EXPECT_DOUBLE_EQ(p.t, 100.0 + 0.5 * i);
    EXPECT_NEAR((p.pose.translation() - t[2 - i].pose.translation()).norm(), 0, 1e-8);
    EXPECT_NEAR(p.pose.rotation().angularDistance(t[2 - i].pose.rotation()), 0, 1e-7);
  }
}

TEST(TrajectoryIo, EurocGroundTruthIsReadInSecondsWithItsQuaternionOrder) {
  TempDir dir;
  WriteFile(
      dir / "data.csv",
      "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
      "q_RS_z [], v_x, v_y, v_z\n"
      "1403636580838555648,4.688319,-1.786938,0.783338,0.534108,-0.153029,-0.827383,"
      "-0.082152,-0.027876,0.033207,0.800006\n");
  StatusOr<Trajectory> t = ReadTrajectoryFile(dir / "data.csv");
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  ASSERT_EQ(t->size(), 1u);
  EXPECT_NEAR((*t)[0].t, 1403636580.838555648, 1e-6);
  EXPECT_NEAR((*t)[0].pose.rotation().w(), 0.534108, 1e-5);
  EXPECT_NEAR((*t)[0].pose.translation().x(), 4.688319, 1e-9);
}

TEST(TrajectoryIo, ErrorsNameTheFileAndTheLine) {
  TempDir dir;
  WriteFile(dir / "bad.txt", "# header\n1.0 0 0 0 0 0 0 1\n2.0 0 0 zero 0 0 0 1\n");
  HM_EXPECT_ERROR_CONTAINS(ReadTumTrajectory(dir / "bad.txt").status(), "bad.txt:3");
  WriteFile(dir / "norm.txt", "1.0 0 0 0 0 0 0 2\n");
  HM_EXPECT_ERROR_CONTAINS(ReadTumTrajectory(dir / "norm.txt").status(), "quaternion norm 2");
  WriteFile(dir / "empty.txt", "# nothing\n");
  HM_EXPECT_ERROR_CONTAINS(ReadTumTrajectory(dir / "empty.txt").status(), "no poses");
  HM_EXPECT_ERROR_CONTAINS(ReadTumTrajectory(dir / "missing.txt").status(), "missing.txt");
}

TEST(TrajectoryIo, InterpolatesInsideTheTimeRangeOnly) {
  const Trajectory t = {
      {0.0, Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, 0))},
      {1.0, Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ())),
                    Eigen::Vector3d(2, 0, 0))}};
  Rigid3d p;
  ASSERT_TRUE(InterpolatePose(t, 0.25, &p));
  EXPECT_NEAR((p.translation() - Eigen::Vector3d(0.5, 0, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR(p.rotation().angularDistance(Eigen::Quaterniond::Identity()), 0.25, 1e-9);
  EXPECT_FALSE(InterpolatePose(t, 1.5, &p));
  EXPECT_FALSE(InterpolatePose(t, -0.1, &p));
}

}  // namespace
}  // namespace hybridmap
