// End to end: `hybridmap track` on real frames writes a posed sequence that `run` maps, and
// `run --poses track` does both at once; without altitude neither passes unscaled poses off as
// metric; bad input is a clear error.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "app_test_util.h"
#include "hybridmap/io/sequence.h"
#include "hybridmap/io/trajectory_io.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

using testing::Result;
using testing::RunHybridmap;

fs::path TempDir(const std::string& name) {
  return testing::TempDir("hybridmap_track_app_test", name);
}

const std::string kRun = std::string(HYBRIDMAP_SOURCE_DIR) + "/data/hololens-000-run";

TEST(TrackAppTest, TracksRealFramesIntoASequenceThatRunMaps) {
  const fs::path out = TempDir("track");
  // No altitude here: the reference aligns it (the evaluation's way), and says so.
  const Result r = RunHybridmap("track -q --input " + kRun + " --output " + out.string() +
                                " --align-to " + kRun);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("tracked 74 of 79"), std::string::npos) << r.output;
  StatusOr<Trajectory> trajectory = ReadTumTrajectory(out / "trajectory.tum");
  ASSERT_TRUE(trajectory.ok()) << trajectory.status().ToString();
  EXPECT_EQ(trajectory->size(), 74u);
  const nlohmann::json summary = nlohmann::json::parse(std::ifstream(out / "tracking.json"));
  EXPECT_TRUE(summary["metric"].get<bool>());
  EXPECT_EQ(summary["scale"]["method"], "reference");
  auto sequence = OpenSequence(out);
  ASSERT_TRUE(sequence.ok()) << sequence.status().ToString();
  EXPECT_EQ((*sequence)->size(), 74);

  // Scored by eval-trajectory: within 1.5 % of the path after Sim(3).
  const Result e =
      RunHybridmap("eval-trajectory -e " + (out / "trajectory.tum").string() + " -r " + kRun);
  ASSERT_EQ(e.exit_code, 0) << e.output;
  const nlohmann::json j = nlohmann::json::parse(e.output.substr(e.output.find('{')));
  EXPECT_LT(j["ate_sim3_percent_of_path"].get<double>(), 1.5);

  // The tracked sequence maps with monocular depth.
  const fs::path map = TempDir("track_map");
  const Result m = RunHybridmap("run -q --depth mvs --frames 20 --input " + out.string() +
                                " --output " + map.string());
  ASSERT_EQ(m.exit_code, 0) << m.output;
  EXPECT_TRUE(fs::exists(map / "mesh.ply"));
  fs::remove_all(out);
  fs::remove_all(map);
}

TEST(TrackAppTest, RunWithTrackedPosesRefusesUnscaledPosesUnlessAsked) {
  const fs::path out = TempDir("run_track");
  Result r = RunHybridmap("run -q --poses track --depth mvs --input " + kRun + " --output " +
                          out.string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("not metric"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--altitude"), std::string::npos) << r.output;
  r = RunHybridmap("run -q --poses track --depth mvs --frames 20 --unscaled --input " + kRun +
                   " --output " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(out / "tracked" / "trajectory.tum"));
  EXPECT_TRUE(fs::exists(out / "mesh.ply"));
  fs::remove_all(out);
}

TEST(TrackAppTest, BadInputFailsClearly) {
  const fs::path out = TempDir("bad");
  fs::create_directories(out);
  // An unreadable video.
  const fs::path video = out / "broken.mp4";
  std::ofstream(video) << "not a video";
  Result r = RunHybridmap("track --input " + video.string() + " --calib tello --output " +
                          (out / "a").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("broken.mp4"), std::string::npos) << r.output;
  // A calibration whose size is not the images'.
  const fs::path images = out / "images";
  fs::create_directories(images);
  for (const std::string name : {"00240.png", "00241.png"})
    fs::copy_file(kRun + "/images/" + name, images / name);
  r = RunHybridmap("track --format images --input " + images.string() + " --calib tello --output " +
                   (out / "b").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("960"), std::string::npos) << r.output;
  // An altitude file that is not one.
  const fs::path altitude = out / "altitude.csv";
  std::ofstream(altitude) << "t,height_m\n0.0,1.0\nzero,one\n";
  r = RunHybridmap("track --input " + kRun + " --altitude " + altitude.string() + " --output " +
                   (out / "c").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("altitude.csv:3"), std::string::npos) << r.output;
  // Masks from a folder that is not there.
  r = RunHybridmap("track --input " + kRun + " --exclude-masks " + (out / "none").string() +
                   " --output " + (out / "e").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("--exclude-masks"), std::string::npos) << r.output;
  // Frames where the tracker never starts (blank): a clear error, no sequence.
  const fs::path blank = out / "blank";
  fs::create_directories(blank);
  fs::copy_file(kRun + "/K.txt", blank / "K.txt");
  r = RunHybridmap("track --input " + blank.string() + " --output " + (out / "d").string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  fs::remove_all(out);
}

}  // namespace
}  // namespace hybridmap
