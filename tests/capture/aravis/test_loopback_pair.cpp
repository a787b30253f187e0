// Two cameras, left and right, each on its own loopback address (127.0.0.2 and
// 127.0.0.3 in the test's network namespace), paired by timestamp.
#include <gtest/gtest.h>

#include <cstdio>
#include <set>

#include "depthcue/capture/aravis/aravis_source.h"
#include "fake_camera.h"
#include "loopback_env.h"
#include "loopback_util.h"

namespace depthcue::capture {
namespace {

using namespace testing_util;

class Pair : public ::testing::Test {
 protected:
  void SetUp() override { DEPTHCUE_REQUIRE_LOOPBACK_NAMESPACE(); }

  static AravisConfig config(AravisTrigger trigger) {
    AravisConfig c;
    c.layout = AravisLayout::kPair;
    c.left = "LEFT01";                 // by serial
    c.right = "Aravis-Fake-RIGHT01";   // by device id
    c.pixel_format = AravisPixelFormat::kRgb8;
    c.width_px = middlebury().left[0].width();
    c.height_px = middlebury().left[0].height();
    c.frame_rate_hz = 10;
    c.trigger = trigger;
    c.pair_tolerance_us = 20000;  // generous for a loaded 2-core machine; below half of 100 ms
    return c;
  }

