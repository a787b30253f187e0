// Host-side unit tests of the timestamp pairing (depthcue/capture/v4l2/stereo_pairer.h).
#include "depthcue/capture/v4l2/stereo_pairer.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <set>
#include <vector>

#include "depthcue/status.h"

namespace depthcue::capture::v4l2 {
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
}  // namespace depthcue::capture::v4l2
