// The synthetic capture backend's unrectified mode (device/capture/sim): what it
// says about itself, the calibration file it writes, the frames it delivers, and
// the refusals. (Here rather than in tests/device: it needs only the capture
// backends, not the service.)
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "depthcue/capture/frame_source.h"
#include "depthcue/sim/unrectified_scene.h"
#include "depthcue/stereo/calibration_cv.h"
#include "depthcue/stereo/rectification_cv.h"
#include "unrectified_helpers.h"

namespace depthcue::device {
namespace {

using std::chrono::milliseconds;

bool exists(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0;
}

capture::SourceOptions unrectified_options(int w, int h) {
  capture::SourceOptions o;
  o.width = w;
  o.height = h;
  o.fps = 200;
  o.unrectified = true;
  return o;
}

TEST(UnrectifiedSource, WritesItsCalibrationAndDeliversRawFramesWithRectifiedGroundTruth) {
  const char* t = std::getenv("TMPDIR");
  const std::string path =
      std::string(t && *t ? t : "/tmp") + "/depthcue-test-source-" + std::to_string(::getpid()) + ".yml";
  capture::SourceOptions o = unrectified_options(640, 360);
  o.calibration_out = path;
  Status s;
  {
    auto src = capture::FrameSourceRegistry::instance().create("synthetic", o, &s);
    ASSERT_TRUE(src) << s.message();
    const capture::SourceInfo i = src->info();
    EXPECT_FALSE(i.rectified);
    EXPECT_EQ(i.calibration_file, path);
    EXPECT_TRUE(i.ground_truth);
    EXPECT_NE(i.description.find("unrectified"), std::string::npos) << i.description;
    ASSERT_TRUE(exists(path));

    // The file undoes the geometry: its rectification at the device's alpha is the
    // pair SourceInfo::calibration describes.
    stereo::StereoCalibration cal;
    ASSERT_TRUE(stereo::read_opencv_calibration(path, &cal).is_ok());
    EXPECT_FALSE(cal.rectified);
    EXPECT_EQ(cal.width, 640);
    EXPECT_EQ(cal.height, 360);
    stereo::RectificationMaps maps;
    ASSERT_TRUE(stereo::compute_rectification(cal, capture::kDeviceRectifyAlpha, &maps).is_ok());
    ASSERT_TRUE(i.calibration.has_value());
    EXPECT_TRUE(i.calibration->calibrated);
    EXPECT_EQ(i.calibration->focal_length_px, maps.camera_model().focal_length_px);
    EXPECT_EQ(i.calibration->baseline_m, maps.camera_model().baseline_m);

    // The frames are the unrectified scene's, bit for bit.
    ASSERT_TRUE(src->start().is_ok());
    capture::CapturedFrame f;
    ASSERT_TRUE(src->next(f, milliseconds(5000)).is_ok());
    sim::StreetSceneConfig c;
    c.width = 640;
    c.height = 360;
    c.fps = 200;
    sim::UnrectifiedStreetScene scene(c);
    sim::UnrectifiedFrame expect;
    scene.render(static_cast<std::int64_t>(f.sequence), expect);
    EXPECT_TRUE(sim::same_bytes(f.left, expect.left));
    EXPECT_TRUE(sim::same_bytes(f.right, expect.right));
    EXPECT_TRUE(sim::same_bytes(f.ground_truth, expect.ground_truth));
    // The ground truth fits the frames once they are rectified with the file.
    sim::UnrectifiedFrame got;
    got.left = std::move(f.left);
    got.right = std::move(f.right);
    const sim::test_unrectified::RectifiedPair rect = sim::test_unrectified::rectify(got, maps);
    const double err = sim::test_unrectified::warp_error(rect.left, rect.right, f.ground_truth,
                                                         sim::test_unrectified::nonoccluded(f.ground_truth), 0.0f);
    const double err_off = sim::test_unrectified::warp_error(
        rect.left, rect.right, f.ground_truth, sim::test_unrectified::nonoccluded(f.ground_truth), 1.0f);
    EXPECT_LT(err, 2.5);
    EXPECT_GT(err_off, 1.5 * err);
    src->stop();
  }
  // A file the caller named stays.
  EXPECT_TRUE(exists(path));
  std::remove(path.c_str());
}

TEST(UnrectifiedSource, DefaultCalibrationFileIsATempFileNamedAfterThePid) {
  Status s;
  std::string path;
  {
    auto src = capture::FrameSourceRegistry::instance().create("synthetic", unrectified_options(320, 180), &s);
    ASSERT_TRUE(src) << s.message();
    path = src->info().calibration_file;
    EXPECT_NE(path.find(std::to_string(::getpid())), std::string::npos) << path;
    EXPECT_TRUE(exists(path));
    stereo::StereoCalibration cal;
    EXPECT_TRUE(stereo::read_opencv_calibration(path, &cal).is_ok());
    // A second source in the same process gets a file of its own.
    auto other = capture::FrameSourceRegistry::instance().create("synthetic", unrectified_options(480, 270), &s);
    ASSERT_TRUE(other) << s.message();
    EXPECT_NE(other->info().calibration_file, path);
  }
  // A temporary file goes with its source.
  EXPECT_FALSE(exists(path));
}

TEST(UnrectifiedSource, PlainSyntheticIsRectified) {
  capture::SourceOptions o;
  o.width = 320;
  o.height = 180;
  Status s;
  auto src = capture::FrameSourceRegistry::instance().create("synthetic", o, &s);
  ASSERT_TRUE(src) << s.message();
  EXPECT_TRUE(src->info().rectified);
  EXPECT_TRUE(src->info().calibration_file.empty());
}

TEST(UnrectifiedSource, RefusalsNameTheOption) {
  Status s;
  // calibration_out without the mode.
  capture::SourceOptions o;
  o.width = 320;
  o.height = 180;
  o.calibration_out = "/tmp/x.yml";
  EXPECT_FALSE(capture::FrameSourceRegistry::instance().create("synthetic", o, &s));
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("calibration_out"), std::string::npos) << s.message();
  // A file that cannot be written.
  o = unrectified_options(320, 180);
  o.calibration_out = "/nonexistent-folder-of-depthcue/calib.yml";
  EXPECT_FALSE(capture::FrameSourceRegistry::instance().create("synthetic", o, &s));
  EXPECT_NE(s.message().find("calibration_out"), std::string::npos) << s.message();
  // Replay has no unrectified mode (refused before the folder is even looked at).
  EXPECT_FALSE(capture::FrameSourceRegistry::instance().create("replay:/nonexistent", unrectified_options(320, 180), &s));
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("unrectified"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace depthcue::device
