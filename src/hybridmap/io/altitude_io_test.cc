#include "hybridmap/io/altitude_io.h"

#include <gtest/gtest.h>

#include "hybridmap/io/io_test_util.h"

namespace hybridmap {
namespace {

using testing::TempDir;
using testing::WriteFile;

TEST(AltitudeIo, ReadsCsvTextAndJson) {
  TempDir dir;
  WriteFile(dir / "a.csv", "t,height_m\n0.0,0.30\n0.1,0.31\n# a comment\n0.2,0.33\n");
  WriteFile(dir / "b.txt", "0.0 0.30\n0.1 0.31\n0.2 0.33\n");
  WriteFile(dir / "c.json",
            R"({"samples": [{"t": 0.0, "height_m": 0.30}, {"t": 0.1, "height_m": 0.31},
                                            {"t": 0.2, "height_m": 0.33}]})");
  for (const char* name : {"a.csv", "b.txt", "c.json"}) {
    StatusOr<std::vector<AltitudeSample>> s = ReadAltitudeFile(dir / name);
    ASSERT_TRUE(s.ok()) << name << ": " << s.status().ToString();
    ASSERT_EQ(s->size(), 3u) << name;
    EXPECT_DOUBLE_EQ((*s)[2].height_m, 0.33) << name;
    EXPECT_NEAR(*AltitudeAt(*s, 0.15), 0.32, 1e-12) << name;
  }
}

TEST(AltitudeIo, InterpolatesOnlyInsideTheSamplesAndAcrossShortGaps) {
  const std::vector<AltitudeSample> s = {{0.0, 1.0}, {0.1, 1.2}, {2.0, 1.4}};
  EXPECT_NEAR(*AltitudeAt(s, 0.05), 1.1, 1e-12);
  EXPECT_DOUBLE_EQ(*AltitudeAt(s, 0.1), 1.2);
  EXPECT_FALSE(AltitudeAt(s, 1.0).has_value()) << "across a 1.9 s gap";
  EXPECT_FALSE(AltitudeAt(s, -0.1).has_value());
  EXPECT_FALSE(AltitudeAt(s, 2.5).has_value());
}

TEST(AltitudeIo, ErrorsNameTheFileAndTheLine) {
  TempDir dir;
  WriteFile(dir / "bad.csv", "t,height_m\n0.0,0.3\n0.1,high\n");
  HM_EXPECT_ERROR_CONTAINS(ReadAltitudeFile(dir / "bad.csv").status(), "bad.csv:3");
  WriteFile(dir / "order.csv", "0.2,0.3\n0.1,0.3\n");
  HM_EXPECT_ERROR_CONTAINS(ReadAltitudeFile(dir / "order.csv").status(), "not after");
  WriteFile(dir / "bad.json", R"([{"t": 0.0}])");
  HM_EXPECT_ERROR_CONTAINS(ReadAltitudeFile(dir / "bad.json").status(), "entry 0");
  WriteFile(dir / "empty.csv", "# nothing\n");
  HM_EXPECT_ERROR_CONTAINS(ReadAltitudeFile(dir / "empty.csv").status(), "no altitude samples");
}

}  // namespace
}  // namespace hybridmap
