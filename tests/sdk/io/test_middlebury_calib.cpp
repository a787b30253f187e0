// Middlebury calib.txt reader (depthcue/io/middlebury_calib.h).
#include "depthcue/io/middlebury_calib.h"

#include <gtest/gtest.h>

#include "io_test_util.h"

namespace depthcue::io {
namespace {

// The MiddEval3 quarter-size Motorcycle calibration, verbatim.
const char* kMotorcycle =
    "cam0=[999.421 0 294.182; 0 999.421 252.932; 0 0 1]\n"
    "cam1=[999.421 0 326.96; 0 999.421 252.932; 0 0 1]\n"
    "doffs=32.778\n"
    "baseline=193.001\n"
    "width=741\n"
    "height=497\n"
    "ndisp=70\n"
    "isint=0\n"
    "vmin=7\n"
    "vmax=65\n"
    "dyavg=0.23\n"
    "dymax=0.379\n";

TEST(MiddleburyCalib, ParsesMotorcycle) {
  MiddleburyCalib c;
  ASSERT_TRUE(parse_middlebury_calib(kMotorcycle, "calib.txt", &c).is_ok());
  EXPECT_DOUBLE_EQ(c.focal_length_px, 999.421);
  EXPECT_DOUBLE_EQ(c.baseline_m, 0.193001);  // mm -> m
  EXPECT_DOUBLE_EQ(c.doffs_px, 32.778);
  EXPECT_EQ(c.width, 741);
  EXPECT_EQ(c.height, 497);
  EXPECT_EQ(c.ndisp, 70);
  const CameraModel cam = c.camera();
  EXPECT_FLOAT_EQ(cam.focal_length_px, 999.421f);
  EXPECT_FLOAT_EQ(cam.baseline_m, 0.193001f);
  EXPECT_TRUE(cam.calibrated);
  // Z = f B / (d + doffs): at d = 40 px, Z = 999.421 * 0.193001 / 72.778 = 2.6504 m.
  EXPECT_NEAR(c.disparity_at(999.421 * 0.193001 / 72.778), 40.0, 1e-9);
}

TEST(MiddleburyCalib, ReadsTheRealFile) {
  const std::string p = test::shared_stereo_file("middlebury2014/Motorcycle/calib.txt");
  if (p.empty()) GTEST_SKIP() << "shared stereo data not on this machine";
  MiddleburyCalib c;
  ASSERT_TRUE(read_middlebury_calib(p, &c).is_ok());
  EXPECT_DOUBLE_EQ(c.focal_length_px, 999.421);
  EXPECT_DOUBLE_EQ(c.baseline_m, 0.193001);
  EXPECT_DOUBLE_EQ(c.doffs_px, 32.778);
}

TEST(MiddleburyCalib, DoffsFromThePrincipalPointsWhenAbsent) {
  MiddleburyCalib c;
  ASSERT_TRUE(parse_middlebury_calib("cam0=[1000 0 300; 0 1000 200; 0 0 1]\r\n"
                                     "cam1=[1000 0 310.5; 0 1000 200; 0 0 1]\r\n"
                                     "baseline=100\r\n",
                                     "c", &c)
                  .is_ok());
  EXPECT_DOUBLE_EQ(c.doffs_px, 10.5);
  ASSERT_TRUE(parse_middlebury_calib("cam0=[1000 0 300; 0 1000 200; 0 0 1]\nbaseline=100\n", "c", &c).is_ok());
  EXPECT_DOUBLE_EQ(c.doffs_px, 0.0);
  EXPECT_EQ(c.width, 0);
}

struct BadCalib {
  const char* name;
  const char* text;
  const char* expect;
};
class MiddleburyCalibBad : public ::testing::TestWithParam<BadCalib> {};

TEST_P(MiddleburyCalibBad, FailsNamingFileAndKey) {
  test::ScratchDir dir;
  const std::string p = dir.file(std::string(GetParam().name) + ".txt");
  test::write_bytes(p, GetParam().text);
  MiddleburyCalib c;
  const Status s = read_middlebury_calib(p, &c);
  EXPECT_EQ(s.code(), StatusCode::kBadFormat) << s.to_string();
  EXPECT_NE(s.message().find(p), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(GetParam().expect), std::string::npos) << s.message();
}

INSTANTIATE_TEST_SUITE_P(
    Cases, MiddleburyCalibBad,
    ::testing::Values(
        BadCalib{"empty", "", "cam0"},
        BadCalib{"no_baseline", "cam0=[1 0 0; 0 1 0; 0 0 1]\n", "baseline"},
        BadCalib{"bad_matrix", "cam0=[1 0 0; 0 1 0]\nbaseline=1\n", ":1: cam0"},
        BadCalib{"matrix_text", "cam0=[a 0 0; 0 1 0; 0 0 1]\nbaseline=1\n", "cam0"},
        BadCalib{"zero_focal", "cam0=[0 0 0; 0 0 0; 0 0 1]\nbaseline=1\n", "focal length"},
        BadCalib{"negative_baseline", "cam0=[1 0 0; 0 1 0; 0 0 1]\nbaseline=-3\n", ":2: baseline"},
        BadCalib{"text_doffs", "cam0=[1 0 0; 0 1 0; 0 0 1]\nbaseline=1\ndoffs=abc\n", "doffs"},
        BadCalib{"no_equals", "cam0=[1 0 0; 0 1 0; 0 0 1]\nbaseline 1\n", ":2: expected key=value"},
        BadCalib{"twice", "baseline=1\ncam0=[1 0 0; 0 1 0; 0 0 1]\nbaseline=2\n", "twice"},
        BadCalib{"bad_width", "cam0=[1 0 0; 0 1 0; 0 0 1]\nbaseline=1\nwidth=-4\n", "width"}),
    [](const auto& tp) { return std::string(tp.param.name); });

TEST(MiddleburyCalib, MissingFileIsNotFound) {
  test::ScratchDir dir;
  MiddleburyCalib c;
  const Status s = read_middlebury_calib(dir.file("calib.txt"), &c);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("calib.txt"), std::string::npos);
}

}  // namespace
}  // namespace depthcue::io
