#include "hybridmap/core/config.h"

#include <gtest/gtest.h>

namespace hybridmap {
namespace {

struct Inner {
  double voxel_size_m = 0.02;
  int threads = 2;
  template <typename V>
  void Visit(V& v) {
    v("voxel_size_m", voxel_size_m, "edge of a voxel");
    v("threads", threads, "thread budget");
  }
};

struct Outer {
  std::string name = "x";
  bool enabled = true;
  Inner inner;
  template <typename V>
  void Visit(V& v) {
    v("name", name, "a name");
    v("enabled", enabled, "on or off");
    v("inner", inner, "inner section");
  }
};

TEST(ConfigTest, YamlRoundTrip) {
  Outer o;
  o.inner.voxel_size_m = 0.05;
  o.name = "room";
  Outer back;
  ASSERT_TRUE(config::FromYaml(YAML::Load(config::ToYamlString(o)), &back, "test").ok());
  EXPECT_EQ(back.name, "room");
  EXPECT_DOUBLE_EQ(back.inner.voxel_size_m, 0.05);
}

TEST(ConfigTest, UnknownKeysAndBadValuesAreNamed) {
  Outer o;
  Status s = config::FromYaml(YAML::Load("inner: {voxel_size: 1}"), &o, "cfg.yaml");
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("cfg.yaml"), std::string::npos);
  EXPECT_NE(s.message().find("inner.voxel_size"), std::string::npos);
  s = config::FromYaml(YAML::Load("inner: {threads: two}"), &o, "cfg.yaml");
  EXPECT_NE(s.message().find("'two'"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("inner.threads"), std::string::npos);
  s = config::FromYaml(YAML::Load("inner: 3"), &o, "cfg.yaml");
  EXPECT_FALSE(s.ok());
}

TEST(ConfigTest, Overrides) {
  Outer o;
  ASSERT_TRUE(config::ApplyOverride("inner.threads=1", &o).ok());
  EXPECT_EQ(o.inner.threads, 1);
  ASSERT_TRUE(config::ApplyOverride("enabled=false", &o).ok());
  EXPECT_FALSE(o.enabled);
  EXPECT_FALSE(config::ApplyOverride("inner.nope=1", &o).ok());
  EXPECT_FALSE(config::ApplyOverride("inner=1", &o).ok());
  EXPECT_FALSE(config::ApplyOverride("threads", &o).ok());
  EXPECT_FALSE(config::ApplyOverride("inner.voxel_size_m=abc", &o).ok());
  EXPECT_NE(config::Describe(o).find("inner.voxel_size_m = 0.02\n"), std::string::npos)
      << config::Describe(o);
  // As typed, not to 17 digits (0.050000000000000003).
  ASSERT_TRUE(config::ApplyOverride("inner.voxel_size_m=0.05", &o).ok());
  EXPECT_NE(config::Describe(o).find("inner.voxel_size_m = 0.05\n"), std::string::npos)
      << config::Describe(o);
}

TEST(ConfigTest, MissingFileIsNotFound) {
  Outer o;
  EXPECT_EQ(config::LoadFile("/nonexistent/x.yaml", &o).code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace hybridmap
