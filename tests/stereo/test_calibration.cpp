// The OpenCV-free calibration readers: Middlebury 2014 calib.txt and KITTI
// calib_cam_to_cam.txt (synthetic files in the documented layouts).
#include <gtest/gtest.h>

#include <cmath>

#include "depthcue/stereo/calibration.h"

namespace depthcue::stereo {
namespace {

// The quarter-size Motorcycle calibration's layout and values (MiddEval3).
const char* kMiddlebury =
    "cam0=[999.421 0 294.182; 0 999.421 252.932; 0 0 1]\n"
    "cam1=[999.421 0 326.96; 0 999.421 252.932; 0 0 1]\n"
    "doffs=32.778\n"
    "baseline=193.001\n"
    "width=741\n"
    "height=497\n"
    "ndisp=70\n"
    "isint=0\n"
    "vmin=30\n"
    "vmax=63\n";

TEST(MiddleburyCalibration, ReadsTheRectifiedPair) {
  StereoCalibration c;
  ASSERT_TRUE(parse_middlebury_calibration(kMiddlebury, "calib.txt", &c).is_ok());
  EXPECT_EQ(c.width, 741);
  EXPECT_EQ(c.height, 497);
  EXPECT_TRUE(c.rectified);
  EXPECT_DOUBLE_EQ(c.focal_length_px(), 999.421);
  EXPECT_NEAR(c.baseline_m(), 0.193001, 1e-12);
  EXPECT_NEAR(c.disparity_offset_px(), 32.778, 1e-9);
  EXPECT_DOUBLE_EQ(c.translation_m[0], -0.193001);
  const CameraModel m = c.camera_model();
  EXPECT_TRUE(m.calibrated);
  EXPECT_FLOAT_EQ(m.focal_length_px, 999.421f);
  // Z = f B / (d + doffs): d = 40 px -> 999.421 * 0.193001 / 72.778 m.
  const double z = c.focal_length_px() * c.baseline_m() / (40 + c.disparity_offset_px());
  EXPECT_NEAR(z, 2.650, 0.001);
}

TEST(MiddleburyCalibration, ErrorsNameTheKeyAndLine) {
  StereoCalibration c;
  Status s = parse_middlebury_calibration("cam0=[1 0 0; 0 1 0; 0 0 1]\nbaseline=10\n", "f.txt", &c);
  EXPECT_EQ(s.code(), StatusCode::kBadFormat);
  EXPECT_NE(s.message().find("cam1"), std::string::npos) << s.message();
  s = parse_middlebury_calibration(std::string(kMiddlebury) + "width=abc\n", "f.txt", &c);
  EXPECT_NE(s.message().find("width"), std::string::npos) << s.message();
  s = parse_middlebury_calibration("cam0=[1 0 0; 0 1 0]\n", "f.txt", &c);
  EXPECT_NE(s.message().find("line 1"), std::string::npos) << s.message();
  std::string wrong = kMiddlebury;
  wrong.replace(wrong.find("doffs=32.778"), 12, "doffs=30.000");
  s = parse_middlebury_calibration(wrong, "f.txt", &c);
  EXPECT_NE(s.message().find("doffs"), std::string::npos) << s.message();
  s = parse_middlebury_calibration("no equals here\n", "f.txt", &c);
  EXPECT_NE(s.message().find("line 1"), std::string::npos) << s.message();
  EXPECT_EQ(read_middlebury_calibration("/nonexistent/calib.txt", &c).code(), StatusCode::kNotFound);
}

// KITTI's layout (values rounded from a typical recording day).
const char* kKitti =
    "calib_time: 09-Jan-2012 13:57:47\n"
    "corner_dist: 9.950000e-02\n"
    "S_00: 1.392000e+03 5.120000e+02\n"
    "K_00: 9.842439e+02 0.000000e+00 6.900000e+02 0.000000e+00 9.808141e+02 2.331966e+02 0.0 0.0 1.0\n"
    "D_00: -3.728755e-01 2.037299e-01 2.219027e-03 1.383707e-03 -7.233722e-02\n"
    "R_00: 1 0 0 0 1 0 0 0 1\n"
    "T_00: 0 0 0\n"
    "S_02: 1.392000e+03 5.120000e+02\n"
    "K_02: 9.597910e+02 0.000000e+00 6.960217e+02 0.000000e+00 9.569251e+02 2.241806e+02 0.0 0.0 1.0\n"
    "D_02: -3.691481e-01 1.968681e-01 1.353473e-03 5.677587e-04 -6.770705e-02\n"
    "R_02: 9.999758e-01 -5.267463e-03 -4.552439e-03 5.251945e-03 9.999804e-01 -3.413835e-03 "
    "4.570332e-03 3.389843e-03 9.999838e-01\n"
    "T_02: 5.956621e-02 2.900141e-04 2.577209e-03\n"
    "S_rect_02: 1.242000e+03 3.750000e+02\n"
    "R_rect_02: 1 0 0 0 1 0 0 0 1\n"
    "P_rect_02: 7.215377e+02 0.000000e+00 6.095593e+02 4.485728e+01 0.000000e+00 7.215377e+02 "
    "1.728540e+02 2.163791e-01 0.0 0.0 1.0 2.745884e-03\n"
    "S_03: 1.392000e+03 5.120000e+02\n"
    "K_03: 9.037596e+02 0.000000e+00 6.957519e+02 0.000000e+00 9.019653e+02 2.242509e+02 0.0 0.0 1.0\n"
    "D_03: -3.639558e-01 1.788651e-01 6.029694e-04 -3.922424e-04 -5.382460e-02\n"
    "R_03: 9.995599e-01 1.699522e-02 -2.431313e-02 -1.704422e-02 9.998531e-01 -1.809756e-03 "
    "2.427880e-02 2.223358e-03 9.997028e-01\n"
    "T_03: -4.731050e-01 5.551470e-03 -5.250882e-03\n"
    "S_rect_03: 1.242000e+03 3.750000e+02\n"
    "R_rect_03: 1 0 0 0 1 0 0 0 1\n"
    "P_rect_03: 7.215377e+02 0.000000e+00 6.095593e+02 -3.395242e+02 0.000000e+00 7.215377e+02 "
    "1.728540e+02 2.199936e+00 0.0 0.0 1.0 2.729905e-03\n";

TEST(KittiCalibration, RectifiedColourPair) {
  StereoCalibration c;
  ASSERT_TRUE(parse_kitti_calibration(kKitti, "calib_cam_to_cam.txt", &c).is_ok());
  EXPECT_EQ(c.width, 1242);
  EXPECT_EQ(c.height, 375);
  EXPECT_TRUE(c.rectified);
  EXPECT_DOUBLE_EQ(c.focal_length_px(), 721.5377);
  // B = (44.85728 + 339.5242) / 721.5377 = 0.5327 m.
  EXPECT_NEAR(c.baseline_m(), (44.85728 + 339.5242) / 721.5377, 1e-9);
  EXPECT_NEAR(c.disparity_offset_px(), 0.0, 1e-9);
}

TEST(KittiCalibration, RawPairComposesTheExtrinsics) {
  StereoCalibration c;
  ASSERT_TRUE(parse_kitti_calibration(kKitti, "calib_cam_to_cam.txt", &c, 2, 3, false).is_ok());
  EXPECT_FALSE(c.rectified);
  EXPECT_EQ(c.width, 1392);
  EXPECT_EQ(c.left.distortion.size(), 5u);
  EXPECT_DOUBLE_EQ(c.left.fx, 959.791);
  // About 0.53 m between the colour cameras.
  EXPECT_NEAR(c.baseline_m(), 0.533, 0.01);
  EXPECT_LT(c.translation_m[0], -0.5);
}

TEST(KittiCalibration, Errors) {
  StereoCalibration c;
  Status s = parse_kitti_calibration("S_rect_02: 1 2\n", "k.txt", &c);
  EXPECT_EQ(s.code(), StatusCode::kBadFormat);
  EXPECT_NE(s.message().find("P_rect_02"), std::string::npos) << s.message();
  s = parse_kitti_calibration("P_rect_02: 1 2 x\n", "k.txt", &c);
  EXPECT_NE(s.message().find("line 1"), std::string::npos) << s.message();
  s = parse_kitti_calibration(kKitti, "k.txt", &c, 2, 2);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
}

TEST(StereoCalibration, ValidateNamesTheProblem) {
  StereoCalibration c;
  c.width = 640;
  c.height = 480;
  c.left = {500, 500, 320, 240, {}};
  c.right = c.left;
  c.translation_m = {-0.1, 0, 0};
  c.source = "test";
  EXPECT_TRUE(validate(c).is_ok());
  StereoCalibration b = c;
  b.left.fx = 0;
  EXPECT_NE(validate(b).message().find("left.fx"), std::string::npos);
  b = c;
  b.right.distortion = {1, 2, 3};
  EXPECT_NE(validate(b).message().find("right.distortion"), std::string::npos);
  b = c;
  b.rotation = {1, 0, 0, 0, 1, 0, 0, 0, -1};
  EXPECT_NE(validate(b).message().find("determinant"), std::string::npos);
  b = c;
  b.rotation = {1, 0.1, 0, 0, 1, 0, 0, 0, 1};
  EXPECT_NE(validate(b).message().find("orthonormal"), std::string::npos);
  b = c;
  b.translation_m = {0, 0, 0};
  EXPECT_NE(validate(b).message().find("translation"), std::string::npos);
  b = c;
  b.width = 0;
  EXPECT_NE(validate(b).message().find("image size"), std::string::npos);
}

}  // namespace
}  // namespace depthcue::stereo
