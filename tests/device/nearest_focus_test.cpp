// Focus mode nearest through the whole device, as a client sees it: depthcued's
// frame loop on the synthetic street with the pushed box (its ground truth as the
// disparity, the CPU pipeline), set over the protocol with the host SDK; every
// frame header says where it is focused and why, the statistics too, and while the
// box rests the focus is within 5 % of the box's front face.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

#include "depthcue/device/service.h"
#include "depthcue/host/device.h"
#include "depthcue/sim/street_scene.h"

namespace depthcue::testing {
namespace {

using std::chrono::milliseconds;

constexpr int kW = 320, kH = 180;
constexpr double kFps = 15;

TEST(NearestFocusService, FollowsThePushedBoxAndSaysWhereAndWhy) {
  device::ServiceOptions o;
  o.listen = "tcp://127.0.0.1:0";
  o.discovery_port = -1;
  o.backend = Backend::kCpu;
  o.stereo = "none";  // the scene's exact disparity: this test is about the loop, not the matcher
  o.source = "synthetic";
  o.source_options.width = kW;
  o.source_options.height = kH;
  o.source_options.fps = kFps;
  o.source_options.pushed_box = true;
  Status s;
  auto svc = device::Service::create(o, nullptr, &s);
  ASSERT_TRUE(svc) << s.to_string();
  ASSERT_TRUE(svc->start());
  auto dev = host::Device::connect(svc->endpoint().uri(), host::ConnectOptions{}, &s);
  ASSERT_TRUE(dev) << s.to_string();
  protocol::SubscribeOptions so;
  so.codec = protocol::Codec::kRaw;
  so.queue_depth = 4;
  auto sub = dev->subscribe(so, &s, 8);
  ASSERT_TRUE(sub) << s.to_string();
  auto next = [&] {
    host::Frame f;
    if (!sub->next(&f, milliseconds(20000))) throw std::runtime_error("no frame within 20 s");
    return f;
  };

  // By hand first: the header says so, with the distance and its disparity.
  host::Frame f = next();
  for (int i = 0; i < 400 && f.meta.plain; ++i) f = next();
  ASSERT_FALSE(f.meta.plain);
  ASSERT_TRUE(f.meta.focus.known);
  EXPECT_EQ(FocusReason::kManual, f.meta.focus.reason);
  EXPECT_FLOAT_EQ(5.0f, f.meta.focus.distance_m);
  const sim::StreetSceneConfig sc = [] {
    sim::StreetSceneConfig c;
    c.width = kW;
    c.height = kH;
    c.fps = kFps;
    c.box.enabled = true;
    return c;
  }();
  const sim::StreetScene scene(sc);  // the camera's twin: where the box is in each frame
  const float fb = scene.focal_length_px() * sc.baseline_m;
  EXPECT_NEAR(fb / 5.0f, f.meta.focus.disparity_px, 1e-3f);

  std::uint64_t gen = 0;
  ASSERT_TRUE(dev->set_focus_nearest().is_ok());
  protocol::DeviceConfig cfg;
  ASSERT_TRUE(dev->get_config(&cfg, &gen).is_ok());
  ASSERT_EQ(FocusMode::kNearest, cfg.params.focus_mode);

  // Frames until the box has rested at 3 m for a second (scene time = sequence / fps).
  const auto& box = sc.box;
  const double rest_far = box.start_s + box.slide_s + 1.0, push = box.start_s + box.slide_s + box.hold_s;
  const double rest_near = push + box.push_s + 1.0;
  int checked_far = 0, checked_near = 0, nearest_frames = 0;
  for (int i = 0; i < 2000; ++i) {
    f = next();
    const double t = static_cast<double>(f.meta.capture_sequence) / kFps;
    if (f.meta.config_generation < gen || f.meta.plain) continue;
    ASSERT_TRUE(f.meta.focus.known);
    const auto& fs = f.meta.focus;
    EXPECT_NE(FocusReason::kManual, fs.reason) << t;
    EXPECT_NEAR(fb / fs.distance_m, fs.disparity_px, 1e-3f * fs.disparity_px) << t;
    nearest_frames += fs.reason == FocusReason::kNearestObstacle;
    const bool at_rest = (t >= rest_far && t < push) || t >= rest_near;
    if (at_rest) {
      const double z = scene.box(static_cast<std::int64_t>(f.meta.capture_sequence)).front_depth_m;
      EXPECT_NEAR(z, fs.distance_m, 0.05 * z) << "at " << t << " s: " << fs.describe();
      EXPECT_EQ(FocusReason::kNearestObstacle, fs.reason) << t;
      EXPECT_TRUE(fs.ground_found) << t;
      EXPECT_NEAR(z, fs.obstacle_distance_m, 0.05 * z) << t;
      (t < push ? checked_far : checked_near)++;
    }
    if (t >= rest_near + 0.5 && checked_near >= 3) break;
  }
  EXPECT_GE(checked_far, 3) << "frames checked while the box rested at 7 m";
  EXPECT_GE(checked_near, 3) << "frames checked while it rested at 3 m";
  EXPECT_GT(nearest_frames, 0);
  // The statistics say it too.
  const protocol::Statistics st = svc->statistics();
  ASSERT_TRUE(st.focus.known);
  EXPECT_EQ(FocusReason::kNearestObstacle, st.focus.reason);
  EXPECT_NEAR(scene.box(1000).front_depth_m, st.focus.distance_m, 0.05 * scene.box(1000).front_depth_m);
  protocol::FocusStatus where;
  Params settings;
  ASSERT_TRUE(dev->get_focus(&where, &settings).is_ok());
  EXPECT_EQ(FocusMode::kNearest, settings.focus_mode);
  EXPECT_TRUE(where.known);

  // Back to a distance by hand: the next frames say manual again.
  ASSERT_TRUE(dev->set_focus_distance_m(2.0f).is_ok());
  bool manual = false;
  for (int i = 0; i < 100 && !manual; ++i) {
    f = next();
    manual = f.meta.focus.reason == FocusReason::kManual && f.meta.focus.distance_m == 2.0f;
  }
  EXPECT_TRUE(manual);
  sub.reset();
  dev.reset();
  svc->stop();
}

TEST(NearestFocusService, ABadRoiIsRefusedNamingTheFieldAndChangesNothing) {
  device::ServiceOptions o;
  o.listen = "tcp://127.0.0.1:0";
  o.discovery_port = -1;
  o.backend = Backend::kCpu;
  o.stereo = "none";
  o.source = "synthetic";
  o.source_options.width = kW;
  o.source_options.height = kH;
  Status s;
  auto svc = device::Service::create(o, nullptr, &s);
  ASSERT_TRUE(svc) << s.to_string();
  ASSERT_TRUE(svc->start());
  auto dev = host::Device::connect(svc->endpoint().uri(), host::ConnectOptions{}, &s);
  ASSERT_TRUE(dev) << s.to_string();
  const float nan = std::nanf("");
  const struct {
    FocusRoi roi;
    const char* says;
  } cases[] = {
      {{-0.1f, 0.5f, 0.5f, 0.5f}, "focus.roi.x = -0.1 is out of range [0, 1]"},
      {{0.6f, 0.5f, 0.5f, 0.5f}, "focus.roi.w = 0.5 is out of range (0, 0.4]: x + w must not exceed 1"},
      {{0.25f, 0.5f, 0.0f, 0.5f}, "focus.roi.w = 0 is out of range (0, 1]"},
      {{0.25f, 0.5f, 0.5f, nan}, "focus.roi.h = nan is out of range (0, 1]"},
  };
  for (const auto& c : cases) {
    const Status r = dev->set_focus_nearest(c.roi);
    EXPECT_EQ(StatusCode::kInvalidArgument, r.code());
    EXPECT_NE(std::string::npos, r.message().find(c.says)) << r.message();
  }
  protocol::DeviceConfig after;
  ASSERT_TRUE(dev->get_config(&after).is_ok());
  EXPECT_EQ(FocusMode::kDistance, after.params.focus_mode) << "a refused update changed the mode";
  EXPECT_FLOAT_EQ(FocusRoi{}.w, after.params.focus_roi.w);
  dev.reset();
  svc->stop();
}

}  // namespace
}  // namespace depthcue::testing
