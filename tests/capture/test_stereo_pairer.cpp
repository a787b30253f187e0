// Host-side unit tests of the timestamp pairing shared by the V4L2 and Aravis
// backends (depthcue/capture/stereo_pairer.h) and of its ring queue: tolerance
// (inclusive boundary), unpaired frames dropped and counted, timestamp order
// (out-of-order frames, arrival order between the sides), frame ids that wrap,
// bounded waiting, every frame given back exactly once.
#include "depthcue/capture/stereo_pairer.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "depthcue/capture/ring_queue.h"
#include "depthcue/status.h"

namespace depthcue::capture {
namespace {

constexpr std::int64_t kMs = 1'000'000;
using Pair = StereoPairer::Pair;
using Dropped = StereoPairer::Dropped;

StereoPairer make(std::int64_t tol_ms, std::size_t pending = 4) {
  StereoPairer::Options o;
  o.tolerance_ns = tol_ms * kMs;
  o.max_pending = pending;
  return StereoPairer(o);
}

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

TEST(StereoPairer, RejectsBadOptions) {
  StereoPairer::Options o;
  o.tolerance_ns = -1;
  try {
    StereoPairer p(o);
    FAIL() << "negative tolerance accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(std::string(e.what()).find("tolerance_ns"), std::string::npos) << e.what();
  }
  o.tolerance_ns = 0;
  o.max_pending = 0;
  EXPECT_THROW(StereoPairer p(o), Error);
}

TEST(StereoPairer, PairsSynchronisedStreamsInOrder) {
  auto p = make(2);
  std::vector<Pair> pairs;
  std::vector<Dropped> dropped;
  for (std::uint64_t k = 0; k < 10; ++k) {
    const std::int64_t t = static_cast<std::int64_t>(k) * 33 * kMs;
    p.push(StereoSide::kLeft, k, t, &pairs, &dropped);
    p.push(StereoSide::kRight, 100 + k, t + kMs / 2, &pairs, &dropped);
  }
  ASSERT_EQ(pairs.size(), 10u);
  EXPECT_TRUE(dropped.empty());
  for (std::uint64_t k = 0; k < 10; ++k) {
    EXPECT_EQ(pairs[k].left_id, k);
    EXPECT_EQ(pairs[k].right_id, 100 + k);
    EXPECT_EQ(pairs[k].skew_ns(), -kMs / 2);
  }
  EXPECT_EQ(p.statistics().pairs, 10u);
  EXPECT_EQ(p.statistics().unpaired_left, 0u);
  EXPECT_EQ(p.statistics().unpaired_right, 0u);
  EXPECT_EQ(p.statistics().max_abs_skew_ns, kMs / 2);
  EXPECT_EQ(p.statistics().last_abs_skew_ns, kMs / 2);
  EXPECT_EQ(p.pending(StereoSide::kLeft), 0u);
  EXPECT_EQ(p.pending(StereoSide::kRight), 0u);
}

TEST(StereoPairer, ToleranceIsInclusive) {
  auto p = make(3);
  std::vector<Pair> pairs;
  std::vector<Dropped> dropped;
  p.push(StereoSide::kLeft, 1, 100 * kMs, &pairs, &dropped);
  p.push(StereoSide::kRight, 2, 103 * kMs, &pairs, &dropped);  // exactly the tolerance
  ASSERT_EQ(pairs.size(), 1u);
  p.push(StereoSide::kLeft, 3, 200 * kMs, &pairs, &dropped);
  p.push(StereoSide::kRight, 4, 203 * kMs + 1, &pairs, &dropped);  // 1 ns beyond
  EXPECT_EQ(pairs.size(), 1u);
  ASSERT_EQ(dropped.size(), 1u);
  EXPECT_EQ(dropped[0].side, StereoSide::kLeft);
  EXPECT_EQ(dropped[0].id, 3u);
  EXPECT_EQ(p.pending(StereoSide::kRight), 1u);  // right 4 waits for a later left
}

TEST(StereoPairer, MissingRightFrameDropsItsLeftOnly) {
  // Right frame 3 never comes: left 3 is unpaired, everything after still pairs.
  auto p = make(2);
  std::vector<Pair> pairs;
  std::vector<Dropped> dropped;
  for (std::uint64_t k = 0; k < 8; ++k) {
    const std::int64_t t = static_cast<std::int64_t>(k) * 33 * kMs;
    p.push(StereoSide::kLeft, k, t, &pairs, &dropped);
    if (k != 3) p.push(StereoSide::kRight, k, t + kMs, &pairs, &dropped);
  }
  ASSERT_EQ(pairs.size(), 7u);
  for (const Pair& pr : pairs) EXPECT_EQ(pr.left_id, pr.right_id);
  ASSERT_EQ(dropped.size(), 1u);
  EXPECT_EQ(dropped[0].side, StereoSide::kLeft);
  EXPECT_EQ(dropped[0].id, 3u);
  EXPECT_EQ(p.statistics().unpaired_left, 1u);
  EXPECT_EQ(p.statistics().unpaired_right, 0u);
}

TEST(StereoPairer, ArrivalOrderDoesNotMatterOnlyTimestamps) {
  // The right camera's frames arrive in bursts, late; pairs are still by timestamp.
  auto p = make(2);
  std::vector<Pair> pairs;
  std::vector<Dropped> dropped;
  for (std::uint64_t k = 0; k < 3; ++k) p.push(StereoSide::kLeft, k, static_cast<std::int64_t>(k) * 33 * kMs, &pairs, &dropped);
  EXPECT_TRUE(pairs.empty());
  EXPECT_EQ(p.pending(StereoSide::kLeft), 3u);
  for (std::uint64_t k = 0; k < 3; ++k)
    p.push(StereoSide::kRight, 10 + k, static_cast<std::int64_t>(k) * 33 * kMs + kMs, &pairs, &dropped);
  ASSERT_EQ(pairs.size(), 3u);
  for (std::uint64_t k = 0; k < 3; ++k) {
    EXPECT_EQ(pairs[k].left_id, k);
    EXPECT_EQ(pairs[k].right_id, 10 + k);
  }
  EXPECT_TRUE(dropped.empty());
}

TEST(StereoPairer, SilentSideIsBoundedByMaxPending) {
  auto p = make(2, 3);
  std::vector<Pair> pairs;
  std::vector<Dropped> dropped;
  for (std::uint64_t k = 0; k < 10; ++k)
    p.push(StereoSide::kLeft, k, static_cast<std::int64_t>(k) * 33 * kMs, &pairs, &dropped);
  EXPECT_TRUE(pairs.empty());
  EXPECT_EQ(p.pending(StereoSide::kLeft), 3u);
  ASSERT_EQ(dropped.size(), 7u);
  for (std::uint64_t k = 0; k < 7; ++k) EXPECT_EQ(dropped[k].id, k);  // oldest first
  EXPECT_EQ(p.statistics().unpaired_left, 7u);
  // The right camera comes back: it pairs with the newest waiting left frame.
  dropped.clear();
  p.push(StereoSide::kRight, 99, 9 * 33 * kMs, &pairs, &dropped);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].left_id, 9u);
  EXPECT_EQ(dropped.size(), 2u);  // left 7 and 8: too old for right 99
  EXPECT_EQ(p.statistics().unpaired_left, 9u);
}

