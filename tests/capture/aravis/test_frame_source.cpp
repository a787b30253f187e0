// The "aravis" source of the device service: created by name from the
// FrameSource registry, streaming a fake camera's stereo pairs into
// CapturedFrame, and reporting a lost camera once as kUnavailable.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "depthcue/capture/frame_source.h"
#include "fake_camera.h"
#include "loopback_env.h"
#include "loopback_util.h"

namespace depthcue::device {
namespace {

using namespace capture::testing_util;
using capture::AravisPixelFormat;

TEST(AravisFrameSource, IsRegisteredAndRejectsBadArguments) {
  const auto kinds = capture::FrameSourceRegistry::instance().kinds();
  EXPECT_NE(std::find(kinds.begin(), kinds.end(), "aravis"), kinds.end());
  Status st;
  auto s = capture::FrameSourceRegistry::instance().create("aravis:camera=X,colour=red", capture::SourceOptions{}, &st);
  EXPECT_EQ(s, nullptr);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("colour"), std::string::npos);
}

// The source's counters in one line, for a failure message that says where the
// frames went (never sent, incomplete, missing packets).
std::string describe_statistics(capture::FrameSource& src) {
  capture::CaptureStatistics cs;
  if (!src.statistics(&cs)) return "no statistics";
  std::string out = "pairs " + std::to_string(cs.pairs);
  for (const auto& s : cs.streams)
    out += "; " + s.role + " " + s.name + ": received " + std::to_string(s.frames_received) + ", failed " +
           std::to_string(s.frames_failed) + ", missing " + std::to_string(s.frames_missing) + ", underrun " +
           std::to_string(s.frames_underrun) + ", rejected " + std::to_string(s.frames_rejected) +
           ", packets missing " + std::to_string(s.packets_missing) + ", resent " +
           std::to_string(s.packets_resent);
  return out;
}

TEST(AravisFrameSource, StreamsCapturedFramesAndReportsALossOnce) {
  DEPTHCUE_REQUIRE_LOOPBACK_NAMESPACE();
  auto cam = std::make_unique<FakeCamera>("127.0.0.1", "SRC01");
  ASSERT_TRUE(cam->running());
  serve_side_by_side(*cam, AravisPixelFormat::kRgb8);
  Status st;
  // The loss timeout leaves the first frame of each connection time to arrive on a
  // loaded machine (the tests run side by side): a shorter one has declared the
  // camera lost before its first complete frame, again at every reconnection.
  auto src = capture::FrameSourceRegistry::instance().create(
      "aravis:camera=SRC01,format=rgb8,width=450,height=375,fps=20,loss_timeout_ms=2500,reconnect_ms=200",
      capture::SourceOptions{}, &st);
  ASSERT_NE(src, nullptr) << st.to_string();
  // Before start(): from the configuration; after it: what the camera was set to.
  EXPECT_EQ(src->info().description, "aravis side-by-side SRC01, 450x375 per view, rgb8, 20 fps, auto trigger");
  ASSERT_TRUE(src->start().is_ok());
  EXPECT_EQ(src->info().description,
            "aravis side-by-side Aravis-Fake-SRC01, 450x375 per view, rgb8, 20 fps, free run");
  const capture::SourceInfo info = src->info();
  EXPECT_EQ(info.kind, "aravis");
  EXPECT_EQ(info.width, 450);
  EXPECT_EQ(info.height, 375);
  EXPECT_TRUE(info.stereo);
  EXPECT_FALSE(info.ground_truth);
  capture::CapturedFrame f;
  int good = 0;
  Status last_refusal;  // the last status that was not a frame, for the failure message
  const auto deadline = TestClock::now() + seconds(15);
  while (good < 3 && TestClock::now() < deadline) {
    st = src->next(f, milliseconds(200));
    if (!st) {
      last_refusal = st;
      continue;
    }
    EXPECT_GE(which_scene(f.left, true, AravisPixelFormat::kRgb8), 0);
    EXPECT_GE(which_scene(f.right, false, AravisPixelFormat::kRgb8), 0);
    EXPECT_EQ(f.ground_truth.width(), 0);
    // The camera's timestamp converted to the host's monotonic clock (not the device
    // clock: the fake camera's counts from the Unix epoch), and the same instant on
    // the system clock.
    const std::int64_t steady = capture::steady_now_ns(), unix_ns = capture::unix_now_ns();
    EXPECT_LE(f.capture_steady_ns, steady);
    EXPECT_GT(f.capture_steady_ns, steady - 5'000'000'000LL) << "not on the monotonic clock";
    EXPECT_LT(std::llabs(f.capture_time_unix_ns - unix_ns), 5'000'000'000LL);
    EXPECT_LT(std::llabs((f.capture_time_unix_ns - f.capture_steady_ns) - (unix_ns - steady)), 5'000'000LL)
        << "capture_time_unix_ns and capture_steady_ns are not the same instant";
    ++good;
  }
  ASSERT_EQ(good, 3) << "last status: " << last_refusal.to_string() << "; " << describe_statistics(*src)
                     << "; the camera filled " << cam->fills() << " frames (" << cam->mismatches()
                     << " not the served format)";
  // The camera's counters, as the service reports them (the stream counters follow
  // the delivered frames within one turn of the capture thread: wait for them).
  capture::CaptureStatistics before;
  EXPECT_TRUE(wait_for(seconds(3), [&] {
    return src->statistics(&before) && before.streams.size() == 1 && before.streams[0].frames_received >= 3;
  }));
  ASSERT_EQ(before.streams.size(), 1u);
  EXPECT_EQ(before.streams[0].role, "camera");
  EXPECT_EQ(before.streams[0].name, "Aravis-Fake-SRC01");
  EXPECT_GE(before.pairs, 3u);
  cam.reset();  // the camera dies
  bool reported = false;
  ASSERT_TRUE(wait_for(seconds(10), [&] {
    st = src->next(f, milliseconds(100));
    reported = st.code() == StatusCode::kUnavailable;
    return reported;
  }));
  EXPECT_NE(st.message().find("camera Aravis-Fake-SRC01: no complete frame"), std::string::npos) << st.message();
  // The service's cycle: stop(), then start() until it works.
  src->stop();
  st = src->start();
  EXPECT_EQ(st.code(), StatusCode::kUnavailable) << "no camera: the service retries with backoff";
  capture::CaptureStatistics lost;  // the stop()/start() cycle keeps the counts (AravisStereoSource restarts its own)
  ASSERT_TRUE(src->statistics(&lost));
  ASSERT_EQ(lost.streams.size(), 1u);
  EXPECT_GE(lost.streams[0].frames_received, before.streams[0].frames_received);
  EXPECT_GE(lost.pairs, before.pairs);
  cam = std::make_unique<FakeCamera>("127.0.0.1", "SRC01");
  serve_side_by_side(*cam, AravisPixelFormat::kRgb8);
  ASSERT_TRUE(wait_for(seconds(15), [&] { return (st = src->start()).is_ok(); })) << st.to_string();
  good = 0;
  const auto deadline2 = TestClock::now() + seconds(15);
  while (good < 2 && TestClock::now() < deadline2)
    if (src->next(f, milliseconds(200)).is_ok()) ++good;
  EXPECT_EQ(good, 2);
  capture::CaptureStatistics back;
  EXPECT_TRUE(wait_for(seconds(3), [&] {
    return src->statistics(&back) && back.streams.size() == 1 &&
           back.streams[0].frames_received >= lost.streams[0].frames_received + 2;
  })) << "counts on after the return";
  ASSERT_EQ(back.streams.size(), 1u);
  EXPECT_GE(back.pairs, lost.pairs + 2);
  src->stop();
  capture::CaptureStatistics stopped;
  ASSERT_TRUE(src->statistics(&stopped));
  EXPECT_GE(stopped.streams[0].frames_received, back.streams[0].frames_received);
  EXPECT_GE(stopped.pairs, back.pairs);
}

// Two cameras through the FrameSource: the pairing counters and one stream per
// camera (left, right), named by their ids; the right camera's lost packets leave
// left frames without a partner, counted on the left.
TEST(AravisFrameSource, APairReportsEachCameraAndThePairing) {
  DEPTHCUE_REQUIRE_LOOPBACK_NAMESPACE();
  FakeCamera left("127.0.0.2", "FSL01"), right("127.0.0.3", "FSR01");
  ASSERT_TRUE(left.running() && right.running());
  serve_view(left, true, AravisPixelFormat::kRgb8);
  serve_view(right, false, AravisPixelFormat::kRgb8);
  right.set_lost_ratio(0.002);  // ~370 packets per frame: about half the right frames are incomplete
  Status st;
  auto src = capture::FrameSourceRegistry::instance().create(
      "aravis:left=FSL01,right=FSR01,format=rgb8,width=450,height=375,fps=10,tolerance_us=20000,"
      "loss_timeout_ms=10000",
      capture::SourceOptions{}, &st);
  ASSERT_NE(src, nullptr) << st.to_string();
  capture::CaptureStatistics cs;
  ASSERT_TRUE(src->statistics(&cs));  // before start(): the configured cameras, nothing counted
  ASSERT_EQ(cs.streams.size(), 2u);
  EXPECT_EQ(cs.streams[0].role, "left");
  EXPECT_EQ(cs.streams[0].name, "FSL01");
  EXPECT_EQ(cs.streams[1].role, "right");
  EXPECT_EQ(cs.streams[0].frames_received, 0u);
  ASSERT_TRUE((st = src->start()).is_ok()) << st.to_string();
  capture::CapturedFrame f;
  int frames = 0;
  Status last_error;  // the last next() that was neither a frame nor a timeout (a loss)
  // The wait ends as soon as the counters are there (about 2 s on a quiet machine);
  // its bound leaves a sanitizer build on a loaded 2-core machine, where most frames of
  // both cameras can come incomplete, time for two complete pairs.
  const bool counted = wait_for(seconds(60), [&] {
    const Status n = src->next(f, milliseconds(200));
    if (n.is_ok()) ++frames;
    else if (n.code() != StatusCode::kTimeout) last_error = n;
    return src->statistics(&cs) && cs.streams.size() == 2 && frames >= 2 && cs.unpaired_left >= 3 &&
           cs.streams[1].frames_failed > 0;
  });
  std::printf("[ stats    ] %d frames; pairs %llu, unpaired left %llu right %llu, right failed %llu, "
              "packets missing %llu\n",
              frames, static_cast<unsigned long long>(cs.pairs), static_cast<unsigned long long>(cs.unpaired_left),
              static_cast<unsigned long long>(cs.unpaired_right),
              static_cast<unsigned long long>(cs.streams.size() == 2 ? cs.streams[1].frames_failed : 0),
              static_cast<unsigned long long>(cs.streams.size() == 2 ? cs.streams[1].packets_missing : 0));
  ASSERT_TRUE(counted) << "not 2 frames (pairs), 3 unpaired left frames and a failed right frame within 60 s: "
                       << describe_statistics(*src) << "; last error: " << last_error.to_string();
  EXPECT_EQ(cs.streams[0].name, "Aravis-Fake-FSL01");
  EXPECT_EQ(cs.streams[1].name, "Aravis-Fake-FSR01");
  EXPECT_EQ(cs.streams[0].frames_unpaired, cs.unpaired_left);
  EXPECT_EQ(cs.streams[1].frames_unpaired, cs.unpaired_right);
  EXPECT_GT(cs.streams[1].packets_missing, 0u);
  EXPECT_GE(cs.pairs, 2u);
  EXPECT_LE(cs.max_pair_skew_us, 20000.0) << "a pair beyond the tolerance";
  src->stop();
}

}  // namespace
}  // namespace depthcue::device
