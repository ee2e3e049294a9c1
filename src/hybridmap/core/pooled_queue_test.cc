#include "hybridmap/core/pooled_queue.h"

#include <gtest/gtest.h>

#include <atomic>
#include <set>
#include <thread>
#include <vector>

namespace hybridmap {
namespace {

using Queue = PooledQueue<int>;

void PushValue(Queue& q, int v) {
  Queue::PushHandle h = q.BeginPush();
  if (h) *h.element() = v;
}

std::vector<int> Drain(Queue& q) {
  std::vector<int> out;
  while (auto h = q.TryPop()) out.push_back(*h);
  return out;
}

TEST(PooledQueueTest, FifoAndCounters) {
  Queue q(4, PoolFullStrategy::kDiscard);
  for (int i = 0; i < 3; ++i) PushValue(q, i);
  EXPECT_EQ(q.size(), 3u);
  EXPECT_EQ(Drain(q), (std::vector<int>{0, 1, 2}));
  const auto c = q.counters();
  EXPECT_EQ(c.pushed, 3u);
  EXPECT_EQ(c.popped, 3u);
  EXPECT_EQ(c.queued, 0u);
  EXPECT_EQ(c.elements, 4u);
  EXPECT_FALSE(q.TryPop());
}

TEST(PooledQueueTest, DiscardDropsTheNewElement) {
  Queue q(2, PoolFullStrategy::kDiscard);
  for (int i = 0; i < 5; ++i) PushValue(q, i);
  EXPECT_EQ(Drain(q), (std::vector<int>{0, 1}));
  EXPECT_EQ(q.counters().discarded, 3u);
}

TEST(PooledQueueTest, ReplaceRandomKeepsTheNewestAndTheOrder) {
  auto survivors = [](std::uint64_t seed) {
    Queue q(3, PoolFullStrategy::kReplaceRandom, seed);
    for (int i = 0; i < 20; ++i) PushValue(q, i);
    const auto c = q.counters();
    EXPECT_EQ(c.replaced, 17u);
    EXPECT_EQ(c.discarded, 0u);
    return Drain(q);
  };
  const std::vector<int> a = survivors(7);
  ASSERT_EQ(a.size(), 3u);
  EXPECT_EQ(a.back(), 19) << "the newest frame always gets in";
  EXPECT_TRUE(std::is_sorted(a.begin(), a.end())) << "queued frames keep their order";
  EXPECT_EQ(a, survivors(7)) << "seeded: reproducible";
  bool differs = false;
  for (std::uint64_t seed = 8; seed < 20 && !differs; ++seed) differs = survivors(seed) != a;
  EXPECT_TRUE(differs) << "the seed matters";
}

TEST(PooledQueueTest, ReplaceRandomWithNothingQueuedDiscards) {
  Queue q(1, PoolFullStrategy::kReplaceRandom);
  Queue::PushHandle filling = q.BeginPush();  // the only element is being filled
  ASSERT_TRUE(filling);
  EXPECT_FALSE(q.BeginPush()) << "nothing queued to replace: must not crash (the original raised)";
  EXPECT_EQ(q.counters().discarded, 1u);
}

TEST(PooledQueueTest, GrowMakesNewElements) {
  Queue q(2, PoolFullStrategy::kGrow);
  for (int i = 0; i < 5; ++i) PushValue(q, i);
  const auto c = q.counters();
  EXPECT_EQ(c.grown, 3u);
  EXPECT_EQ(c.elements, 5u);
  EXPECT_EQ(Drain(q), (std::vector<int>{0, 1, 2, 3, 4}));
}

TEST(PooledQueueTest, CancelReturnsTheElementAndElementsAreReused) {
  PooledQueue<std::vector<int>> q(2, PoolFullStrategy::kDiscard);
  {
    auto h = q.BeginPush();
    h.element()->assign(1000, 1);
    h.Cancel();
  }
  EXPECT_EQ(q.counters().cancelled, 1u);
  EXPECT_EQ(q.size(), 0u);
  std::set<const std::vector<int>*> addresses;
  for (int i = 0; i < 10; ++i) {
    {
      auto h = q.BeginPush();
      ASSERT_TRUE(h);
      h.element()->resize(1000);
    }
    auto p = q.TryPop();
    ASSERT_TRUE(p);
    addresses.insert(p.element());
    EXPECT_GE(p->capacity(), 1000u);
  }
  EXPECT_LE(addresses.size(), 2u) << "storage comes from the fixed pool";
}

TEST(PooledQueueTest, WaitIsLosslessAcrossThreads) {
  Queue q(2, PoolFullStrategy::kWait);
  constexpr int kN = 2000;
  std::vector<int> received;
  std::thread consumer([&] {
    while (auto h = q.Pop()) received.push_back(*h);
  });
  for (int i = 0; i < kN; ++i) PushValue(q, i);
  q.Shutdown();
  consumer.join();
  ASSERT_EQ(received.size(), static_cast<size_t>(kN));
  for (int i = 0; i < kN; ++i) ASSERT_EQ(received[i], i);
  const auto c = q.counters();
  EXPECT_EQ(c.discarded + c.replaced, 0u);
}

TEST(PooledQueueTest, ShutdownWakesABlockedConsumerAndABlockedProducer) {
  Queue q(1, PoolFullStrategy::kWait);
  std::atomic<bool> consumer_done{false};
  std::thread consumer([&] {
    EXPECT_FALSE(q.Pop()) << "an empty, shut-down queue returns nothing instead of blocking";
    consumer_done = true;
  });
  // A second queue whose only element is queued, so that its next push waits.
  Queue q2(1, PoolFullStrategy::kWait);
  PushValue(q2, 5);
  std::atomic<bool> producer_done{false};
  std::thread producer([&] {
    EXPECT_FALSE(q2.BeginPush()) << "a waiting push is refused at shutdown";
    producer_done = true;
  });
  q.Shutdown();
  q2.Shutdown();
  consumer.join();
  producer.join();
  EXPECT_TRUE(consumer_done);
  EXPECT_TRUE(producer_done);
  EXPECT_EQ(Drain(q2), std::vector<int>{5}) << "what was queued before shutdown is still there";
}

TEST(PooledQueueTest, ShutdownDrainsThenRefuses) {
  Queue q(4, PoolFullStrategy::kWait);
  PushValue(q, 1);
  auto in_flight = q.BeginPush();
  *in_flight.element() = 2;
  q.Shutdown();
  in_flight.Commit();  // a push begun before shutdown still lands
  EXPECT_FALSE(q.BeginPush());
  EXPECT_EQ(Drain(q), (std::vector<int>{1, 2}));
  EXPECT_FALSE(q.Pop());
  EXPECT_TRUE(q.is_shut_down());
}

TEST(PooledQueueTest, PopForTimesOut) {
  Queue q(1, PoolFullStrategy::kDiscard);
  EXPECT_FALSE(q.PopFor(std::chrono::milliseconds(5)));
}

TEST(PooledQueueTest, StressEveryStrategyAccountsForEveryElement) {
  for (PoolFullStrategy strategy : {PoolFullStrategy::kReplaceRandom, PoolFullStrategy::kDiscard,
                                    PoolFullStrategy::kWait, PoolFullStrategy::kGrow}) {
    Queue q(3, strategy, 99);
    constexpr int kProducers = 3, kPerProducer = 3000;
    std::atomic<std::uint64_t> consumed{0};
    std::vector<std::thread> consumers;
    for (int c = 0; c < 2; ++c) {
      consumers.emplace_back([&] {
        while (auto h = q.Pop()) consumed++;
      });
    }
    std::vector<std::thread> producers;
    for (int p = 0; p < kProducers; ++p) {
      producers.emplace_back([&, p] {
        for (int i = 0; i < kPerProducer; ++i) PushValue(q, p * kPerProducer + i);
      });
    }
    for (auto& t : producers) t.join();
    q.Shutdown();
    for (auto& t : consumers) t.join();
    const auto c = q.counters();
    SCOPED_TRACE(std::string(PoolFullStrategyName(strategy)));
    EXPECT_EQ(c.pushed + c.discarded, static_cast<std::uint64_t>(kProducers * kPerProducer));
    EXPECT_EQ(c.pushed, c.popped + c.replaced + c.queued);
    EXPECT_EQ(c.popped, consumed.load());
    EXPECT_EQ(c.queued, 0u);
    if (strategy == PoolFullStrategy::kWait || strategy == PoolFullStrategy::kGrow) {
      EXPECT_EQ(c.discarded + c.replaced, 0u);
    }
  }
}

TEST(PooledQueueTest, StrategyNames) {
  PoolFullStrategy s;
  ASSERT_TRUE(ParsePoolFullStrategy("replace_random", &s));
  EXPECT_EQ(s, PoolFullStrategy::kReplaceRandom);
  ASSERT_TRUE(ParsePoolFullStrategy("wait", &s));
  EXPECT_EQ(PoolFullStrategyName(s), "wait");
  EXPECT_FALSE(ParsePoolFullStrategy("drop", &s));
}

}  // namespace
}  // namespace hybridmap