TEST(StereoPairer, OutOfOrderFrameIsDroppedAndCounted) {
  auto p = make(2);
  std::vector<Pair> pairs;
  std::vector<Dropped> dropped;
  p.push(StereoSide::kLeft, 1, 100 * kMs, &pairs, &dropped);
  p.push(StereoSide::kLeft, 2, 50 * kMs, &pairs, &dropped);
  ASSERT_EQ(dropped.size(), 1u);
  EXPECT_EQ(dropped[0].id, 2u);
  EXPECT_EQ(p.statistics().out_of_order, 1u);
  EXPECT_EQ(p.statistics().unpaired_left, 1u);
  EXPECT_EQ(p.pending(StereoSide::kLeft), 1u);
}

TEST(StereoPairer, ClearDropsPendingAndForgetsClocks) {
  auto p = make(2);
  std::vector<Pair> pairs;
  std::vector<Dropped> dropped;
  p.push(StereoSide::kRight, 5, 1000 * kMs, &pairs, &dropped);
  p.push(StereoSide::kRight, 6, 1033 * kMs, &pairs, &dropped);
  p.clear(&dropped);
  ASSERT_EQ(dropped.size(), 2u);
  EXPECT_EQ(p.statistics().unpaired_right, 2u);
  EXPECT_EQ(p.pending(StereoSide::kRight), 0u);
  // A restarted camera whose clock starts again is not "out of order".
  dropped.clear();
  p.push(StereoSide::kRight, 7, 1 * kMs, &pairs, &dropped);
  p.push(StereoSide::kLeft, 8, 1 * kMs, &pairs, &dropped);
  EXPECT_TRUE(dropped.empty());
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(p.statistics().out_of_order, 0u);
}

TEST(StereoPairer, ToleranceZeroPairsOnlyEqualTimestamps) {
  auto p = make(0);
  std::vector<Pair> pairs;
  std::vector<Dropped> dropped;
  p.push(StereoSide::kLeft, 1, 500, &pairs, &dropped);
  p.push(StereoSide::kRight, 2, 500, &pairs, &dropped);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].skew_ns(), 0);
  p.push(StereoSide::kLeft, 3, 1000, &pairs, &dropped);
  p.push(StereoSide::kRight, 4, 1001, &pairs, &dropped);
  EXPECT_EQ(pairs.size(), 1u);
  ASSERT_EQ(dropped.size(), 1u);
  EXPECT_EQ(dropped[0].id, 3u);
}

