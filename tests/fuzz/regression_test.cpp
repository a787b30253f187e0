// Regression tests for what the fuzz targets found in readers whose own tests
// live elsewhere (tests/stereo belongs to the stereo front end's owner); each
// input is the one the fuzzer saved, or its essence, and is kept in the target's
// corpus too (corpus/<target>/regression_*).
#include <gtest/gtest.h>

#include <string>

#include "depthcue/stereo/calibration.h"

namespace depthcue::stereo {
namespace {

const char* kMiddleburyHead =
    "cam0=[999.421 0 294.182; 0 999.421 252.932; 0 0 1]\n"
    "cam1=[999.421 0 326.96; 0 999.421 252.932; 0 0 1]\n"
    "doffs=32.778\nbaseline=193.001\n";

// A width or height beyond int's range was cast to int before it was checked
// (undefined behaviour; UBSan: "1e+10 is outside the range of representable values
// of type 'int'"). It is a format error naming the keys.
TEST(CalibrationReaders, MiddleburySizeBeyondIntIsRefused) {
  for (const char* size : {"width=1e10\nheight=497\n", "width=741\nheight=-3e9\n", "width=741.5\nheight=497\n"}) {
    StereoCalibration c;
    const Status s = parse_middlebury_calibration(std::string(kMiddleburyHead) + size, "calib.txt", &c);
    EXPECT_EQ(StatusCode::kBadFormat, s.code()) << size;
    EXPECT_NE(std::string::npos, s.message().find("width and height must be integers")) << s.message();
  }
  StereoCalibration c;
  ASSERT_TRUE(parse_middlebury_calibration(std::string(kMiddleburyHead) + "width=741\nheight=497\n", "calib.txt", &c)
                  .is_ok());
  EXPECT_EQ(741, c.width);
  EXPECT_EQ(497, c.height);
}

TEST(CalibrationReaders, KittiSizeBeyondIntIsRefused) {
  const std::string rest =
      "P_rect_02: 7.215377e+02 0 6.095593e+02 4.485728e+01 0 7.215377e+02 1.728540e+02 2.163791e-01 0 0 1 "
      "2.745884e-03\n"
      "S_rect_03: 1.242000e+03 3.750000e+02\n"
      "P_rect_03: 7.215377e+02 0 6.095593e+02 -3.395242e+02 0 7.215377e+02 1.728540e+02 2.199936e+00 0 0 1 "
      "2.729905e-03\n";
  StereoCalibration c;
  Status s = parse_kitti_calibration("S_rect_02: 1.242000e+12 3.750000e+02\n" + rest, "calib_cam_to_cam.txt", &c);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_NE(std::string::npos, s.message().find("image size must be integers")) << s.message();
  ASSERT_TRUE(parse_kitti_calibration("S_rect_02: 1.242000e+03 3.750000e+02\n" + rest, "calib_cam_to_cam.txt", &c)
                  .is_ok());
  EXPECT_EQ(1242, c.width);
}

}  // namespace
}  // namespace depthcue::stereo
