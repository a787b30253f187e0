// FrameIdUnwrapper and DeviceClockMapper: frame ids across the 16-bit wrap,
// device timestamps onto the host's monotonic clock.
#include <gtest/gtest.h>

#include <cstdint>
#include <random>

#include "depthcue/capture/aravis/frame_timing.h"

namespace depthcue::capture {
namespace {

TEST(FrameIdUnwrapper, CountsAcrossTheSixteenBitWrapSkippingZero) {
  FrameIdUnwrapper u;
  // Aravis's fake camera starts at 65401; GigE Vision 1.x goes 65535 -> 1.
  std::uint64_t expect = 65533;
  EXPECT_EQ(u.next(65533).id, expect);
  for (std::uint64_t raw : {65534u, 65535u, 1u, 2u, 3u}) {
    const auto r = u.next(raw);
    ++expect;
    EXPECT_EQ(r.id, expect) << "raw " << raw;
    EXPECT_EQ(r.missing, 0u) << "raw " << raw;
    EXPECT_FALSE(r.stale);
  }
  EXPECT_EQ(expect, 65538u);  // 65533 + 5: the wrap cost no id
}

TEST(FrameIdUnwrapper, GapsAreCountedAcrossTheWrap) {
  FrameIdUnwrapper u;
  u.next(65530);
  auto r = u.next(65534);  // 65531..65533 lost
  EXPECT_EQ(r.missing, 3u);
  r = u.next(2);  // 65535 and 1 lost
  EXPECT_EQ(r.missing, 2u);
  EXPECT_EQ(r.id, 65530u + 4 + 3);
}

TEST(FrameIdUnwrapper, RepeatedAndOlderIdsAreStale) {
  FrameIdUnwrapper u;
  u.next(100);
  u.next(101);
  auto r = u.next(101);
  EXPECT_TRUE(r.stale);
  EXPECT_EQ(r.id, 101u);
  r = u.next(99);
  EXPECT_TRUE(r.stale);
  r = u.next(102);
  EXPECT_FALSE(r.stale);
  EXPECT_EQ(r.id, 102u);
  EXPECT_EQ(r.missing, 0u);
}

TEST(FrameIdUnwrapper, ManyWrapsStayMonotonic) {
  FrameIdUnwrapper u;
  std::uint64_t raw = 65400, prev = 0;
  bool first = true;
  std::mt19937 rng(7);
  std::uint64_t lost = 0;
  for (int i = 0; i < 300000; ++i) {
    int step = 1 + ((rng() % 50) == 0 ? static_cast<int>(rng() % 5) : 0);  // sometimes lose a few
    for (int k = 0; k < step; ++k) {
      raw = raw == 65535 ? 1 : raw + 1;
    }
    const auto r = u.next(raw);
    ASSERT_FALSE(r.stale);
    if (!first) {
      ASSERT_EQ(r.id, prev + static_cast<std::uint64_t>(step));
      lost += r.missing;
    }
    first = false;
    prev = r.id;
  }
  EXPECT_GT(prev, 65535u * 4);  // wrapped several times
  EXPECT_GT(lost, 0u);
}

TEST(FrameIdUnwrapper, ACameraThatRestartsItsCountIsFollowedAfterThreeFrames) {
  FrameIdUnwrapper u;
  for (std::uint64_t raw = 30000; raw <= 30010; ++raw) u.next(raw);
  // The camera starts again at 1: older than 30010, so stale at first.
  EXPECT_TRUE(u.next(1).stale);
  EXPECT_TRUE(u.next(2).stale);
  const auto r = u.next(4);  // one lost in between still counts up
  EXPECT_FALSE(r.stale);
  EXPECT_TRUE(r.restarted);
  EXPECT_EQ(r.id, 30011u) << "the unwrapped id keeps counting up across the restart";
  EXPECT_EQ(r.missing, 0u);
  EXPECT_EQ(u.restarts(), 1u);
  const auto n = u.next(5);
  EXPECT_FALSE(n.stale);
  EXPECT_FALSE(n.restarted);
  EXPECT_EQ(n.id, 30012u);
  EXPECT_EQ(n.missing, 0u);
  EXPECT_EQ(u.next(8).missing, 2u);
  // The count kept across reset() (a reconnection), which starts afresh.
  u.reset();
  EXPECT_EQ(u.next(7).id, 7u);
  EXPECT_EQ(u.restarts(), 1u);
}

TEST(FrameIdUnwrapper, IncompleteFramesAreNotMissingFrames) {
  FrameIdUnwrapper u;
  u.next(100);
  u.note_incomplete();
  u.note_incomplete();
  auto r = u.next(104);  // 101..103 skipped, two of them arrived incomplete
  EXPECT_EQ(r.id, 104u);
  EXPECT_EQ(r.missing, 1u);
  r = u.next(106);  // the notes were used up by the frame before
  EXPECT_EQ(r.missing, 1u);
  for (int i = 0; i < 3; ++i) u.note_incomplete();
  r = u.next(107);  // more incomplete frames than ids skipped: none missing, never less
  EXPECT_EQ(r.missing, 0u);
  EXPECT_EQ(r.id, 107u);
  // Across the wrap, with id 0 reserved.
  FrameIdUnwrapper w;
  w.next(65534);
  w.note_incomplete();
  EXPECT_EQ(w.next(2).missing, 1u);  // 65535 and 1 skipped, one of them incomplete
  // A reset forgets the notes.
  w.note_incomplete();
  w.reset();
  w.next(10);
  EXPECT_EQ(w.next(12).missing, 1u);
}

TEST(FrameIdUnwrapper, ARestartIsFollowedThroughIncompleteFrames) {
  FrameIdUnwrapper u;
  for (std::uint64_t raw = 30000; raw <= 30010; ++raw) u.next(raw);
  EXPECT_TRUE(u.next(1).stale);
  for (int i = 0; i < 4; ++i) u.note_incomplete();  // a lossy link: four incomplete frames
  EXPECT_TRUE(u.next(7).stale);                     // 6 on: more than 4, but 4 arrived incomplete
  const auto r = u.next(8);
  EXPECT_TRUE(r.restarted);
  EXPECT_EQ(r.id, 30011u);
  EXPECT_EQ(u.next(10).missing, 1u);
}

TEST(FrameIdUnwrapper, ASixteenBitRestartFromTheUpperHalfReadsAsAJumpForward) {
  // The limit the header states: 40000 -> 1 is 25537 ids on, modulo 65536.
  FrameIdUnwrapper u;
  u.next(39999);
  u.next(40000);
  const auto r = u.next(1);
  EXPECT_FALSE(r.stale);
  EXPECT_FALSE(r.restarted);
  EXPECT_EQ(r.missing, 65535u - 40000u);  // 40001..65535 skipped, 0 reserved
  EXPECT_EQ(u.next(2).missing, 0u);
  EXPECT_EQ(u.restarts(), 0u);
}

TEST(FrameIdUnwrapper, RepeatedLateOrScatteredIdsAreNoRestart) {
  FrameIdUnwrapper u;
  u.next(1000);
  // Repeats and late ids between the good ones: each run of stale ids is short.
  for (std::uint64_t raw : {1001u, 1001u, 1002u, 998u, 999u, 1003u, 1003u, 1003u, 1004u}) u.next(raw);
  EXPECT_EQ(u.restarts(), 0u) << "a repeated id does not count up";
  // Old ids that do not count up among themselves: stale however many.
  for (std::uint64_t raw : {10u, 500u, 20u, 600u, 30u, 30u, 30u}) {
    EXPECT_TRUE(u.next(raw).stale) << raw;
  }
  // Ids that jump more than four at a time are no count either.
  for (std::uint64_t raw : {100u, 110u, 120u, 130u}) EXPECT_TRUE(u.next(raw).stale) << raw;
  EXPECT_EQ(u.restarts(), 0u);
  const auto r = u.next(1005);
  EXPECT_FALSE(r.stale);
  EXPECT_EQ(r.id, 1005u);
  EXPECT_EQ(r.missing, 0u);
}

TEST(FrameIdUnwrapper, WideIdsThatRestartAreFollowed) {
  FrameIdUnwrapper u;
  u.next(5'000'000);
  u.next(5'000'001);
  EXPECT_TRUE(u.next(3).stale);
  EXPECT_TRUE(u.next(4).stale);
  const auto r = u.next(5);
  EXPECT_TRUE(r.restarted);
  EXPECT_EQ(r.id, 5'000'002u);
  const auto n = u.next(9);
  EXPECT_FALSE(n.stale);
  EXPECT_EQ(n.id, 5'000'006u);
  EXPECT_EQ(n.missing, 3u);
  EXPECT_TRUE(u.next(9).stale);
}

TEST(FrameIdUnwrapper, ACameraThatSendsZeroIsFollowed) {
  FrameIdUnwrapper u;
  u.next(65534);
  EXPECT_EQ(u.next(65535).missing, 0u);
  const auto r0 = u.next(0);  // this camera does not reserve 0
  EXPECT_FALSE(r0.stale);
  EXPECT_EQ(r0.id, 65536u);
  const auto r1 = u.next(1);
  EXPECT_EQ(r1.id, 65537u);
  EXPECT_EQ(r1.missing, 0u);
}

TEST(FrameIdUnwrapper, WideIdsDoNotWrap) {
  FrameIdUnwrapper u;
  EXPECT_EQ(u.next(1'000'000).id, 1'000'000u);
  const auto r = u.next(1'000'005);
  EXPECT_EQ(r.id, 1'000'005u);
  EXPECT_EQ(r.missing, 4u);
  EXPECT_TRUE(u.next(1'000'005).stale);
  // 16-bit ids that grow past 65535 (a 64-bit counter starting low).
  FrameIdUnwrapper v;
  v.next(65534);
  v.next(65535);
  const auto w = v.next(65536);
  EXPECT_FALSE(w.stale);
  EXPECT_EQ(w.id, 65536u);
  EXPECT_EQ(w.missing, 0u);
}

TEST(DeviceClockMapper, MapsOntoTheHostClockAtTheSmallestDelay) {
  DeviceClockMapper m(16);
  const std::int64_t offset = 5'000'000'000;  // host = device + 5 s + transport delay
  std::mt19937 rng(3);
  std::int64_t worst = 0;
  for (int i = 0; i < 200; ++i) {
    const std::uint64_t dev = 1'000'000'000ull + static_cast<std::uint64_t>(i) * 33'333'333ull;
    const std::int64_t delay = 200'000 + static_cast<std::int64_t>(rng() % 3'000'000);  // 0.2 .. 3.2 ms
    const std::int64_t host = static_cast<std::int64_t>(dev) + offset + delay;
    const std::int64_t mapped = m.map(dev, host);
    EXPECT_LE(mapped, host) << "a frame cannot be captured after it arrived";
    if (i >= 16) worst = std::max(worst, std::abs(mapped - (static_cast<std::int64_t>(dev) + offset)));
  }
  // After one window the error is the spread of the smallest delays, well below the jitter.
  EXPECT_LT(worst, 1'000'000);
  EXPECT_TRUE(m.has_device_clock());
  EXPECT_EQ(m.restarts(), 0u);
}

TEST(DeviceClockMapper, FollowsADriftingCameraClock) {
  DeviceClockMapper m(32);
  // The camera's clock runs 100 ppm slow: host - device grows by 3.3 us per frame.
  for (int i = 0; i < 2000; ++i) {
    const std::int64_t host = 10'000'000'000 + static_cast<std::int64_t>(i) * 33'333'333 + 500'000;
    const auto dev = static_cast<std::uint64_t>((host - 500'000) * (1.0 - 100e-6));
    const std::int64_t mapped = m.map(dev, host);
    EXPECT_LE(mapped, host);
    if (i > 100) {
      EXPECT_GT(mapped, host - 500'000 - 150'000) << i;  // within one window's drift
    }
  }
}

TEST(DeviceClockMapper, RestartsWhenTheDeviceClockJumps) {
  DeviceClockMapper m(64);
  std::int64_t host = 50'000'000'000;
  std::uint64_t dev = 7'000'000'000;
  for (int i = 0; i < 10; ++i, host += 33'000'000, dev += 33'000'000) m.map(dev, host + 100'000);
  // The camera reset: its clock starts again near zero.
  dev = 1'000'000;
  const std::int64_t mapped = m.map(dev, host + 100'000);
  EXPECT_EQ(m.restarts(), 1u);
  EXPECT_EQ(mapped, host + 100'000);  // the new estimate starts at the arrival
  host += 33'000'000;
  dev += 33'000'000;
  EXPECT_EQ(m.map(dev, host + 100'000), host + 100'000);
}

TEST(DeviceClockMapper, ACameraWithoutAClockUsesTheArrivalTime) {
  DeviceClockMapper m;
  EXPECT_EQ(m.map(0, 123456789), 123456789);
  EXPECT_FALSE(m.has_device_clock());
}

}  // namespace
}  // namespace depthcue::capture
