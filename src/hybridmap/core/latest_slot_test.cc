#include "hybridmap/core/latest_slot.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

namespace hybridmap {
namespace {

TEST(LatestSlotTest, TakesTheNewestValueOnceAndSkipsTheOlder) {
  LatestSlot<int> slot;
  EXPECT_EQ(slot.Put(1), 1u);
  EXPECT_EQ(slot.Put(2), 2u);
  std::uint64_t seen = 0;
  EXPECT_EQ(slot.Take(&seen), 2);
  EXPECT_EQ(seen, 2u);
  slot.Put(3);
  EXPECT_EQ(slot.Take(&seen), 3);
  slot.Shutdown();
  EXPECT_EQ(slot.Take(&seen), std::nullopt) << "shut down: no more values";
}

TEST(LatestSlotTest, AConsumerNeverSeesAValueTwiceNorOutOfOrder) {
  LatestSlot<int> slot;
  std::vector<int> taken;  // the consumer's until it is joined
  std::atomic<int> last{0};
  std::thread consumer([&] {
    std::uint64_t seen = 0;
    while (auto v = slot.Take(&seen)) {
      taken.push_back(*v);
      last = *v;
    }
  });
  for (int i = 1; i <= 2000; ++i) slot.Put(i);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (last != 2000 && std::chrono::steady_clock::now() < until) std::this_thread::yield();
  slot.Shutdown();
  consumer.join();
  ASSERT_FALSE(taken.empty());
  for (size_t i = 1; i < taken.size(); ++i) EXPECT_LT(taken[i - 1], taken[i]);
  EXPECT_EQ(taken.back(), 2000) << "the newest value is always taken";
}

}  // namespace
}  // namespace hybridmap
