// read_calibration_file: the three formats, detected from the file (files written
// to a temporary folder, plus the real Middlebury 2014 calib.txt of the shared
// data set where it is present), and its errors naming the file and the key.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "depthcue/stereo/calibration_cv.h"
#include "depthcue/stereo/calibration_file.h"

namespace depthcue::stereo {
namespace {

class CalibrationFile : public ::testing::Test {
 protected:
  void SetUp() override {
    char t[] = "/tmp/depthcue-calib.XXXXXX";
    ASSERT_NE(nullptr, ::mkdtemp(t));
    dir_ = t;
  }
  void TearDown() override {
    for (const auto& f : files_) ::unlink(f.c_str());
    ::rmdir(dir_.c_str());
  }
  std::string write(const std::string& name, const std::string& text) {
    const std::string path = dir_ + "/" + name;
    std::ofstream(path, std::ios::binary) << text;
    files_.push_back(path);
    return path;
  }
  std::string dir_;
  std::vector<std::string> files_;
};

const char* kMiddlebury =
    "cam0=[999.421 0 294.182; 0 999.421 252.932; 0 0 1]\n"
    "cam1=[999.421 0 326.96; 0 999.421 252.932; 0 0 1]\n"
    "doffs=32.778\nbaseline=193.001\nwidth=741\nheight=497\nndisp=70\n";

// The raw and rectified keys of KITTI's calib_cam_to_cam.txt for the colour pair.
const char* kKittiRaw =
    "calib_time: 09-Jan-2012 13:57:47\n"
    "S_02: 1.392000e+03 5.120000e+02\n"
    "K_02: 9.597910e+02 0.000000e+00 6.960217e+02 0.000000e+00 9.569251e+02 2.241806e+02 0.0 0.0 1.0\n"
    "D_02: -3.691481e-01 1.968681e-01 1.353473e-03 5.677587e-04 -6.770705e-02\n"
    "R_02: 9.999758e-01 -5.267463e-03 -4.552439e-03 5.251945e-03 9.999804e-01 -3.413835e-03 "
    "4.570332e-03 3.389843e-03 9.999838e-01\n"
    "T_02: 5.956621e-02 2.900141e-04 2.577209e-03\n"
    "S_rect_02: 1.242000e+03 3.750000e+02\n"
    "P_rect_02: 7.215377e+02 0.000000e+00 6.095593e+02 4.485728e+01 0.000000e+00 7.215377e+02 "
    "1.728540e+02 2.163791e-01 0.0 0.0 1.0 2.745884e-03\n"
    "S_03: 1.392000e+03 5.120000e+02\n"
    "K_03: 9.037596e+02 0.000000e+00 6.957519e+02 0.000000e+00 9.019653e+02 2.242509e+02 0.0 0.0 1.0\n"
    "D_03: -3.639558e-01 1.788651e-01 6.029694e-04 -3.922424e-04 -5.382460e-02\n"
    "R_03: 9.995599e-01 1.699522e-02 -2.431313e-02 -1.704422e-02 9.998531e-01 -1.809756e-03 "
    "2.427880e-02 2.223358e-03 9.997028e-01\n"
    "T_03: -4.731050e-01 5.551470e-03 -5.250882e-03\n"
    "S_rect_03: 1.242000e+03 3.750000e+02\n"
    "P_rect_03: 7.215377e+02 0.000000e+00 6.095593e+02 -3.395242e+02 0.000000e+00 7.215377e+02 "
    "1.728540e+02 2.199936e+00 0.0 0.0 1.0 2.729905e-03\n";

const char* kKittiRectifiedOnly =
    "S_rect_02: 1.242000e+03 3.750000e+02\n"
    "P_rect_02: 7.215377e+02 0 6.095593e+02 4.485728e+01 0 7.215377e+02 1.728540e+02 2.163791e-01 0 0 1 2.745884e-03\n"
    "S_rect_03: 1.242000e+03 3.750000e+02\n"
    "P_rect_03: 7.215377e+02 0 6.095593e+02 -3.395242e+02 0 7.215377e+02 1.728540e+02 2.199936e+00 0 0 1 2.729905e-03\n";

TEST_F(CalibrationFile, MiddleburyIsRectified) {
  const std::string path = write("calib.txt", kMiddlebury);
  CalibrationFormat f;
  ASSERT_TRUE(detect_calibration_format(path, &f).is_ok());
  EXPECT_EQ(CalibrationFormat::kMiddlebury, f);
  StereoCalibration c;
  ASSERT_TRUE(read_calibration_file(path, &c).is_ok());
  EXPECT_TRUE(c.rectified);
  EXPECT_EQ(741, c.width);
  EXPECT_EQ(497, c.height);
  EXPECT_NEAR(0.193001, c.baseline_m(), 1e-12);
  EXPECT_EQ(path, c.source);
}

TEST_F(CalibrationFile, TheRealMotorcycleCalibTxt) {
  const std::string path = "/work/shared/data/stereo/middlebury2014/Motorcycle/calib.txt";
  if (::access(path.c_str(), R_OK) != 0) GTEST_SKIP() << path << " is not on this machine";
  StereoCalibration c;
  ASSERT_TRUE(read_calibration_file(path, &c).is_ok());
  EXPECT_TRUE(c.rectified);
  EXPECT_EQ(741, c.width);
  EXPECT_DOUBLE_EQ(999.421, c.focal_length_px());
  EXPECT_NEAR(32.778, c.disparity_offset_px(), 1e-9);
}

TEST_F(CalibrationFile, KittiReadsTheRawPairForTheDeviceToRectify) {
  const std::string path = write("calib_cam_to_cam.txt", kKittiRaw);
  CalibrationFormat f;
  ASSERT_TRUE(detect_calibration_format(path, &f).is_ok());
  EXPECT_EQ(CalibrationFormat::kKitti, f);
  StereoCalibration c;
  ASSERT_TRUE(read_calibration_file(path, &c).is_ok());
  EXPECT_FALSE(c.rectified);
  EXPECT_EQ(1392, c.width);
  EXPECT_EQ(512, c.height);
  EXPECT_DOUBLE_EQ(959.791, c.left.fx);
  EXPECT_DOUBLE_EQ(903.7596, c.right.fx);
  ASSERT_EQ(5u, c.left.distortion.size());
  EXPECT_DOUBLE_EQ(-0.3691481, c.left.distortion[0]);
  // The pair's T is the difference of the two cameras' offsets from camera 0:
  // about 0.53 m to the left.
  EXPECT_NEAR(0.533, c.baseline_m(), 0.005);
  EXPECT_LT(c.translation_m[0], -0.5);
  EXPECT_TRUE(validate(c).is_ok());
}

TEST_F(CalibrationFile, KittiWithOnlyTheRectifiedProjectionsIsRectified) {
  StereoCalibration c;
  ASSERT_TRUE(read_calibration_file(write("calib_rect.txt", kKittiRectifiedOnly), &c).is_ok());
  EXPECT_TRUE(c.rectified);
  EXPECT_EQ(1242, c.width);
  EXPECT_EQ(375, c.height);
  EXPECT_NEAR((44.85728 + 339.5242) / 721.5377, c.baseline_m(), 1e-9);
}

TEST_F(CalibrationFile, KittiGreyPairWhenThereIsNoColourCamera) {
  std::string grey = kKittiRaw;
  for (auto [from, to] : {std::pair<std::string, std::string>{"_02:", "_00:"}, {"_03:", "_01:"}})
    for (auto p = grey.find(from); p != std::string::npos; p = grey.find(from)) grey.replace(p, from.size(), to);
  StereoCalibration c;
  ASSERT_TRUE(read_calibration_file(write("grey.txt", grey), &c).is_ok());
  EXPECT_FALSE(c.rectified);
  EXPECT_DOUBLE_EQ(959.791, c.left.fx);
}

TEST_F(CalibrationFile, OpenCvFileStorageByExtensionAndByContent) {
  StereoCalibration raw;
  ASSERT_TRUE(read_calibration_file(write("k.txt", kKittiRaw), &raw).is_ok());
  const std::string yml = dir_ + "/rig.yml";
  if (!reads_opencv_calibration_files()) {
    // A build without OpenCV: the YAML is refused by name, never misread.
    write("rig.yml", "%YAML:1.0\nM1: 1\n");
    StereoCalibration c;
    Status s = read_calibration_file(yml, &c);
    EXPECT_EQ(StatusCode::kUnavailable, s.code());
    EXPECT_NE(std::string::npos, s.message().find(yml)) << s.message();
    return;
  }
#if defined(DEPTHCUE_TEST_WITH_OPENCV)
  ASSERT_TRUE(write_opencv_calibration(yml, raw).is_ok());
  files_.push_back(yml);
  CalibrationFormat f;
  ASSERT_TRUE(detect_calibration_format(yml, &f).is_ok());
  EXPECT_EQ(CalibrationFormat::kOpenCv, f);
  StereoCalibration c;
  ASSERT_TRUE(read_calibration_file(yml, &c).is_ok());
  EXPECT_FALSE(c.rectified);
  EXPECT_EQ(raw.width, c.width);
  EXPECT_DOUBLE_EQ(raw.left.fx, c.left.fx);
  EXPECT_EQ(raw.left.distortion, c.left.distortion);
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(raw.rotation[i], c.rotation[i], 1e-12);
  EXPECT_EQ(yml, c.source);
  // The same YAML under another name is still recognised by its first line.
  std::ifstream in(yml);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string renamed = write("rig.calibration", text);
  ASSERT_TRUE(detect_calibration_format(renamed, &f).is_ok());
  EXPECT_EQ(CalibrationFormat::kOpenCv, f);
  EXPECT_TRUE(read_calibration_file(renamed, &c).is_ok());
  // A FileStorage without the translation names the key.
  const std::string no_t = write("no_t.yml", text.substr(0, text.find("T:")));
  Status s = read_calibration_file(no_t, &c);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_NE(std::string::npos, s.message().find("missing key T")) << s.message();
  EXPECT_NE(std::string::npos, s.message().find(no_t)) << s.message();
#else
  ADD_FAILURE() << "the library reads OpenCV calibration files, but this test was built without OpenCV";
#endif
}

TEST_F(CalibrationFile, AFifoOrADeviceIsRefusedAtOnceAndASymlinkIsFollowed) {
  // A FIFO nobody writes would block the reader (OpenCV's too) forever.
  const std::string fifo = dir_ + "/calib.yml";
  ASSERT_EQ(0, ::mkfifo(fifo.c_str(), 0600));
  files_.push_back(fifo);
  StereoCalibration c;
  Status s = read_calibration_file(fifo, &c);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code()) << s.to_string();
  EXPECT_NE(std::string::npos, s.message().find(fifo)) << s.message();
  s = read_calibration_file("/dev/zero", &c);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code()) << s.to_string();
  // A symlink to a regular calibration file reads as the file.
  const std::string real = write("calib.txt", kMiddlebury);
  const std::string link = dir_ + "/link.txt";
  ASSERT_EQ(0, ::symlink(real.c_str(), link.c_str()));
  files_.push_back(link);
  EXPECT_TRUE(read_calibration_file(link, &c).is_ok());
}

