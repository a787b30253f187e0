#include "depthcue/bounded_queue.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

namespace depthcue {
namespace {

using std::chrono::milliseconds;

TEST(BoundedQueue, DropOldestKeepsTheLatestAndHandsBackTheDropped) {
  BoundedQueue<int> q(2, OverflowPolicy::kDropOldest);
  EXPECT_TRUE(q.push(1).accepted);
  EXPECT_TRUE(q.push(2).accepted);
  auto r = q.push(3);
  EXPECT_TRUE(r.accepted);
  ASSERT_TRUE(r.dropped.has_value());
  EXPECT_EQ(1, *r.dropped);
  EXPECT_EQ(1u, q.dropped());
  EXPECT_EQ(2u, q.size());
  int v = 0;
  ASSERT_TRUE(q.try_pop(&v));
  EXPECT_EQ(2, v);
  ASSERT_TRUE(q.try_pop(&v));
  EXPECT_EQ(3, v);
  EXPECT_FALSE(q.try_pop(&v));
}

TEST(BoundedQueue, RejectNewRefusesAndCounts) {
  BoundedQueue<int> q(1, OverflowPolicy::kRejectNew);
  EXPECT_TRUE(q.push(1).accepted);
  EXPECT_FALSE(q.push(2).accepted);
  EXPECT_EQ(1u, q.rejected());
  int v = 0;
  ASSERT_TRUE(q.try_pop(&v));
  EXPECT_EQ(1, v);
}

TEST(BoundedQueue, CloseWakesEveryWaiterAndRefusesPushes) {
  BoundedQueue<int> q(4, OverflowPolicy::kDropOldest);
  std::atomic<int> woke{0};
  std::vector<std::thread> waiters;
  for (int i = 0; i < 3; ++i)
    waiters.emplace_back([&] {
      int v;
      if (!q.pop(&v, std::chrono::seconds(60))) woke.fetch_add(1);
    });
  std::this_thread::sleep_for(milliseconds(30));
  q.close();
  for (auto& t : waiters) t.join();  // long before 60 s
  EXPECT_EQ(3, woke.load());
  EXPECT_FALSE(q.push(5).accepted);
}

TEST(BoundedQueue, CloseStillDrainsWhatIsLeft) {
  BoundedQueue<int> q(4, OverflowPolicy::kDropOldest);
  q.push(7);
  q.close();
  int v = 0;
  ASSERT_TRUE(q.pop(&v, milliseconds(0)));
  EXPECT_EQ(7, v);
  EXPECT_FALSE(q.pop(&v, milliseconds(0)));
}

TEST(BoundedQueue, CloseAndClearLeavesNothingToTakeAndWakesWaiters) {
  BoundedQueue<int> q(4, OverflowPolicy::kDropOldest);
  std::atomic<bool> waiter_got{false};
  std::thread waiter([&] {
    int v;
    if (q.pop(&v, std::chrono::seconds(60))) waiter_got = true;
  });
  std::this_thread::sleep_for(milliseconds(30));
  q.close_and_clear();
  waiter.join();  // woken long before 60 s, with nothing
  EXPECT_FALSE(waiter_got.load());

  BoundedQueue<int> full(4, OverflowPolicy::kDropOldest);
  for (int i = 0; i < 3; ++i) full.push(i);
  full.close_and_clear();
  int v = -1;
  EXPECT_FALSE(full.pop(&v, milliseconds(0)));
  EXPECT_EQ(-1, v);
  EXPECT_EQ(0u, full.size());
  EXPECT_TRUE(full.closed());
  EXPECT_FALSE(full.push(9).accepted);
}

TEST(BoundedQueue, ManyProducersNeverExceedTheCapacity) {
  BoundedQueue<int> q(3, OverflowPolicy::kDropOldest);
  std::vector<std::thread> producers;
  std::atomic<bool> over{false};
  for (int p = 0; p < 4; ++p)
    producers.emplace_back([&, p] {
      for (int i = 0; i < 2000; ++i) {
        q.push(p * 10000 + i);
        if (q.size() > 3) over = true;
      }
    });
  for (auto& t : producers) t.join();
  EXPECT_FALSE(over.load());
  EXPECT_EQ(8000u, q.pushed());
  EXPECT_EQ(8000u - 3u, q.dropped());
}

}  // namespace
}  // namespace depthcue
