#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>

#include "service_fixture.h"

#include "depthcue/host/depthcue_c.h"
#include "depthcue/host/device.h"
#include "depthcue/stereo/calibration_file.h"

extern "C" int depthcue_c_api_test(const char* uri, char* why, size_t why_len);
extern "C" int depthcue_c_api_calibration_test(const char* uri, const char* good, const char* big, char* why,
                                               size_t why_len);

namespace depthcue::testing {
namespace {

TEST(HostCApi, EveryFunctionFromC) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  char why[512] = "";
  EXPECT_EQ(0, depthcue_c_api_test(t->uri.c_str(), why, sizeof why)) << why;
}

// A rectified calibration of the 160x120 test pattern (Middlebury calib.txt), and
// the same for another size.
const std::string kCalib160 =
    "cam0=[200 0 80; 0 200 60; 0 0 1]\ncam1=[200 0 84; 0 200 60; 0 0 1]\ndoffs=4\nbaseline=120\n"
    "width=160\nheight=120\n";

std::string for_width(int w) {
  std::string s = kCalib160;
  return s.replace(s.find("width=160"), 9, "width=" + std::to_string(w));
}

// H.264 through the C ABI: access units in Annex-B form, the first with the SPS.
TEST(HostCApi, H264FramesFromC) {
#ifndef DEPTHCUE_TEST_HAVE_H264
  GTEST_SKIP() << "this build has no H.264 encoder (x264, libavcodec and libyuv)";
#endif
  auto t = TestService::start();
  ASSERT_TRUE(t);
  depthcue_device* dev = nullptr;
  ASSERT_EQ(DEPTHCUE_OK, depthcue_connect(t->uri.c_str(), &dev));
  depthcue_subscription* sub = nullptr;
  EXPECT_EQ(DEPTHCUE_INVALID_ARGUMENT, depthcue_subscribe(dev, DEPTHCUE_STREAM_ENHANCED, 4, 0.0f, 4, &sub))
      << depthcue_last_error();
  EXPECT_EQ(DEPTHCUE_INVALID_ARGUMENT,
            depthcue_subscribe(dev, DEPTHCUE_STREAM_ENHANCED, DEPTHCUE_CODEC_H264, 10.0f, 4, &sub))  // rate != 0
      << depthcue_last_error();
  ASSERT_EQ(DEPTHCUE_OK, depthcue_subscribe(dev, DEPTHCUE_STREAM_ENHANCED, DEPTHCUE_CODEC_H264, 0.0f, 4, &sub))
      << depthcue_last_error();
  depthcue_frame f{};
  ASSERT_EQ(DEPTHCUE_OK, depthcue_next_frame(sub, 10000, &f)) << depthcue_last_error();
  EXPECT_EQ(DEPTHCUE_CODEC_H264, f.codec);
  ASSERT_GT(f.size, 5u);
  EXPECT_EQ(0, f.data[0]);
  EXPECT_EQ(0, f.data[1]);
  const std::size_t at = f.data[2] == 1 ? 3 : 4;  // after a 3- or 4-byte start code
  EXPECT_EQ(7, f.data[at] & 0x1f) << "the SPS first; frame " << f.output_sequence << ", " << f.size << " bytes";
  depthcue_unsubscribe(sub);
  depthcue_disconnect(dev);
}

TEST(HostCApi, CalibrationFromC) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  TempDir dir;
  write_text(dir.file("calib.txt"), kCalib160);
  write_text(dir.file("big.txt"), for_width(640));
  char why[512] = "";
  EXPECT_EQ(0, depthcue_c_api_calibration_test(t->uri.c_str(), dir.file("calib.txt").c_str(),
                                               dir.file("big.txt").c_str(), why, sizeof why))
      << why;
}

TEST(HostDevice, CalibrationAccessors) {
  TempDir dir;
  ServiceConfig c;
  c.config_dir = dir.file("cfg");
  ::mkdir(c.config_dir.c_str(), 0755);
  auto t = TestService::start(std::move(c));
  ASSERT_TRUE(t);
  Status st;
  auto dev = host::Device::connect(t->uri, {}, &st);
  ASSERT_TRUE(dev) << st.to_string();
  std::optional<stereo::StereoCalibration> got = stereo::StereoCalibration{};
  ASSERT_TRUE(dev->get_calibration(&got).is_ok());
  EXPECT_FALSE(got.has_value());
  write_text(dir.file("calib.txt"), kCalib160);
  stereo::StereoCalibration cal;
  ASSERT_TRUE(stereo::read_calibration_file(dir.file("calib.txt"), &cal).is_ok());
  std::uint64_t gen = 0;
  ASSERT_TRUE(dev->set_calibration(cal, &gen).is_ok());
  EXPECT_GT(gen, 1u);
  ASSERT_TRUE(dev->get_calibration(&got).is_ok());
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(cal.source, got->source);
  EXPECT_EQ(160, got->width);
  // Refused naming the field; nothing changes.
  stereo::StereoCalibration wrong = cal;
  wrong.width = 640;
  st = dev->set_calibration(wrong);
  EXPECT_EQ(StatusCode::kInvalidArgument, st.code());
  EXPECT_EQ(0u, st.message().find("calibration.width")) << st.message();
  wrong = cal;
  wrong.left.fx = std::nan("");
  st = dev->set_calibration(wrong);
  EXPECT_EQ(0u, st.message().find("calibration.left.fx")) << st.message();
  ASSERT_TRUE(dev->get_calibration(&got).is_ok());
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(200, got->left.fx);
  // Saved with the rest, and a reset keeps it.
  ASSERT_TRUE(dev->save().is_ok());
  EXPECT_NE(std::string::npos, read_text(dir.file("cfg/config.json")).find("\"calibration\""));
  ASSERT_TRUE(dev->reset().is_ok());
  ASSERT_TRUE(dev->get_calibration(&got).is_ok());
  EXPECT_TRUE(got.has_value());
  ASSERT_TRUE(dev->clear_calibration().is_ok());
  ASSERT_TRUE(dev->get_calibration(&got).is_ok());
  EXPECT_FALSE(got.has_value());
}

}  // namespace
}  // namespace depthcue::testing