TEST_F(CalibrationFile, ErrorsNameTheFileAndTheKey) {
  StereoCalibration c;
  // Missing key, in each text format.
  std::string kitti = kKittiRaw;
  kitti.erase(kitti.find("D_03:"), kitti.find("R_03:") - kitti.find("D_03:"));
  const std::string k = write("missing.txt", kitti);
  Status s = read_calibration_file(k, &c);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_NE(std::string::npos, s.message().find(k)) << s.message();
  EXPECT_NE(std::string::npos, s.message().find("D_03")) << s.message();
  std::string mb = kMiddlebury;
  mb.erase(mb.find("baseline"), mb.find("width") - mb.find("baseline"));
  const std::string m = write("mb.txt", mb);
  s = read_calibration_file(m, &c);
  EXPECT_NE(std::string::npos, s.message().find(m + ": missing key baseline")) << s.message();
  // A value that does not parse, with its line.
  std::string nan = kMiddlebury;
  nan.replace(nan.find("999.421"), 7, "nan");
  s = read_calibration_file(write("nan.txt", nan), &c);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_NE(std::string::npos, s.message().find("line 1: cam0")) << s.message();
  // A size of 0x0 is refused by validation.
  std::string zero = kMiddlebury;
  zero.replace(zero.find("width=741"), 9, "width=0");
  s = read_calibration_file(write("zero.txt", zero), &c);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_NE(std::string::npos, s.message().find("image size")) << s.message();
  // Not a calibration at all, binary bytes included.
  const std::string junk = write("junk.txt", std::string("\x89PNG\r\n\x1a\n\0\0\xff\xfe", 12));
  s = read_calibration_file(junk, &c);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_EQ(0u, s.message().find(junk + ": not a calibration file")) << s.message();
  EXPECT_EQ(StatusCode::kBadFormat, read_calibration_file(write("empty.txt", ""), &c).code());
  // Absent, a folder, no path.
  EXPECT_EQ(StatusCode::kNotFound, read_calibration_file(dir_ + "/absent.txt", &c).code());
  EXPECT_FALSE(read_calibration_file(dir_, &c).is_ok());
  EXPECT_EQ(StatusCode::kInvalidArgument, read_calibration_file("", &c).code());
  // Nothing was written on failure.
  c = StereoCalibration{};
  (void)read_calibration_file(junk, &c);
  EXPECT_EQ(0, c.width);
}

TEST(CalibrationFormatNames, AreStable) {
  EXPECT_STREQ("opencv", to_string(CalibrationFormat::kOpenCv));
  EXPECT_STREQ("kitti", to_string(CalibrationFormat::kKitti));
  EXPECT_STREQ("middlebury", to_string(CalibrationFormat::kMiddlebury));
}

}  // namespace
}  // namespace depthcue::stereo
