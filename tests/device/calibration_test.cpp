// The calibration on the device: check_calibration_fits (camera size, values, a
// usable rectification, no OpenCV), its persistence in the ConfigStore (a
// restart reads it back; reset keeps it; a saved one that does not fit is dropped
// alone), and depthcued's --calibration at start (ServiceOptions::calibration_file).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "depthcue/device/calibration_fit.h"
#include "depthcue/device/config_store.h"
#include "depthcue/protocol/adapter.h"
#include "service_fixture.h"

namespace depthcue::testing {
namespace {

using device::check_calibration_fits;

// A rectified pair for the 160x120 test pattern (Middlebury-like).
stereo::StereoCalibration rectified_160x120() {
  stereo::StereoCalibration c;
  c.width = 160;
  c.height = 120;
  c.left = {200, 200, 80, 60, {}};
  c.right = {200, 200, 84, 60, {}};
  c.translation_m = {-0.12, 0, 0};
  c.rectified = true;
  c.source = "calib.txt";
  return c;
}

// A raw pair with mild distortion and a small rotation, which the device rectifies.
stereo::StereoCalibration raw_160x120() {
  stereo::StereoCalibration c = rectified_160x120();
  c.rectified = false;
  c.left.distortion = {-0.05, 0.01, 0, 0, 0};
  c.right = {201, 201, 81, 61, {-0.05, 0.01, 0, 0, 0}};
  const double a = 0.01;
  c.rotation = {std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1};
  return c;
}

Status fits(const stereo::StereoCalibration& c, std::string* field) {
  return check_calibration_fits(c, 160, 120, field);
}

TEST(CalibrationFit, ARectifiedPairOfTheCamerasSizeFits) {
  std::string field = "stale";
  EXPECT_TRUE(fits(rectified_160x120(), &field).is_ok());
  EXPECT_TRUE(field.empty());
  // An unknown camera size is not checked.
  stereo::StereoCalibration big = rectified_160x120();
  big.width = 1280;
  EXPECT_TRUE(check_calibration_fits(big, 0, 0, &field).is_ok());
}

TEST(CalibrationFit, AnotherSizeIsRefusedNamingWidthOrHeight) {
  std::string field;
  stereo::StereoCalibration c = rectified_160x120();
  c.width = 640;
  Status s = fits(c, &field);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_EQ("calibration.width", field);
  EXPECT_NE(std::string::npos, s.message().find("160x120")) << s.message();
  c = rectified_160x120();
  c.height = 480;
  EXPECT_FALSE(fits(c, &field).is_ok());
  EXPECT_EQ("calibration.height", field);
  c.width = c.height = 0;
  EXPECT_FALSE(fits(c, &field).is_ok());
  EXPECT_EQ("calibration.width", field);
}

TEST(CalibrationFit, NonFiniteAndSingularValuesAreRefusedNamingTheField) {
  std::string field;
  stereo::StereoCalibration c = raw_160x120();
  c.left.fx = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(fits(c, &field).is_ok());
  EXPECT_EQ("calibration.left.fx", field);
  c = raw_160x120();
  c.right.distortion[1] = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(fits(c, &field).is_ok());
  EXPECT_EQ("calibration.right.distortion", field);
  c = raw_160x120();
  c.rotation.fill(0);  // singular
  EXPECT_FALSE(fits(c, &field).is_ok());
  EXPECT_EQ("calibration.rotation", field);
  c = raw_160x120();
  c.translation_m = {0, 0, 0};  // no baseline
  EXPECT_FALSE(fits(c, &field).is_ok());
  EXPECT_EQ("calibration.translation_m", field);
  // Cameras facing away from each other share no view.
  c = raw_160x120();
  c.rotation = {-1, 0, 0, 0, 1, 0, 0, 0, -1};
  Status s = fits(c, &field);
  EXPECT_FALSE(s.is_ok());
  EXPECT_EQ("calibration.rotation", field);
  EXPECT_NE(std::string::npos, s.message().find("180 degrees")) << s.message();
}

TEST(CalibrationFit, AnUnrectifiedPairNeedsAUsableRectification) {
  std::string field;
  if (!device::can_rectify()) {
    Status s = fits(raw_160x120(), &field);
    EXPECT_EQ(StatusCode::kUnavailable, s.code());
    EXPECT_EQ("calibration", field);
    EXPECT_NE(std::string::npos, s.message().find("cannot rectify")) << s.message();
    return;
  }
  EXPECT_TRUE(fits(raw_160x120(), &field).is_ok()) << field;
  // A wild distortion: the rectified view is made from a speck of the image.
  stereo::StereoCalibration c = raw_160x120();
  c.right.distortion = {50, 900, 0, 0, 0};
  Status s = fits(c, &field);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_EQ("calibration", field);
  EXPECT_NE(std::string::npos, s.message().find("degenerate")) << s.message();
}

TEST(CalibrationFit, TheCheckRemembersWhatFitted) {
  device::CalibrationFitCheck check(160, 120);
  std::string field;
  EXPECT_TRUE(check.check(rectified_160x120(), &field).is_ok());
  EXPECT_TRUE(check.check(rectified_160x120(), &field).is_ok());
  stereo::StereoCalibration other = rectified_160x120();
  other.width = 320;
  EXPECT_FALSE(check.check(other, &field).is_ok());
  EXPECT_EQ("calibration.width", field);
  EXPECT_TRUE(device::same_calibration(rectified_160x120(), rectified_160x120()));
  EXPECT_FALSE(device::same_calibration(rectified_160x120(), raw_160x120()));
}

Status install(device::ConfigStore& s, const std::optional<stereo::StereoCalibration>& c, std::string* field) {
  std::shared_ptr<const device::ConfigSnapshot> after;
  std::vector<std::string> changed;
  return s.update(
      [&c](const protocol::DeviceConfig& cur, protocol::DeviceConfig* next, std::string*) {
        *next = cur;
        next->calibration = c;
        return Status::ok();
      },
      nullptr, "test", &after, &changed, field);
}

TEST(CalibrationPersistence, ASavedCalibrationIsReadBackAfterARestart) {
  TempDir dir;
  const stereo::StereoCalibration cal = raw_160x120();
  {
    device::ConfigStore s(dir.path());
    s.load();
    std::string field;
    ASSERT_TRUE(install(s, cal, &field).is_ok()) << field;
    std::string path;
    std::uint64_t gen = 0;
    ASSERT_TRUE(s.save(&path, &gen).is_ok());
  }
  EXPECT_NE(std::string::npos, read_text(dir.file("config.json")).find("\"calibration\"")) << read_text(dir.file("config.json"));
  device::ConfigStore s2(dir.path());
  s2.load();
  const auto& got = s2.current()->config.calibration;
  ASSERT_TRUE(got.has_value()) << s2.origin();
  EXPECT_TRUE(device::same_calibration(cal, *got));
  EXPECT_EQ(cal.source, got->source);
  // reset keeps it: it belongs to the camera.
  std::shared_ptr<const device::ConfigSnapshot> after;
  ASSERT_TRUE(s2.reset("test", &after).is_ok());
  ASSERT_TRUE(after->config.calibration.has_value());
  // An update without a value removes it.
  std::string field;
  ASSERT_TRUE(install(s2, std::nullopt, &field).is_ok());
  EXPECT_FALSE(s2.current()->config.calibration.has_value());
}

TEST(CalibrationPersistence, ASavedCalibrationThatDoesNotFitIsDroppedAlone) {
  TempDir dir;
  {
    device::ConfigStore s(dir.path());
    s.load();
    std::string field;
    stereo::StereoCalibration other = rectified_160x120();
    other.width = 1280;
    other.height = 720;
    ASSERT_TRUE(install(s, other, &field).is_ok());
    std::shared_ptr<const device::ConfigSnapshot> after;
    std::vector<std::string> changed;
    ASSERT_TRUE(s.update(
                     [](const protocol::DeviceConfig& cur, protocol::DeviceConfig* next, std::string*) {
                       *next = cur;
                       next->params.focus_distance_m = 3.25f;
                       return Status::ok();
                     },
                     nullptr, "test", &after, &changed, &field)
                    .is_ok());
    ASSERT_TRUE(s.save(nullptr, nullptr).is_ok());
  }
  // This camera is 160x120.
  device::ConfigStore s(dir.path());
  device::CalibrationFitCheck fit(160, 120);
  s.set_validator([&fit](const protocol::DeviceConfig& c, std::string* field) {
    return c.calibration ? fit.check(*c.calibration, field) : Status::ok();
  });
  s.load();
  EXPECT_FALSE(s.current()->config.calibration.has_value());
  EXPECT_FLOAT_EQ(3.25f, s.current()->config.params.focus_distance_m);  // the rest is kept
  ASSERT_FALSE(s.load_warnings().empty());
  EXPECT_NE(std::string::npos, s.load_warnings().front().find("calibration.width")) << s.load_warnings().front();
  EXPECT_NE(std::string::npos, s.origin().find("calibration refused")) << s.origin();
}

const char* kCalib160 =
    "cam0=[200 0 80; 0 200 60; 0 0 1]\ncam1=[200 0 84; 0 200 60; 0 0 1]\ndoffs=4\nbaseline=120\n"
    "width=160\nheight=120\n";

TEST(CalibrationAtStart, TheCommandLinesFileIsInstalledAndChecked) {
  TempDir dir;
  write_text(dir.file("calib.txt"), kCalib160);
  ServiceConfig c;
  c.calibration_file = dir.file("calib.txt");
  auto t = TestService::start(std::move(c));
  ASSERT_TRUE(t);
  const auto& cal = t->svc->config().current()->config.calibration;
  ASSERT_TRUE(cal.has_value());
  EXPECT_TRUE(cal->rectified);
  EXPECT_EQ(dir.file("calib.txt"), cal->source);
  // The service's validator checks every later change against the camera.
  std::string field;
  stereo::StereoCalibration wrong = *cal;
  wrong.height = 121;
  Status s = install(t->svc->config(), wrong, &field);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_EQ("calibration.height", field);
}

TEST(CalibrationAtStart, ABadFileIsAStartErrorNamingTheFileAndField) {
  TempDir dir;
  write_text(dir.file("big.txt"), std::string(kCalib160).replace(std::string(kCalib160).find("width=160"), 9, "width=640"));
  write_text(dir.file("cut.txt"), "cam0=[200 0 80; 0 200 60; 0 0 1]\n");
  for (const auto& [file, says] : {std::pair<std::string, std::string>{"big.txt", "calibration.width"},
                                   {"cut.txt", "missing key cam1"},
                                   {"absent.txt", "absent.txt"}}) {
    device::ServiceOptions o;
    o.listen = "tcp://127.0.0.1:0";
    o.discovery_port = -1;
    o.backend = Backend::kCpu;
    o.calibration_file = dir.file(file);
    capture::TestPatternConfig tp;
    tp.width = 160;
    tp.height = 120;
    Status s;
    auto svc = device::Service::create(o, std::make_unique<capture::TestPatternSource>(tp), &s);
    EXPECT_FALSE(svc) << file;
    EXPECT_NE(std::string::npos, s.message().find(dir.file(file))) << s.message();
    EXPECT_NE(std::string::npos, s.message().find(says)) << s.message();
  }
}

}  // namespace
}  // namespace depthcue::testing