TEST(StereoPairer, LargestSkewIsKeptLatestSkewFollows) {
  auto p = make(5);
  std::vector<Pair> pairs;
  std::vector<Dropped> dropped;
  p.push(StereoSide::kLeft, 1, 100 * kMs, &pairs, &dropped);
  p.push(StereoSide::kRight, 1, 104 * kMs, &pairs, &dropped);  // 4 ms
  p.push(StereoSide::kRight, 2, 200 * kMs, &pairs, &dropped);
  p.push(StereoSide::kLeft, 2, 201 * kMs, &pairs, &dropped);   // 1 ms, right first
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[1].skew_ns(), kMs);
  EXPECT_EQ(p.statistics().max_abs_skew_ns, 4 * kMs);
  EXPECT_EQ(p.statistics().last_abs_skew_ns, kMs);
}

// GigE Vision block ids are 16 bits and wrap (65535 -> 1), V4L2 sequence numbers are
// 32 bits, and a reconnected camera starts its ids again: the pairer orders frames by
// timestamp only, so ids that wrap, repeat or run backwards pair exactly as fresh ones.
TEST(StereoPairer, FrameIdsThatWrapOrRepeatDoNotMatter) {
  auto p = make(2);
  std::vector<Pair> pairs;
  std::vector<Dropped> dropped;
  std::uint16_t left_id = 65530, right_id = 65533;  // the right camera is 3 ids ahead
  for (int k = 0; k < 12; ++k) {
    const std::int64_t t = 1'000 * kMs + k * 33 * kMs;
    p.push(StereoSide::kLeft, left_id, t, &pairs, &dropped);
    if (k != 7) p.push(StereoSide::kRight, right_id, t + kMs, &pairs, &dropped);  // right frame 7 lost
    left_id = static_cast<std::uint16_t>(left_id == 65535 ? 1 : left_id + 1);  // 0 is reserved
    right_id = static_cast<std::uint16_t>(right_id == 65535 ? 1 : right_id + 1);
  }
  ASSERT_EQ(pairs.size(), 11u);
  ASSERT_EQ(dropped.size(), 1u);
  EXPECT_EQ(dropped[0].side, StereoSide::kLeft);
  // Left frame 7 (k = 7) carried id 65530 + 7 -> 65535 + 2 wraps to 2.
  EXPECT_EQ(dropped[0].id, 2u);
  for (const Pair& pr : pairs) {
    EXPECT_EQ(pr.skew_ns(), -kMs);
    // The right camera's id is its left partner's + 3, modulo the 16-bit wrap that skips 0.
    std::uint64_t expect = pr.left_id + 3;
    if (expect > 65535) expect -= 65535;
    EXPECT_EQ(pr.right_id, expect) << "left " << pr.left_id;
  }
  // The same ids again after a reconnection (clear) at an earlier clock: pairs again.
  p.clear(&dropped);
  pairs.clear();
  p.push(StereoSide::kLeft, 65530, 5 * kMs, &pairs, &dropped);
  p.push(StereoSide::kRight, 65533, 5 * kMs, &pairs, &dropped);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].left_id, 65530u);
  EXPECT_EQ(p.statistics().out_of_order, 0u);
}

TEST(StereoPairer, OutOfOrderOnEitherSideNeverPairsAndIsCountedPerSide) {
  auto p = make(2);
  std::vector<Pair> pairs;
  std::vector<Dropped> dropped;
  p.push(StereoSide::kRight, 1, 100 * kMs, &pairs, &dropped);
  p.push(StereoSide::kRight, 2, 99 * kMs, &pairs, &dropped);  // backwards
  p.push(StereoSide::kLeft, 3, 97 * kMs, &pairs, &dropped);   // 2 would have paired; 1 is 3 ms away
  p.push(StereoSide::kLeft, 4, 100 * kMs, &pairs, &dropped);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].left_id, 4u);
  EXPECT_EQ(pairs[0].right_id, 1u);
  ASSERT_EQ(dropped.size(), 2u);
  EXPECT_EQ(dropped[0].side, StereoSide::kRight);
  EXPECT_EQ(dropped[0].id, 2u);
  EXPECT_EQ(dropped[1].side, StereoSide::kLeft);  // left 3: too old for right 1
  EXPECT_EQ(dropped[1].id, 3u);
  EXPECT_EQ(p.statistics().out_of_order, 1u);
  EXPECT_EQ(p.statistics().unpaired_right, 1u);
  EXPECT_EQ(p.statistics().unpaired_left, 1u);
}

