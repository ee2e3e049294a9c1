#include "hybridmap/io/json_io.h"

#include <gtest/gtest.h>

#include "hybridmap/io/io_test_util.h"

namespace hybridmap {
namespace {

using testing::ReadFile;
using testing::TempDir;
using testing::WriteFile;

TEST(JsonIo, RoundTripPrettyWithTwoSpaces) {
  TempDir dir;
  const nlohmann::json value = {{"a", 1}, {"b", {{"c", "text"}, {"d", 2.5}}}};
  ASSERT_TRUE(WriteJsonFile(dir / "x.json", value).ok());
  const std::string text = ReadFile(dir / "x.json");
  EXPECT_NE(text.find("\n  \"a\": 1"), std::string::npos) << text;
  EXPECT_EQ(text.back(), '\n');
  const StatusOr<nlohmann::json> read = ReadJsonFile(dir / "x.json");
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  EXPECT_EQ(*read, value);
}

TEST(JsonIo, ParseErrorNamesFileLineAndColumn) {
  TempDir dir;
  WriteFile(dir / "bad.json", "{\n  \"a\": 1,\n  \"b\": ]\n}\n");
  const StatusOr<nlohmann::json> read = ReadJsonFile(dir / "bad.json");
  EXPECT_EQ(read.status().code(), StatusCode::kDataLoss);
  HM_EXPECT_ERROR_CONTAINS(read.status(), "bad.json:3:8");
}

TEST(JsonIo, MissingFileAndUnwritablePath) {
  TempDir dir;
  const StatusOr<nlohmann::json> read = ReadJsonFile(dir / "none.json");
  EXPECT_EQ(read.status().code(), StatusCode::kNotFound);
  HM_EXPECT_ERROR_CONTAINS(read.status(), "none.json");
  HM_EXPECT_ERROR_CONTAINS(WriteJsonFile(dir / "no" / "dir" / "x.json", nlohmann::json{}),
                           "x.json");
}

}  // namespace
}  // namespace hybridmap
