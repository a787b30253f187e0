// Host-side tests of the "v4l2" FrameSource registration (no V4L2 device needed).
#include <gtest/gtest.h>

#include <algorithm>

#include "depthcue/capture/v4l2/v4l2_frame_source.h"
#include "depthcue/capture/frame_source.h"

namespace depthcue::capture::v4l2 {
namespace {

TEST(V4l2FrameSource, IsRegisteredAsV4l2) {
  const auto kinds = capture::FrameSourceRegistry::instance().kinds();
  EXPECT_NE(std::find(kinds.begin(), kinds.end(), "v4l2"), kinds.end());
}

TEST(V4l2FrameSource, SpecTakesSizeAndRateFromTheServiceUnlessGiven) {
  capture::SourceOptions o;
  o.width = 640;
  o.height = 480;
  o.fps = 15;
  Status s;
  auto src = capture::FrameSourceRegistry::instance().create("v4l2:/dev/depthcue-none,/dev/depthcue-none2,height=400",
                                                            o, &s);
  ASSERT_TRUE(src) << s.to_string();
  const capture::SourceInfo i = src->info();
  EXPECT_EQ(i.kind, "v4l2");
  EXPECT_EQ(i.width, 640);
  EXPECT_EQ(i.height, 400);
  EXPECT_DOUBLE_EQ(i.nominal_fps, 15.0);
  EXPECT_TRUE(i.stereo);
  EXPECT_FALSE(i.ground_truth);
  EXPECT_FALSE(i.is_test);
  EXPECT_EQ(i.description, "v4l2 /dev/depthcue-none + /dev/depthcue-none2, 2 x 640x400 YUYV @ 15 fps");
  // A missing camera: start() names it (the service retries in the background).
  Status st = src->start();
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_NE(st.message().find("/dev/depthcue-none"), std::string::npos) << st.message();
  capture::CapturedFrame f;
  EXPECT_EQ(src->next(f, std::chrono::milliseconds(1)).code(), StatusCode::kFailedPrecondition);
  src->stop();
}

TEST(V4l2FrameSource, BadSpecIsInvalidArgument) {
  capture::SourceOptions o;
  Status s;
  EXPECT_FALSE(capture::FrameSourceRegistry::instance().create("v4l2", o, &s));
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(capture::FrameSourceRegistry::instance().create("v4l2:/dev/video0,format=h264", o, &s));
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("format=h264"), std::string::npos) << s.message();
  // 30 fps from the service: a 20 ms tolerance is more than half a period.
  EXPECT_FALSE(capture::FrameSourceRegistry::instance().create("v4l2:/dev/a,/dev/b,tolerance_ms=20", o, &s));
  EXPECT_NE(s.message().find("pair_tolerance"), std::string::npos) << s.message();
}

TEST(V4l2FrameSource, InterruptBeforeNextIsHarmless) {
  V4l2Config c;
  c.left_device = "/dev/depthcue-none";
  V4l2FrameSource src(c);
  src.interrupt();
  EXPECT_EQ(src.start().code(), StatusCode::kNotFound);  // start() clears a pending interrupt too
}

}  // namespace
}  // namespace depthcue::capture::v4l2
