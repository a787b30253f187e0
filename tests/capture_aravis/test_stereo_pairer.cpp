// StereoPairer: left and right frames paired by timestamp within a tolerance,
// the frames without a partner counted and given back.
#include <gtest/gtest.h>

#include <random>
#include <set>

#include "depthcue/capture/aravis/ring_queue.h"
#include "depthcue/capture/aravis/stereo_pairer.h"

namespace depthcue::capture {
namespace {

using Side = StereoPairer::Side;

TEST(RingQueue, WrapsAroundItsOneAllocation) {
  RingQueue<int> q(3);
  EXPECT_TRUE(q.empty());
  for (int round = 0; round < 10; ++round) {  // head walks around the slots
    q.push_back(round);
    q.push_back(round + 100);
    EXPECT_EQ(q.size(), 2u);
    EXPECT_EQ(q.front(), round);
    EXPECT_EQ(q.back(), round + 100);
    q.pop_front();
    EXPECT_EQ(q.front(), round + 100);
    q.pop_back();
    EXPECT_TRUE(q.empty());
  }
  q.push_back(1);
  q.push_back(2);
  q.push_back(3);
  EXPECT_TRUE(q.full());
  q.clear();
  EXPECT_EQ(q.size(), 0u);
}

TEST(StereoPairer, PairsFramesWithinTheTolerance) {
  StereoPairer p(2'000'000, 4);
  StereoPairer::Output out;
  p.push(Side::kLeft, {100'000'000, 1}, &out);
  EXPECT_TRUE(out.pairs.empty());
  p.push(Side::kRight, {101'999'000, 2}, &out);  // 1.999 ms apart
  ASSERT_EQ(out.pairs.size(), 1u);
  EXPECT_EQ(out.pairs[0].left.token, 1u);
  EXPECT_EQ(out.pairs[0].right.token, 2u);
  EXPECT_TRUE(out.dropped[0].empty());
  EXPECT_TRUE(out.dropped[1].empty());
  EXPECT_EQ(p.waiting(Side::kLeft), 0u);
}

TEST(StereoPairer, TheExactToleranceStillPairsOneNanosecondMoreDoesNot) {
  StereoPairer p(1000, 4);
  StereoPairer::Output out;
  p.push(Side::kLeft, {10'000, 1}, &out);
  p.push(Side::kRight, {11'000, 2}, &out);
  EXPECT_EQ(out.pairs.size(), 1u);
  out.clear();
  p.push(Side::kRight, {20'000, 3}, &out);
  p.push(Side::kLeft, {21'001, 4}, &out);  // 1001 ns: the older (right) can never pair
  EXPECT_TRUE(out.pairs.empty());
  ASSERT_EQ(out.dropped[1].size(), 1u);
  EXPECT_EQ(out.dropped[1][0].token, 3u);
  EXPECT_EQ(p.dropped(Side::kRight), 1u);
  EXPECT_EQ(p.waiting(Side::kLeft), 1u);  // 4 waits for a right frame
}

TEST(StereoPairer, AFrameLostOnOneSideDropsItsPartnerOnly) {
  const std::int64_t period = 33'333'333;
  StereoPairer p(1'000'000, 4);
  StereoPairer::Output out;
  std::uint64_t token = 1;
  int pairs = 0;
  for (int i = 0; i < 30; ++i) {
    const std::int64_t t = i * period;
    p.push(Side::kLeft, {t + 100'000, token++}, &out);
    if (i % 7 != 3) p.push(Side::kRight, {t - 150'000, token++}, &out);  // right frame 3, 10, 17, 24 lost
  }
  for (const auto& pr : out.pairs) {
    EXPECT_LE(std::abs(pr.left.time_ns - pr.right.time_ns), 1'000'000);
    ++pairs;
  }
  EXPECT_EQ(pairs, 30 - 4 - 0) << "the last left frame may still wait";
  EXPECT_EQ(p.dropped(Side::kLeft), 4u);
  EXPECT_EQ(p.dropped(Side::kRight), 0u);
}

TEST(StereoPairer, ASilentSideKeepsAtMostMaxWaiting) {
  StereoPairer p(1'000'000, 3);
  StereoPairer::Output out;
  for (int i = 0; i < 10; ++i) p.push(Side::kLeft, {i * 10'000'000, static_cast<std::uint64_t>(i)}, &out);
  EXPECT_EQ(p.waiting(Side::kLeft), 3u);
  EXPECT_EQ(out.dropped[0].size(), 7u);
  EXPECT_EQ(out.dropped[0].front().token, 0u);  // the oldest go first
  StereoPairer::Output rest;
  p.drain(&rest);
  EXPECT_EQ(rest.dropped[0].size(), 3u);
  EXPECT_EQ(p.waiting(Side::kLeft), 0u);
}

TEST(StereoPairer, EveryTokenComesBackExactlyOnce) {
  // Random arrival order between the sides, jitter, losses on both: each frame
  // is either in one pair or dropped once, and every pair is within tolerance.
  std::mt19937 rng(11);
  const std::int64_t period = 10'000'000, tol = 2'000'000;
  StereoPairer p(tol, 4);
  StereoPairer::Output out;
  std::set<std::uint64_t> given;
  std::uint64_t token = 1;
  std::vector<std::pair<Side, StereoPairer::Frame>> pending;
  for (int i = 0; i < 5000; ++i) {
    const std::int64_t t = i * period;
    if (rng() % 20 != 0) pending.push_back({Side::kLeft, {t + static_cast<std::int64_t>(rng() % 1'500'000), token++}});
    if (rng() % 20 != 0) pending.push_back({Side::kRight, {t + static_cast<std::int64_t>(rng() % 1'500'000), token++}});
    if (pending.size() >= 4 || i == 4999) {
      // Deliver keeping each side's own order but interleaving the sides randomly.
      std::vector<StereoPairer::Frame> l, r;
      for (auto& e : pending) (e.first == Side::kLeft ? l : r).push_back(e.second);
      std::size_t a = 0, b = 0;
      while (a < l.size() || b < r.size()) {
        const bool take_left = b >= r.size() || (a < l.size() && rng() % 2 == 0);
        if (take_left) p.push(Side::kLeft, l[a++], &out);
        else p.push(Side::kRight, r[b++], &out);
      }
      pending.clear();
    }
  }
  p.drain(&out);
  std::size_t n = 0;
  for (const auto& pr : out.pairs) {
    EXPECT_LE(std::abs(pr.left.time_ns - pr.right.time_ns), tol);
    EXPECT_TRUE(given.insert(pr.left.token).second);
    EXPECT_TRUE(given.insert(pr.right.token).second);
    ++n;
  }
  for (int s = 0; s < 2; ++s)
    for (const auto& f : out.dropped[s]) EXPECT_TRUE(given.insert(f.token).second);
  EXPECT_EQ(given.size(), token - 1);
  EXPECT_GT(n, 4000u);  // most frames pair (5 % lost on each side)
}

}  // namespace
}  // namespace depthcue::capture
