#pragma once
/// HM_CHECK: for programmer errors only (broken invariants), never for bad input. Aborts with a
/// message naming the condition, file and line.

#include <sstream>
#include <string>

namespace hybridmap::internal {

class CheckFailure {
 public:
  CheckFailure(const char* condition, const char* file, int line);
  [[noreturn]] ~CheckFailure();
  template <typename T>
  CheckFailure& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }

 private:
  std::ostringstream stream_;
};

}  // namespace hybridmap::internal

#define HM_CHECK(condition) \
  if (condition) {          \
  } else                    \
    ::hybridmap::internal::CheckFailure(#condition, __FILE__, __LINE__)
