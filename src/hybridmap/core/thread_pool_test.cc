#include "hybridmap/core/thread_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <vector>

namespace hybridmap {
namespace {

TEST(ThreadPoolTest, CoversEveryIndexExactlyOnce) {
  for (int threads : {1, 2, 3}) {
    ThreadPool pool(threads);
    for (int count : {0, 1, 7, 1000}) {
      std::vector<std::atomic<int>> hits(count);
      for (int rep = 0; rep < 20; ++rep) {
        pool.ParallelFor(count, [&](int b, int e) {
          for (int i = b; i < e; ++i) hits[i]++;
        });
      }
      for (int i = 0; i < count; ++i) EXPECT_EQ(hits[i].load(), 20);
    }
  }
}

}  // namespace
}  // namespace hybridmap