  // Checks every pair bit for bit; returns how many arrived.
  static int check_pairs(AravisStereoSource& src, int want, int* bad, std::set<int>* scenes) {
    return collect(src, seconds(25), [&](const AravisStereoFrame& f) {
      const int sl = which_scene(f.left, true, AravisPixelFormat::kRgb8);
      const int sr = which_scene(f.right, false, AravisPixelFormat::kRgb8);
      if (sl < 0 || sr < 0) ++*bad;
      scenes->insert(sl);
      EXPECT_LE(std::llabs(f.left_mono_ns - f.right_mono_ns), 20'000'000LL) << "paired outside the tolerance";
      EXPECT_EQ(f.capture_mono_ns, f.left_mono_ns + (f.right_mono_ns - f.left_mono_ns) / 2);
      return f.sequence + 1 < static_cast<std::uint64_t>(want) || scenes->size() < 2;
    });
  }
};

TEST_F(Pair, SoftwareTriggeredCamerasArePairedBitExact) {
  FakeCamera left("127.0.0.2", "LEFT01"), right("127.0.0.3", "RIGHT01");
  ASSERT_TRUE(left.running() && right.running());
  serve_view(left, true, AravisPixelFormat::kRgb8);
  serve_view(right, false, AravisPixelFormat::kRgb8);
  auto src = make_source(config(AravisTrigger::kAuto));  // auto: both offer a software trigger
  const Status st = src->start();
  ASSERT_TRUE(st.is_ok()) << st.to_string();
  EXPECT_NE(src->description().find("software trigger"), std::string::npos) << src->description();
  int bad = 0;
  std::set<int> scenes;
  const int n = check_pairs(*src, 10, &bad, &scenes);
  EXPECT_GE(n, 5);
  EXPECT_EQ(bad, 0);
  EXPECT_EQ(scenes.size(), 2u);
  const AravisStatistics s = src->statistics();
  ASSERT_EQ(s.cameras.size(), 2u);
  EXPECT_EQ(s.cameras[0].device_id, "Aravis-Fake-LEFT01");
  EXPECT_EQ(s.cameras[1].device_id, "Aravis-Fake-RIGHT01");
  EXPECT_GT(s.cameras[0].triggers, 0u);
  EXPECT_GT(s.cameras[1].triggers, 0u);
  EXPECT_LE(s.max_pair_skew_us, 20000.0);
  std::printf("[ stats    ] %d pairs delivered, skew last %.0f us max %.0f us, unpaired %llu + %llu, triggers %llu\n",
              n, s.last_pair_skew_us, s.max_pair_skew_us,
              static_cast<unsigned long long>(s.cameras[0].frames_unpaired),
              static_cast<unsigned long long>(s.cameras[1].frames_unpaired),
              static_cast<unsigned long long>(s.cameras[0].triggers));
  EXPECT_EQ(left.mismatches() + right.mismatches(), 0);
}

TEST_F(Pair, FreeRunningCamerasArePairedByTimestamp) {
  FakeCamera left("127.0.0.2", "LEFT01"), right("127.0.0.3", "RIGHT01");
  ASSERT_TRUE(left.running() && right.running());
  serve_view(left, true, AravisPixelFormat::kRgb8);
  serve_view(right, false, AravisPixelFormat::kRgb8);
  auto src = make_source(config(AravisTrigger::kFreeRun));
  const Status st = src->start();
  ASSERT_TRUE(st.is_ok()) << st.to_string();
  EXPECT_NE(src->description().find("free run"), std::string::npos);
  int bad = 0;
  std::set<int> scenes;
  const int n = check_pairs(*src, 10, &bad, &scenes);
  EXPECT_GE(n, 5);
  EXPECT_EQ(bad, 0);
  const AravisStatistics s = src->statistics();
  EXPECT_EQ(s.cameras[0].triggers, 0u);
  std::printf("[ stats    ] free run: %d pairs, skew max %.0f us, unpaired %llu + %llu\n", n, s.max_pair_skew_us,
              static_cast<unsigned long long>(s.cameras[0].frames_unpaired),
              static_cast<unsigned long long>(s.cameras[1].frames_unpaired));
}

TEST_F(Pair, FramesWithoutAPartnerAreCountedAndDropped) {
  FakeCamera left("127.0.0.2", "LEFT01"), right("127.0.0.3", "RIGHT01");
  ASSERT_TRUE(left.running() && right.running());
  serve_view(left, true, AravisPixelFormat::kRgb8);
  serve_view(right, false, AravisPixelFormat::kRgb8);
  // ~370 packets per frame: about a third of the right frames are incomplete. (At
  // 0.002, half, a run beside the VM tests once went 10 s without a complete right
  // frame and counted a loss.)
  right.set_lost_ratio(0.001);
  AravisConfig c = config(AravisTrigger::kFreeRun);
  // A lossy link is not a lost camera: with half the right frames failing, a run of
  // failed frames on a busy machine must not reach the loss timeout.
  c.loss_timeout_ms = 10000;
  auto src = make_source(c);
  const Status st = src->start();
  ASSERT_TRUE(st.is_ok()) << st.to_string();
  int bad = 0;
  const int n = collect(*src, seconds(25), [&](const AravisStereoFrame& f) {
    if (which_scene(f.left, true, AravisPixelFormat::kRgb8) < 0 ||
        which_scene(f.right, false, AravisPixelFormat::kRgb8) < 0)
      ++bad;
    return src->statistics().cameras[0].frames_unpaired < 3 || f.sequence < 6;
  });
  const AravisStatistics s = src->statistics();
  std::printf("[ stats    ] %d pairs, left unpaired %llu, right failed %llu\n", n,
              static_cast<unsigned long long>(s.cameras[0].frames_unpaired),
              static_cast<unsigned long long>(s.cameras[1].frames_failed));
  EXPECT_GE(n, 2);
  EXPECT_EQ(bad, 0);
  EXPECT_GT(s.cameras[1].frames_failed, 0u);
  EXPECT_GE(s.cameras[0].frames_unpaired, 3u) << "left frames whose right partner was lost";
  // A gap in the sequence for every left frame that found no partner.
  EXPECT_EQ(s.losses, 0u);
}

TEST_F(Pair, OneCameraUnderTwoNamesIsRefused) {
  FakeCamera left("127.0.0.2", "LEFT01"), right("127.0.0.3", "RIGHT01");
  ASSERT_TRUE(left.running() && right.running());
  AravisConfig c = config(AravisTrigger::kAuto);
  c.left = "127.0.0.2";  // by address ...
  c.right = "LEFT01";    // ... and by serial: the same camera
  auto src = make_source(c);
  const Status st = src->start();
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("same camera"), std::string::npos) << st.message();
  // By addresses, the two are told apart.
  c.right = "127.0.0.3";
  auto ok = make_source(c);
  const Status st2 = ok->start();
  EXPECT_TRUE(st2.is_ok()) << st2.to_string();
}

}  // namespace
}  // namespace depthcue::capture
