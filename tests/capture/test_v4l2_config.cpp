// Host-side tests of the V4L2 backend's settings, conversions and the errors that
// need no V4L2 device (a missing node, a file that is not a node, /dev/null).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <unistd.h>

#include "depthcue/capture/v4l2/config.h"
#include "depthcue/capture/v4l2/pixel_conversion.h"
#include "depthcue/capture/v4l2/stereo_capture.h"

namespace depthcue::capture::v4l2 {
namespace {

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST(V4l2Sequence, SkippedFramesFollowTheDriversNumbersAcrossTheWrap) {
  EXPECT_EQ(skipped_frames(5, 6), 0u);   // the next one
  EXPECT_EQ(skipped_frames(5, 9), 3u);   // 6, 7, 8 skipped
  EXPECT_EQ(skipped_frames(5, 5), 0u);   // repeated
  EXPECT_EQ(skipped_frames(10, 3), 0u);  // backwards: a restarted count
  EXPECT_EQ(skipped_frames(0xFFFFFFFFu, 0), 0u);            // the 32-bit wrap is one step
  EXPECT_EQ(skipped_frames(0xFFFFFFFEu, 1), 2u);            // ...FFFF and 0 skipped across it
  EXPECT_EQ(skipped_frames(0, 70000), 0u);                  // implausible jump: not counted
  EXPECT_EQ(skipped_frames(0, (1u << 16) - 1), (1u << 16) - 2);  // the largest counted jump
  static_assert(skipped_frames(1, 3) == 1u, "usable at compile time");
}

TEST(V4l2Config, DefaultsWithADeviceAreValid) {
  V4l2Config c;
  EXPECT_FALSE(validate(c).is_ok());  // no device
  c.left_device = "/dev/video0";
  EXPECT_TRUE(validate(c).is_ok()) << validate(c).to_string();
  EXPECT_TRUE(c.side_by_side());
}

TEST(V4l2Config, ValidateNamesTheField) {
  struct Case {
    void (*edit)(V4l2Config&);
    const char* field;
  } cases[] = {
      {[](V4l2Config& c) { c.width = 8; }, "width"},
      {[](V4l2Config& c) { c.width = 641; }, "width"},  // yuyv needs even widths
      {[](V4l2Config& c) { c.height = 9000; }, "height"},
      {[](V4l2Config& c) { c.fps = -1; }, "fps"},
      {[](V4l2Config& c) { c.buffers = 1; }, "buffers"},
      {[](V4l2Config& c) { c.max_pending = 0; }, "max_pending"},
      {[](V4l2Config& c) { c.loss_timeout = std::chrono::milliseconds(1); }, "loss_timeout"},
      {[](V4l2Config& c) { c.mjpeg_channels = 2; }, "mjpeg_channels"},
      {[](V4l2Config& c) { c.right_device = c.left_device; }, "right_device"},
      {[](V4l2Config& c) { c.format = static_cast<PixelFormat>(7); }, "format"},
      // Two nodes at 30 fps: a 20 ms tolerance is more than half the 33 ms period.
      {[](V4l2Config& c) {
         c.right_device = "/dev/video1";
         c.pair_tolerance = std::chrono::milliseconds(20);
       },
       "pair_tolerance"},
  };
  for (const Case& k : cases) {
    V4l2Config c;
    c.left_device = "/dev/video0";
    k.edit(c);
    Status s = validate(c);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << k.field;
    EXPECT_TRUE(contains(s.message(), k.field)) << s.message();
  }
}

TEST(V4l2Config, ParsesTwoNodesAndKeys) {
  V4l2Config c;
  c.width = 640;
  c.height = 480;
  ASSERT_TRUE(parse_v4l2_argument("/dev/video10,/dev/video11,format=grey,fps=15,tolerance_ms=2.5,loss_ms=700,"
                                  "timestamps=dequeue,buffers=6,pending=2,height=400",
                                  &c)
                  .is_ok());
  EXPECT_EQ(c.left_device, "/dev/video10");
  EXPECT_EQ(c.right_device, "/dev/video11");
  EXPECT_EQ(c.format, PixelFormat::kGrey);
  EXPECT_EQ(c.width, 640);  // kept
  EXPECT_EQ(c.height, 400);
  EXPECT_DOUBLE_EQ(c.fps, 15.0);
  EXPECT_EQ(c.pair_tolerance.count(), 2500);
  EXPECT_EQ(c.loss_timeout.count(), 700);
  EXPECT_EQ(c.timestamps, TimestampSource::kDequeue);
  EXPECT_EQ(c.buffers, 6);
  EXPECT_EQ(c.max_pending, 2);
  EXPECT_EQ(describe(c), "v4l2 /dev/video10 + /dev/video11, 2 x 640x400 GREY @ 15 fps");
}

TEST(V4l2Config, ParsesOneSideBySideNode) {
  V4l2Config c;
  ASSERT_TRUE(parse_v4l2_argument("/dev/video0,format=mjpeg,width=640,height=480", &c).is_ok());
  EXPECT_TRUE(c.side_by_side());
  EXPECT_EQ(c.format, PixelFormat::kMjpeg);
  EXPECT_EQ(describe(c), "v4l2 /dev/video0 side by side, 1280x480 MJPG @ 30 fps");
}

TEST(V4l2Config, ParseErrorsNameTheItemAndLeaveTheConfig) {
  const char* bad[][2] = {
      {"", "no device"},
      {"/dev/video0,format=nv12", "format=nv12"},
      {"/dev/video0,width=abc", "width=abc"},
      {"/dev/video0,fps=-3", "fps=-3"},
      {"/dev/video0,fps=nan", "fps=nan"},
      {"/dev/video0,loss_ms=inf", "loss_ms=inf"},
      {"/dev/video0,width=1e3", "width=1e3"},
      {"/dev/video0,color=red", "'color'"},
      {"/dev/video0,,format=grey", "empty item"},
      {"/dev/a,/dev/b,/dev/c", "3 devices"},
      {"/dev/video0,timestamps=soon", "timestamps=soon"},
      {"/dev/video0,width=7", "width = 7"},  // parsed, then validated
  };
  for (const auto& b : bad) {
    V4l2Config c;
    c.left_device = "/dev/keep";
    Status s = parse_v4l2_argument(b[0], &c);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << b[0];
    EXPECT_TRUE(contains(s.message(), b[1])) << "'" << b[0] << "': " << s.message();
    EXPECT_EQ(c.left_device, "/dev/keep");
  }
}

TEST(V4l2Config, FourccNames) {
  EXPECT_EQ(fourcc_to_string(fourcc_of(PixelFormat::kYuyv)), "YUYV");
  EXPECT_EQ(fourcc_to_string(fourcc_of(PixelFormat::kGrey)), "GREY");
  EXPECT_EQ(fourcc_to_string(fourcc_of(PixelFormat::kMjpeg)), "MJPG");
  EXPECT_EQ(fourcc_to_string(0x20203859u), "Y8");  // trailing blanks trimmed
  EXPECT_EQ(fourcc_to_string(0x01020304u), "????");
}

// The real-valued BT.601 limited-range inverse, rounded.
int reference(double v) { return static_cast<int>(std::lround(std::fmin(255.0, std::fmax(0.0, v)))); }

TEST(PixelConversion, Yuv601IsWithinOneOfTheRealInverseForEveryInput) {
  int worst = 0;
  for (int y = 0; y < 256; ++y)
    for (int u = 0; u < 256; ++u)
      for (int v = 0; v < 256; ++v) {
        const double c = (y - 16) * 255.0 / 219.0, d = (u - 128) * 255.0 / 224.0, e = (v - 128) * 255.0 / 224.0;
        const int r = reference(c + 1.402 * e);
        const int g = reference(c - 0.344136 * d - 0.714136 * e);
        const int b = reference(c + 1.772 * d);
        const Rgb8 o = yuv601_to_rgb(static_cast<std::uint8_t>(y), static_cast<std::uint8_t>(u), static_cast<std::uint8_t>(v));
        worst = std::max({worst, std::abs(o.r - r), std::abs(o.g - g), std::abs(o.b - b)});
      }
  EXPECT_LE(worst, 1);
}

TEST(PixelConversion, Yuv601KnownColours) {
  auto eq = [](Rgb8 a, int r, int g, int b) { return a.r == r && a.g == g && a.b == b; };
  EXPECT_TRUE(eq(yuv601_to_rgb(16, 128, 128), 0, 0, 0));
  EXPECT_TRUE(eq(yuv601_to_rgb(235, 128, 128), 255, 255, 255));
  EXPECT_TRUE(eq(yuv601_to_rgb(0, 128, 128), 0, 0, 0));        // below black clamps
  EXPECT_TRUE(eq(yuv601_to_rgb(255, 128, 128), 255, 255, 255));
  const Rgb8 red = yuv601_to_rgb(81, 90, 240);                  // BT.601 red
  EXPECT_GE(red.r, 254);
  EXPECT_LE(red.g, 1);
  EXPECT_LE(red.b, 1);
}

TEST(PixelConversion, YuyvSharesChromaBetweenPixelPairs) {
  // Two pixels: Y0 = 16 (black), Y1 = 235 (white), neutral chroma; then a red pair.
  const std::uint8_t bytes[] = {16, 128, 235, 128, 81, 90, 81, 240};
  ImageView<const std::uint8_t> v(bytes, 4, 1, 2, 8);
  ImageU8 rgb;
  yuyv_to_rgb(v, &rgb);
  ASSERT_EQ(rgb.width(), 4);
  ASSERT_EQ(rgb.channels(), 3);
  EXPECT_EQ(rgb.at(0, 0, 0), 0);
  EXPECT_EQ(rgb.at(1, 0, 1), 255);
  EXPECT_GE(rgb.at(2, 0, 0), 254);
  EXPECT_GE(rgb.at(3, 0, 0), 254);
  EXPECT_LE(rgb.at(3, 0, 2), 1);
}

TEST(PixelConversion, GreyIsReplicated) {
  const std::uint8_t bytes[] = {0, 7, 200, 255, 1, 2, 3, 4};
  ImageView<const std::uint8_t> v(bytes, 3, 2, 1, 4);  // stride 4 > width 3
  ImageU8 rgb;
  grey_to_rgb(v, &rgb);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x)
      for (int c = 0; c < 3; ++c) EXPECT_EQ(rgb.at(x, y, c), bytes[y * 4 + x]);
}

// ---- Errors that need no V4L2 device ---------------------------------------------

V4l2Config config_for(const std::string& left, const std::string& right = "") {
  V4l2Config c;
  c.left_device = left;
  c.right_device = right;
  c.width = 320;
  c.height = 240;
  return c;
}

TEST(V4l2Capture, MissingNodeIsNotFoundNamingIt) {
  V4l2StereoCapture cap(config_for("/dev/depthcue-no-such-video"));
  Status s = cap.start();
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_TRUE(contains(s.message(), "/dev/depthcue-no-such-video")) << s.message();
  EXPECT_EQ(cap.state(), V4l2StereoCapture::State::kStopped);
  EXPECT_TRUE(cap.nodes().empty());  // nothing left open
}

TEST(V4l2Capture, RegularFileIsNotADeviceNode) {
  char path[] = "/tmp/depthcue-v4l2-XXXXXX";
  const int fd = mkstemp(path);
  ASSERT_GE(fd, 0);
  close(fd);
  V4l2StereoCapture cap(config_for(path));
  Status s = cap.start();
  unlink(path);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(contains(s.message(), "not a device node")) << s.message();
}

TEST(V4l2Capture, CharacterDeviceThatIsNotV4l2) {
  V4l2StereoCapture cap(config_for("/dev/null"));
  Status s = cap.start();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(contains(s.message(), "/dev/null")) << s.message();
  EXPECT_TRUE(contains(s.message(), "not a V4L2 device")) << s.message();
}

// A left path that is no video device fails the start before the right node is
// tried, and keeps nothing open. (A missing right node behind a real left one needs
// a V4L2 driver: V4l2Vivid.MissingRightNodeClosesTheLeftToo, in the VM.)
TEST(V4l2Capture, ALeftNodeThatIsNoVideoDeviceFailsTheStartAndKeepsNothingOpen) {
  V4l2StereoCapture cap(config_for("/dev/null", "/dev/depthcue-no-such-right"));
  Status s = cap.start();
  EXPECT_FALSE(s.is_ok());
  EXPECT_TRUE(cap.nodes().empty());
}

TEST(V4l2Capture, CallsInTheWrongStateAreFailedPrecondition) {
  V4l2StereoCapture cap(config_for("/dev/video0"));
  V4l2StereoFrame f;
  Status s = cap.next(f, std::chrono::milliseconds(1));
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(contains(s.message(), "not started")) << s.message();
  cap.stop();  // stop when stopped: harmless
  EXPECT_EQ(cap.state(), V4l2StereoCapture::State::kStopped);
}

TEST(V4l2Capture, InvalidConfigThrowsInvalidArgument) {
  V4l2Config c = config_for("/dev/video0");
  c.buffers = 0;
  try {
    V4l2StereoCapture cap(c);
    FAIL() << "accepted buffers = 0";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), StatusCode::kInvalidArgument);
    EXPECT_TRUE(contains(e.what(), "buffers")) << e.what();
  }
}

}  // namespace
}  // namespace depthcue::capture::v4l2
