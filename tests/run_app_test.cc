// End to end: the `hybridmap` program on the embedded default data writes every output, and bad
// input gives a clear error and a non-zero exit status instead of a crash.

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "app_test_util.h"
#include "hybridmap/io/gltf.h"
#include "hybridmap/io/image_io.h"
#include "hybridmap/io/octree_io.h"
#include "hybridmap/io/ply.h"

namespace hybridmap {
namespace {

namespace fs = std::filesystem;

using testing::Result;
using testing::RunHybridmap;

fs::path TempDir(const std::string& name) {
  return testing::TempDir("hybridmap_run_app_test", name);
}

TEST(RunAppTest, EmbeddedDefaultWritesEveryOutput) {
  const fs::path out = TempDir("default");
  const Result r = RunHybridmap("run --output " + out.string() + " --frames 12 --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find(out.string()), std::string::npos) << "tells where the outputs are";
  for (const char* name : {"mesh.ply", "mesh.glb", "octree.bt", "octree.ot", "config.yaml",
                           "metrics.json", "map.png"}) {
    ASSERT_TRUE(fs::exists(out / name)) << name;
    EXPECT_GT(fs::file_size(out / name), 100u) << name;
  }
  auto mesh = ReadPlyMesh((out / "mesh.ply").string());
  ASSERT_TRUE(mesh.ok()) << mesh.status().ToString();
  EXPECT_GT(mesh->triangles.size(), 10000u);
  EXPECT_EQ(mesh->colors.size(), mesh->vertices.size());
  auto glb = ReadGlb((out / "mesh.glb").string());
  ASSERT_TRUE(glb.ok()) << glb.status().ToString();
  EXPECT_EQ(glb->triangles.size(), mesh->triangles.size());
  EXPECT_TRUE(ReadOctree((out / "octree.bt").string()).ok());
  EXPECT_TRUE(ReadOctree((out / "octree.ot").string()).ok());
  auto picture = ReadColorImage(out / "map.png");
  ASSERT_TRUE(picture.ok());
  size_t non_background = 0;
  for (size_t i = 0; i < picture->size(); ++i)
    non_background += !(picture->data()[i] == Rgb8{255, 255, 255});
  EXPECT_GT(non_background, picture->size() / 10) << "the map fills a good part of the picture";
  std::ifstream metrics_file(out / "metrics.json");
  const nlohmann::json metrics = nlohmann::json::parse(metrics_file);
  EXPECT_EQ(metrics["frames"], 12);
  EXPECT_EQ(metrics["frames_integrated"], 12);
  EXPECT_GT(metrics["maps"]["tsdf"]["blocks"].get<double>(), 100);
  EXPECT_GT(metrics["maps"]["octree"]["occupied_leaves"].get<double>(), 100);
  EXPECT_TRUE(metrics["timings_ms"].contains("fuse_tsdf"));
  fs::remove_all(out);
}

TEST(RunAppTest, BadInputFailsClearly) {
  const fs::path out = TempDir("bad");
  Result r = RunHybridmap("run --input /nonexistent/seq --output " + out.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("/nonexistent/seq"), std::string::npos) << r.output;
  r = RunHybridmap("run --output " + out.string() + " --set maps.tsdf.voxel=1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("maps.tsdf.voxel"), std::string::npos) << r.output;
  r = RunHybridmap("run --output " + out.string() + " --set maps.tsdf.voxel_size_m=-2");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("voxel_size_m"), std::string::npos) << r.output;
  r = RunHybridmap(
      "eval-reconstruction --reference /nonexistent/a.ply --estimate /nonexistent/b.ply");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("/nonexistent/a.ply"), std::string::npos) << r.output;
  fs::remove_all(out);
}

TEST(RunAppTest, HelpListsOptionsWithDefaults) {
  const Result r = RunHybridmap("run --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("--input"), std::string::npos);
  EXPECT_NE(r.output.find("maps.tsdf.voxel_size_m = 0.02"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("maps.octree.resolution_m = 0.05"), std::string::npos);
}

TEST(RunAppTest, EvalReconstructionPrintsJson) {
  const fs::path out = TempDir("eval");
  ASSERT_EQ(RunHybridmap("run --output " + out.string() + " --frames 6 --quiet").exit_code, 0);
  const std::string ply = (out / "mesh.ply").string();
  const Result r = RunHybridmap("eval-reconstruction --reference " + ply + " --estimate " + ply);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output.substr(r.output.find('{')));
  EXPECT_DOUBLE_EQ(j["accuracy_m"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(j["completeness_m"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(j["f_score"].get<double>(), 1.0);
  // Against what the sequence's frames saw: the mesh of 6 of its frames is mostly seen by them.
  const Result seen = RunHybridmap("eval-reconstruction --reference " + ply + " --estimate " + ply +
                                   " --observed-by " + std::string(HYBRIDMAP_SOURCE_DIR) +
                                   "/data/hololens-000-subset");
  ASSERT_EQ(seen.exit_code, 0) << seen.output;
  const nlohmann::json k = nlohmann::json::parse(seen.output.substr(seen.output.find('{')));
  EXPECT_GT(k["reference_points"].get<double>(), 0.5 * k["reference_points_total"].get<double>())
      << "the mesh is of the frames that saw it";
  EXPECT_LE(k["reference_points"].get<double>(), k["reference_points_total"].get<double>());
  EXPECT_DOUBLE_EQ(k["completeness_m"].get<double>(), 0.0);
  const Result none = RunHybridmap("eval-reconstruction --reference " + ply + " --estimate " + ply +
                                   " --observed-by /nonexistent/sequence");
  EXPECT_NE(none.exit_code, 0);
  EXPECT_NE(none.output.find("/nonexistent/sequence"), std::string::npos) << none.output;
  fs::remove_all(out);
}

TEST(RunAppTest, MonocularDepthRunAndEvalDepth) {
  const fs::path out = TempDir("mvs");
  const Result r = RunHybridmap("run --depth mvs --output " + out.string() +
                                " --frames 8 --quiet --set write_depth=true --set "
                                "maps.use_octree=false");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("mvs depth"), std::string::npos) << r.output;
  std::ifstream metrics_file(out / "metrics.json");
  const nlohmann::json metrics = nlohmann::json::parse(metrics_file);
  EXPECT_EQ(metrics["depth_source"], "mvs");
  EXPECT_GE(metrics["frames_integrated"].get<int>(), 5) << "all but the first frames";
  // Measured on these 8 real frames: raw abs-rel 0.117; fused, pixels kept 0.121 at abs-rel
  // 0.113 (6 frames fused). The frames are fixed and the sweep deterministic, so only the
  // arithmetic of another CPU (the portable loops instead of AVX2) moves them: the bounds leave
  // about a tenth.
  EXPECT_LT(metrics["depth_metrics"]["raw"]["abs_rel"].get<double>(), 0.13);
  EXPECT_EQ(metrics["frames_not_fused"]["no_depth_yet"].get<int>(), 2)
      << "the first frames: no keyframe with baseline yet, and said so";
  EXPECT_TRUE(fs::exists(out / "depth" / "frame-000005.depth.png"));
  const Result e = RunHybridmap("eval-depth --input " + std::string(HYBRIDMAP_SOURCE_DIR) +
                                "/data/hololens-000-subset --estimate " + (out / "depth").string());
  ASSERT_EQ(e.exit_code, 0) << e.output;
  const nlohmann::json j = nlohmann::json::parse(e.output.substr(e.output.find('{')));
  EXPECT_EQ(j["frames"], 8);
  EXPECT_GT(j["valid_fraction"].get<double>(), 0.11);
  EXPECT_LT(j["abs_rel"].get<double>(), 0.125);
  const Result bad = RunHybridmap("run --depth lidar --output " + out.string());
  EXPECT_NE(bad.exit_code, 0);
  fs::remove_all(out);
}

}  // namespace
}  // namespace hybridmap
