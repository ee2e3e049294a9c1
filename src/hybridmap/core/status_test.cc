#include "hybridmap/core/status.h"

#include <gtest/gtest.h>

namespace hybridmap {
namespace {

StatusOr<int> ParsePositive(int v) {
  if (v <= 0) return InvalidArgumentError("value " + std::to_string(v) + " is not positive");
  return v;
}

Status Twice(int v, int* out) {
  HM_ASSIGN_OR_RETURN(const int x, ParsePositive(v));
  *out = 2 * x;
  return Status::Ok();
}

TEST(StatusTest, OkAndErrors) {
  EXPECT_TRUE(Status::Ok().ok());
  const Status s = NotFoundError("cannot open 'a.png'");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_EQ(s.ToString(), "NotFound: cannot open 'a.png'");
  EXPECT_EQ(s.WithContext("reading sequence").message(), "reading sequence: cannot open 'a.png'");
}

TEST(StatusTest, StatusOrAndMacros) {
  int out = 0;
  EXPECT_TRUE(Twice(3, &out).ok());
  EXPECT_EQ(out, 6);
  const Status err = Twice(-1, &out);
  EXPECT_EQ(err.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(err.message().find("-1"), std::string::npos);
  StatusOr<std::string> s = std::string("x");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(*s, "x");
  EXPECT_EQ(s->size(), 1u);
}

}  // namespace
}  // namespace hybridmap
