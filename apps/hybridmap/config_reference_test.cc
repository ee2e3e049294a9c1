// docs/config.md is what `hybridmap config --reference` prints, and every key is in it.

#include "config_reference.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "hybridmap/server/mapping_server.h"
#include "hybridmap/server/offline_run.h"

namespace hybridmap {
namespace {

TEST(ConfigReferenceTest, DocsConfigMdIsCurrent) {
  std::ifstream file(std::string(HYBRIDMAP_SOURCE_DIR) + "/docs/config.md");
  ASSERT_TRUE(file) << "docs/config.md is missing";
  std::stringstream text;
  text << file.rdbuf();
  EXPECT_TRUE(text.str() == ConfigReference())
      << "docs/config.md is stale: remake it with build/hybridmap config --reference > "
         "docs/config.md";
}

TEST(ConfigReferenceTest, NamesEveryKeyWithItsDeclaredChoicesAndRanges) {
  const std::string doc = ConfigReference();
  for (const char* key :
       {"`depth`", "`people.detector`", "`people.masker.type`", "`maps.tsdf.voxel_size_m`",
        "`first_frame`", "`pool_full_strategy`", "`picture.width_px`"}) {
    EXPECT_NE(doc.find(key), std::string::npos) << key;
  }
  EXPECT_NE(doc.find("one of: sensor, mvs, auto"), std::string::npos);
  EXPECT_NE(doc.find("in [1, 256]"), std::string::npos);
  EXPECT_NE(doc.find("`people`"), std::string::npos) << "the presets";
  EXPECT_NE(doc.find("`skeleton_detector` -> `people.detector`"), std::string::npos);
}

TEST(ConfigReferenceTest, DeclaredChoicesAndRangesAreChecked) {
  RunConfig run;
  run.depth = "stereo";
  EXPECT_EQ(run.Validate().message(), "depth = 'stereo' is not one of sensor, mvs, auto");
  run = RunConfig();
  run.people.second_pass_own_hits = 4;
  EXPECT_EQ(run.Validate().message(), "people.second_pass_own_hits = 4 must be in [0, 3]");
  ServeConfig serve;
  serve.picture.fov_deg = 200;
  EXPECT_EQ(serve.Validate().message(), "picture.fov_deg = 200 must be in [5, 170]");
  serve = ServeConfig();
  serve.pool_full_strategy = "drop";
  EXPECT_NE(serve.Validate().message().find("replace_random, discard, wait, grow"),
            std::string::npos);
}

}  // namespace
}  // namespace hybridmap