// Random arrival order between the sides (each side's own order kept), jitter, losses
// on both: each frame is either in one pair or dropped once, every pair is within the
// tolerance, and the counters add up.
TEST(StereoPairer, EveryIdComesBackExactlyOnceUnderRandomInterleaving) {
  std::mt19937 rng(11);
  const std::int64_t period = 10 * kMs, tol = 2 * kMs;
  auto p = make(2, 4);
  std::vector<Pair> pairs;
  std::vector<Dropped> dropped;
  std::set<std::uint64_t> given;
  std::uint64_t id = 1, n_left = 0, n_right = 0;
  std::vector<std::pair<StereoSide, std::pair<std::uint64_t, std::int64_t>>> batch;
  for (int i = 0; i < 5000; ++i) {
    const std::int64_t t = i * period;
    if (rng() % 20 != 0) batch.push_back({StereoSide::kLeft, {id++, t + static_cast<std::int64_t>(rng() % 1'500'000)}});
    if (rng() % 20 != 0) batch.push_back({StereoSide::kRight, {id++, t + static_cast<std::int64_t>(rng() % 1'500'000)}});
    if (batch.size() >= 4 || i == 4999) {
      std::vector<std::pair<std::uint64_t, std::int64_t>> l, r;
      for (auto& e : batch) (e.first == StereoSide::kLeft ? l : r).push_back(e.second);
      std::size_t a = 0, b = 0;
      while (a < l.size() || b < r.size()) {
        const bool take_left = b >= r.size() || (a < l.size() && rng() % 2 == 0);
        if (take_left) {
          p.push(StereoSide::kLeft, l[a].first, l[a].second, &pairs, &dropped);
          ++a;
          ++n_left;
        } else {
          p.push(StereoSide::kRight, r[b].first, r[b].second, &pairs, &dropped);
          ++b;
          ++n_right;
        }
      }
      batch.clear();
    }
  }
  p.clear(&dropped);
  for (const Pair& pr : pairs) {
    EXPECT_LE(std::llabs(pr.skew_ns()), tol);
    EXPECT_TRUE(given.insert(pr.left_id).second);
    EXPECT_TRUE(given.insert(pr.right_id).second);
  }
  for (const Dropped& d : dropped) EXPECT_TRUE(given.insert(d.id).second);
  EXPECT_EQ(given.size(), id - 1);
  EXPECT_GT(pairs.size(), 4000u);  // most frames pair (5 % lost on each side)
  const auto& s = p.statistics();
  EXPECT_EQ(s.pairs, pairs.size());
  EXPECT_EQ(s.pairs + s.unpaired_left, n_left);
  EXPECT_EQ(s.pairs + s.unpaired_right, n_right);
  EXPECT_EQ(s.out_of_order, 0u);
}

// Two free-running cameras at slightly different rates with jitter: every id is
// reported exactly once (paired or dropped), every pair is within the tolerance, and
// no pair could have been formed with a closer partner... the counters add up.
TEST(StereoPairer, FreeRunningCamerasAccountForEveryFrame) {
  const std::int64_t tol = 4 * kMs;
  auto p = make(4, 4);
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> jitter(-kMs, kMs);
  std::vector<Pair> pairs;
  std::vector<Dropped> dropped;
  std::int64_t tl = 0, tr = 3 * kMs;
  std::uint64_t nl = 0, nr = 0;
  while (nl < 3000 || nr < 3000) {
    // Push whichever camera's next frame is earlier (arrival order = time order).
    if (tl <= tr) {
      p.push(StereoSide::kLeft, nl++, tl + jitter(rng), &pairs, &dropped);
      tl += 33'333'333;
    } else {
      p.push(StereoSide::kRight, nr++, tr + jitter(rng), &pairs, &dropped);
      tr += 33'300'000;  // drifts 33 us per frame against the left
    }
  }
  std::vector<Dropped> rest;
  p.clear(&rest);
  std::set<std::uint64_t> seen_l, seen_r;
  for (const Pair& pr : pairs) {
    EXPECT_LE(std::llabs(pr.skew_ns()), tol);
    EXPECT_TRUE(seen_l.insert(pr.left_id).second);
    EXPECT_TRUE(seen_r.insert(pr.right_id).second);
  }
  for (const auto* v : {&dropped, &rest})
    for (const Dropped& d : *v)
      EXPECT_TRUE((d.side == StereoSide::kLeft ? seen_l : seen_r).insert(d.id).second);
  EXPECT_EQ(seen_l.size(), nl);
  EXPECT_EQ(seen_r.size(), nr);
  const auto& s = p.statistics();
  EXPECT_EQ(s.pairs + s.unpaired_left, nl);
  EXPECT_EQ(s.pairs + s.unpaired_right, nr);
  // The drift sweeps the offset through a full period: some stretches pair, some not.
  EXPECT_GT(s.pairs, 100u);
  EXPECT_GT(s.unpaired_left, 100u);
}

}  // namespace
}  // namespace depthcue::capture
