// The capture backends of this build behind FrameSource: registry, test pattern,
// synthetic street scene, replay of dataset folders; and the stereo step.
#include "depthcue/capture/frame_source.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <thread>

#include "depthcue/device/frame_processor.h"
#include "depthcue/capture/test_pattern_source.h"
#include "service_fixture.h"

namespace depthcue::testing {
namespace {

using capture::CapturedFrame;
using capture::FrameSourceRegistry;
using capture::SourceOptions;

bool has_kind(const std::string& k) {
  const auto kinds = FrameSourceRegistry::instance().kinds();
  return std::find(kinds.begin(), kinds.end(), k) != kinds.end();
}

TEST(FrameSources, RegistryNamesWhatThisBuildHas) {
  EXPECT_TRUE(has_kind("test-pattern"));
  Status s;
  auto src = FrameSourceRegistry::instance().create("nonesuch:x", SourceOptions{}, &s);
  EXPECT_FALSE(src);
  EXPECT_EQ(StatusCode::kNotFound, s.code());
  EXPECT_NE(std::string::npos, s.message().find("test-pattern")) << s.message();
  EXPECT_FALSE(FrameSourceRegistry::instance().create("", SourceOptions{}, &s));
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_FALSE(FrameSourceRegistry::instance().create("test-pattern:arg", SourceOptions{}, &s));
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
}

TEST(FrameSources, TestPatternHasExactDisparityAndSaysItIsATest) {
  capture::TestPatternConfig c;
  c.width = 96;
  c.height = 64;
  c.fps = 200;
  capture::TestPatternSource src(c);
  EXPECT_TRUE(src.info().is_test);
  EXPECT_NE(std::string::npos, src.info().description.find("TEST SOURCE"));
  CapturedFrame f;
  EXPECT_EQ(StatusCode::kFailedPrecondition, src.next(f, milliseconds(100)).code());  // not started
  ASSERT_TRUE(src.start().is_ok());
  ASSERT_TRUE(src.next(f, milliseconds(1000)).is_ok());
  EXPECT_EQ(0u, f.sequence);
  ASSERT_EQ(96, f.left.width());
  // Every left pixel whose match is inside the right view and not occluded there
  // has the same colour at x - d.
  int checked = 0, equal = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 96; ++x) {
      const int d = static_cast<int>(f.ground_truth.at(x, y));
      if (x - d < 0) continue;
      ++checked;
      bool same = true;
      for (int k = 0; k < 3; ++k) same = same && f.left.at(x, y, k) == f.right.at(x - d, y, k);
      equal += same;
    }
  EXPECT_GT(checked, 4000);
  EXPECT_GT(equal, checked * 9 / 10);  // the rest: background the box hides in the right view
  ASSERT_TRUE(src.next(f, milliseconds(1000)).is_ok());
  EXPECT_GE(f.sequence, 1u);
  src.stop();
  EXPECT_THROW(capture::TestPatternSource(capture::TestPatternConfig{4, 4}), Error);
}

TEST(FrameSources, InterruptWakesABlockedNext) {
  capture::TestPatternConfig c;
  c.fps = 0.1;  // a frame every 10 s
  capture::TestPatternSource src(c);
  ASSERT_TRUE(src.start().is_ok());
  CapturedFrame f;
  ASSERT_TRUE(src.next(f, milliseconds(1000)).is_ok());  // frame 0 is due at once
  std::thread t([&] {
    std::this_thread::sleep_for(milliseconds(50));
    src.interrupt();
  });
  EXPECT_EQ(StatusCode::kAborted, src.next(f, milliseconds(60000)).code());
  t.join();
  EXPECT_EQ(StatusCode::kTimeout, src.next(f, milliseconds(20)).code());
}

TEST(FrameSources, SyntheticStreetScene) {
  if (!has_kind("synthetic")) GTEST_SKIP() << "this build has no simulated street scene (device/sim)";
  SourceOptions o;
  o.width = 160;
  o.height = 96;
  o.fps = 100;
  Status s;
  auto src = FrameSourceRegistry::instance().create("synthetic", o, &s);
  ASSERT_TRUE(src) << s.to_string();
  const auto info = src->info();
  EXPECT_EQ("synthetic", info.kind);
  EXPECT_TRUE(info.ground_truth);
  ASSERT_TRUE(info.calibration.has_value());
  EXPECT_GT(info.calibration->focal_length_px, 0.0f);
  EXPECT_TRUE(info.calibration->calibrated);
  ASSERT_TRUE(src->start().is_ok());
  CapturedFrame f;
  ASSERT_TRUE(src->next(f, milliseconds(5000)).is_ok());
  EXPECT_EQ(160, f.left.width());
  EXPECT_EQ(96, f.right.height());
  EXPECT_EQ(160, f.ground_truth.width());
  src->stop();
  EXPECT_FALSE(FrameSourceRegistry::instance().create("synthetic:x", o, &s));
  o.width = 10;
  EXPECT_FALSE(FrameSourceRegistry::instance().create("synthetic", o, &s));
  EXPECT_NE(std::string::npos, s.message().find("width")) << s.message();
}

TEST(FrameSources, ReplayOfDatasetFolders) {
  if (!has_kind("replay")) GTEST_SKIP() << "this build has no replay reader (device/sim)";
  SourceOptions o;
  o.fps = 200;
  Status s;
  const std::string dir = std::string(DEPTHCUE_TEST_DATA_DIR) + "/middlebury2003";
  auto src = FrameSourceRegistry::instance().create("replay:" + dir, o, &s);
  if (!src && s.code() == StatusCode::kUnavailable) GTEST_SKIP() << s.message();
  ASSERT_TRUE(src) << s.to_string();
  const auto info = src->info();
  EXPECT_EQ("replay", info.kind);
  EXPECT_TRUE(info.ground_truth);
  EXPECT_FALSE(info.calibration.has_value());
  EXPECT_NE(std::string::npos, info.description.find("2 stereo pairs")) << info.description;
  ASSERT_TRUE(src->start().is_ok());
  CapturedFrame f;
  for (int i = 0; i < 3; ++i) {  // two pairs, then the first again
    ASSERT_TRUE(src->next(f, milliseconds(5000)).is_ok());
    EXPECT_EQ(450, f.left.width());
    EXPECT_EQ(375, f.right.height());
    EXPECT_EQ(450, f.ground_truth.width());
  }
  src->stop();
  EXPECT_FALSE(FrameSourceRegistry::instance().create("replay:/nonexistent-depthcue", o, &s));
  EXPECT_EQ(StatusCode::kNotFound, s.code());
  EXPECT_NE(std::string::npos, s.message().find("/nonexistent-depthcue")) << s.message();
  EXPECT_FALSE(FrameSourceRegistry::instance().create("replay", o, &s));
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
}

TEST(FrameSources, TheStereoMatcherFeedsThePipeline) {
  Status s;
  device::ProcessorChoice opencv;
  opencv.backend = Backend::kCpu;
  opencv.stereo = "opencv";
  opencv.max_disparity_px = 64;
  if (!device::make_processor_factory(opencv, &s).make) GTEST_SKIP() << "no opencv stereo backend here: " << s.message();
  // A service with the matcher instead of the test pattern's ground truth.
  device::ServiceOptions o;
  o.listen = "tcp://127.0.0.1:0";
  o.backend = Backend::kCpu;
  o.discovery_port = -1;
  o.stereo = "opencv";
  capture::TestPatternConfig tp;
  tp.width = 160;
  tp.height = 120;
  auto svc = device::Service::create(o, std::make_unique<capture::TestPatternSource>(tp), &s);
  ASSERT_TRUE(svc) << s.to_string();
  ASSERT_TRUE(svc->start().is_ok());
  // The first frames may be plain pictures (the processor is made off the frame
  // path); then the matcher's disparity feeds every frame.
  ASSERT_TRUE(eventually([&] { return svc->statistics().disparity_source == protocol::DisparitySource::kMatcher; },
                         milliseconds(30000)));
  EXPECT_EQ("opencv", svc->statistics().matcher);
  EXPECT_TRUE(svc->statistics().enhanced_ready);
  svc->stop();
  device::ProcessorChoice bogus;
  bogus.stereo = "bogus";
  EXPECT_FALSE(device::make_processor_factory(bogus, &s).make);
  EXPECT_NE(std::string::npos, s.message().find("--stereo bogus")) << s.message();
}

}  // namespace
}  // namespace depthcue::testing
