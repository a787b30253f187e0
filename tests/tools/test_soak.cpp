// depthcue-soak's judges: the growth rule over a run's samples (tools/soak/growth.h)
// and the frame-counter check of a client that keeps up (sequence_check.h).
#include <gtest/gtest.h>

#include <vector>

#include "growth.h"
#include "sequence_check.h"

namespace depthcue::soak {
namespace {

// A run of `duration_s` sampled every second: RSS `base + slope * t` KiB (plus
// `wobble` on odd seconds), fds and threads constant.
std::vector<ResourceSample> run(double duration_s, double base, double slope_kib_per_s, double wobble = 0) {
  std::vector<ResourceSample> v;
  for (int t = 0; t <= static_cast<int>(duration_s); ++t) {
    ResourceSample s;
    s.t_s = t;
    s.rss_kib = static_cast<std::uint64_t>(base + slope_kib_per_s * t + (t % 2 ? wobble : 0));
    s.fds = 20;
    s.threads = 12;
    v.push_back(s);
  }
  return v;
}

TEST(SoakGrowth, WindowsOfATenMinuteAndAOneMinuteRun) {
  const Windows ten = windows_for(600);
  EXPECT_DOUBLE_EQ(ten.warmup_s, 60);
  EXPECT_DOUBLE_EQ(ten.reference_begin_s, 60);
  EXPECT_DOUBLE_EQ(ten.reference_end_s, 120);
  EXPECT_DOUBLE_EQ(ten.final_begin_s, 540);
  EXPECT_DOUBLE_EQ(ten.final_end_s, 600);
  const Windows one = windows_for(60);
  EXPECT_DOUBLE_EQ(one.warmup_s, 20);
  EXPECT_DOUBLE_EQ(one.reference_end_s, 40);
  EXPECT_DOUBLE_EQ(one.final_begin_s, 40);
}

TEST(SoakGrowth, AFlatRunWithNoiseAndAWarmUpDoesNotGrow) {
  auto v = run(600, 100000, 0, 3000);           // +-3 MiB of noise, under the 5 % tolerance
  for (int t = 0; t < 60; ++t) v[t].rss_kib = 50000 + 800 * t;  // the warm-up climbs
  const GrowthVerdict g = judge(v, 600, Resource::kRss);
  EXPECT_TRUE(g.decided);
  EXPECT_FALSE(g.grows) << g.final_max << " vs " << g.reference_max;
  EXPECT_EQ(g.reference_samples, 60);
  EXPECT_EQ(g.final_samples, 61);
  EXPECT_NEAR(g.slope_per_min, 0, 200);
  EXPECT_FALSE(judge(v, 600, Resource::kFds).grows);
  EXPECT_FALSE(judge(v, 600, Resource::kThreads).grows);
}

TEST(SoakGrowth, ASlowLeakGrows) {
  // 20 KiB/s: 8.4 MiB between the windows, above max(4 MiB, 5 % of 100 MiB).
  const GrowthVerdict g = judge(run(600, 100000, 20), 600, Resource::kRss);
  EXPECT_TRUE(g.grows);
  EXPECT_NEAR(g.slope_per_min, 1200, 1);
  // The same leak in a 60 s run is below the tolerance: a short run cannot see it.
  EXPECT_FALSE(judge(run(60, 100000, 20), 60, Resource::kRss).grows);
}

TEST(SoakGrowth, ThreeMoreFdsOrFiveMoreThreadsGrow) {
  auto v = run(600, 100000, 0);
  for (auto& s : v)
    if (s.t_s >= 300) {
      s.fds += 3;
      s.threads += 4;
    }
  EXPECT_TRUE(judge(v, 600, Resource::kFds).grows);
  EXPECT_FALSE(judge(v, 600, Resource::kThreads).grows);  // 4 is within the tolerance
  for (auto& s : v)
    if (s.t_s >= 300) ++s.threads;
  EXPECT_TRUE(judge(v, 600, Resource::kThreads).grows);
}

TEST(SoakGrowth, AWindowWithoutSamplesIsUndecidedAndCountsAsGrowing) {
  auto v = run(600, 100000, 0);
  v.resize(500);  // the process died at 500 s
  const GrowthVerdict g = judge(v, 600, Resource::kRss);
  EXPECT_FALSE(g.decided);
  EXPECT_TRUE(g.grows);
}

TEST(SoakSequence, ContiguousFramesAndAStaleRepeatAreClean) {
  SequenceCheck c;
  for (std::uint64_t n = 7; n < 20; ++n) c.add(n, false);
  c.add(19, true);  // the camera is lost: the last frame again, marked stale
  for (std::uint64_t n = 20; n < 30; ++n) c.add(n, false);
  EXPECT_TRUE(c.clean());
  EXPECT_EQ(c.frames(), 23u);
  EXPECT_EQ(c.stale(), 1u);
  EXPECT_EQ(c.first(), 7u);
  EXPECT_EQ(c.last(), 29u);
}

TEST(SoakSequence, GapsRepeatsAndMisplacedStaleFramesAreCounted) {
  SequenceCheck c;
  c.add(1, false);
  c.add(2, false);
  c.add(5, false);  // 3 and 4 lost
  EXPECT_EQ(c.gaps(), 1u);
  EXPECT_EQ(c.lost(), 2u);
  c.add(5, false);  // a repeat that is not marked stale
  EXPECT_EQ(c.out_of_order(), 1u);
  c.add(4, true);   // a stale frame that is not the last one shown
  EXPECT_EQ(c.stale_out_of_place(), 1u);
  c.add(9, false);
  EXPECT_EQ(c.gaps(), 2u);
  EXPECT_EQ(c.lost(), 5u);
  EXPECT_FALSE(c.clean());
}

}  // namespace
}  // namespace depthcue::soak
