// Focus mode nearest through the whole device, as a client sees it: depthcued's
// frame loop on the synthetic street with the pushed box (its ground truth as the
// disparity, the CPU pipeline), set over the protocol with the host SDK; every
// frame header says where it is focused and why, the statistics too, and while the
// box rests the focus is within 5 % of the box's front face.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <stdexcept>

#include "depthcue/capture/frame_source.h"
#include "depthcue/device/service.h"
#include "depthcue/host/device.h"
#include "depthcue/sim/street_scene.h"

namespace depthcue::testing {
namespace {

using std::chrono::milliseconds;

constexpr int kW = 320, kH = 180;
constexpr double kFps = 15;

sim::StreetSceneConfig box_scene() {
  sim::StreetSceneConfig c;
  c.width = kW;
  c.height = kH;
  c.fps = kFps;
  c.box.enabled = true;
  // A shorter run than the scene's defaults (1 s, 2 s, 2 s, 3 s): each rest still
  // leaves half a second (7 frames) after the focus has had 1 s to settle.
  c.box.start_s = 0.2f;
  c.box.slide_s = 1.0f;
  c.box.hold_s = 1.5f;
  c.box.push_s = 1.5f;
  return c;
}

/// The street with the pushed box, whose clock is the frames the test has seen, not
/// the wall clock: the box waits at its start until the test starts the scene, and
/// once the test has received a frame, the next is made only after the test has
/// received the one two before it (and at most at the camera's rate), so none is
/// dropped at capture. The synthetic source keeps the wall clock's pace instead;
/// where the device is slow (a sanitizer build on a loaded machine: the frame
/// processor took 9 s to start under TSan, a frame hundreds of ms) the box had moved
/// and rested before the first enhanced frame, or between two of them.
class LockstepBoxStreet final : public capture::FrameSource {
 public:
  LockstepBoxStreet() : scene_(box_scene()) {}

  capture::SourceInfo info() const override {
    capture::SourceInfo i;
    i.kind = "synthetic";
    i.description = "synthetic street scene with the pushed box, one frame per frame received (test)";
    i.width = kW;
    i.height = kH;
    i.nominal_fps = kFps;
    i.stereo = true;
    i.ground_truth = true;
    CameraModel cam;
    cam.focal_length_px = scene_.focal_length_px();
    cam.baseline_m = scene_.config().baseline_m;
    cam.calibrated = true;
    i.calibration = cam;
    return i;
  }
  Status start() override {
    scene_.prepare();
    return Status::ok();
  }
  Status next(capture::CapturedFrame& f, milliseconds timeout) override {
    std::uint64_t seq = 0, first = 0;
    {
      std::unique_lock<std::mutex> lock(mu_);
      const auto until = std::chrono::steady_clock::now() + timeout;
      // Allowed by the frames received, and not before the camera's period has passed.
      const bool allowed =
          cv_.wait_until(lock, until, [&] { return interrupted_ || !gated_ || made_ < allowed_; });
      // Before the scene starts, only a few frames a second: they wait for the frame
      // processor (seconds in a sanitizer build), and those before it are plain.
      const double fps = first_scene_frame_ == UINT64_MAX ? kWaitingFps : kFps;
      const auto due = last_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                   std::chrono::duration<double>(1.0 / fps));
      if (allowed && !interrupted_) cv_.wait_until(lock, std::min(due, until), [&] { return interrupted_; });
      if (interrupted_) {
        interrupted_ = false;
        return {StatusCode::kAborted, "interrupted"};
      }
      if (!allowed || std::chrono::steady_clock::now() < due) return {StatusCode::kTimeout, "no frame allowed yet"};
      seq = made_++;
      first = first_scene_frame_;
      last_ = std::chrono::steady_clock::now();
    }
    f.capture_time_unix_ns = capture::unix_now_ns();
    f.capture_steady_ns = capture::steady_now_ns();
    frame_.left = std::move(f.left);
    frame_.right = std::move(f.right);
    frame_.ground_truth = std::move(f.ground_truth);
    scene_.render(seq >= first ? static_cast<std::int64_t>(seq - first) : 0, frame_);
    f.left = std::move(frame_.left);
    f.right = std::move(frame_.right);
    f.ground_truth = std::move(frame_.ground_truth);
    f.sequence = seq;
    return Status::ok();
  }
  void interrupt() override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      interrupted_ = true;
    }
    cv_.notify_all();
  }
  void stop() override {}

  /// The test received the frame of sequence `seq`: the next ones may be made, two
  /// at most in the frame loop at a time (one processed, one waiting: none dropped).
  void received(std::uint64_t seq) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      gated_ = true;
      allowed_ = std::max(allowed_, seq + 3);
    }
    cv_.notify_all();
  }
  std::string made() {
    std::lock_guard<std::mutex> lock(mu_);
    return std::to_string(made_) + " (allowed " + std::to_string(allowed_) + ")";
  }
  /// The box starts with the next frame made (scene time 0); the sequence of that frame.
  std::uint64_t start_scene() {
    std::lock_guard<std::mutex> lock(mu_);
    first_scene_frame_ = made_;
    return made_;
  }

 private:
  static constexpr double kWaitingFps = 4;
  const sim::StreetScene scene_;
  sim::StereoFrame frame_;  // the capture thread's
  std::mutex mu_;
  std::condition_variable cv_;
  // Until the test has received a frame (frames made before it subscribed go
  // nowhere) the camera keeps its own pace; then frames made, and allowed to be.
  bool gated_ = false;
  std::uint64_t made_ = 0, allowed_ = 0;
  std::uint64_t first_scene_frame_ = UINT64_MAX;
  std::chrono::steady_clock::time_point last_{};
  bool interrupted_ = false;
};

TEST(NearestFocusService, FollowsThePushedBoxAndSaysWhereAndWhy) {
  device::ServiceOptions o;
  o.listen = "tcp://127.0.0.1:0";
  o.discovery_port = -1;
  o.backend = Backend::kCpu;
  o.stereo = "none";  // the scene's exact disparity: this test is about the loop, not the matcher
  // The source waits for the test, however long a frame takes: not a lost camera.
  o.frame_loop.lost_after = std::chrono::minutes(10);
  auto street = std::make_unique<LockstepBoxStreet>();
  LockstepBoxStreet* const camera = street.get();
  Status s;
  auto svc = device::Service::create(o, std::move(street), &s);
  ASSERT_TRUE(svc) << s.to_string();
  ASSERT_TRUE(svc->start());
  auto dev = host::Device::connect(svc->endpoint().uri(), host::ConnectOptions{}, &s);
  ASSERT_TRUE(dev) << s.to_string();
  protocol::SubscribeOptions so;
  so.codec = protocol::Codec::kRaw;
  so.queue_depth = 4;
  auto sub = dev->subscribe(so, &s, 8);
  ASSERT_TRUE(sub) << s.to_string();
  // Every frame the source makes comes here (one at a time); the limit only guards
  // against a hang.
  auto next = [&] {
    host::Frame f;
    if (!sub->next(&f, milliseconds(120000)))
      throw std::runtime_error("no frame within 120 s; the camera made " + camera->made() + " frames");
    camera->received(f.meta.capture_sequence);
    return f;
  };

  // By hand first: the header says so, with the distance and its disparity. The
  // plain pictures come (at most at the camera's rate) until the processor is made.
  host::Frame f = next();
  for (int i = 0; i < 10000 && f.meta.plain; ++i) f = next();
  ASSERT_FALSE(f.meta.plain);
  ASSERT_TRUE(f.meta.focus.known);
  EXPECT_EQ(FocusReason::kManual, f.meta.focus.reason);
  EXPECT_FLOAT_EQ(5.0f, f.meta.focus.distance_m);
  const sim::StreetSceneConfig sc = box_scene();
  const sim::StreetScene scene(sc);  // the camera's twin: where the box is in each frame
  const float fb = scene.focal_length_px() * sc.baseline_m;
  EXPECT_NEAR(fb / 5.0f, f.meta.focus.disparity_px, 1e-3f);

  std::uint64_t gen = 0;
  ASSERT_TRUE(dev->set_focus_nearest().is_ok());
  protocol::DeviceConfig cfg;
  ASSERT_TRUE(dev->get_config(&cfg, &gen).is_ok());
  ASSERT_EQ(FocusMode::kNearest, cfg.params.focus_mode);
  // The box starts moving now (scene time 0 at frame `first`).
  const std::uint64_t first = camera->start_scene();

  // Frames until the box has rested at 3 m for a second (scene time: frames since `first` / fps).
  const auto& box = sc.box;
  const double rest_far = box.start_s + box.slide_s + 1.0, push = box.start_s + box.slide_s + box.hold_s;
  const double rest_near = push + box.push_s + 1.0;
  int checked_far = 0, checked_near = 0, nearest_frames = 0;
  for (int i = 0; i < 2000; ++i) {
    f = next();
    if (f.meta.capture_sequence < first) continue;
    const std::int64_t index = static_cast<std::int64_t>(f.meta.capture_sequence - first);
    const double t = static_cast<double>(index) / kFps;
    if (f.meta.config_generation < gen || f.meta.plain) continue;
    ASSERT_TRUE(f.meta.focus.known);
    const auto& fs = f.meta.focus;
    EXPECT_NE(FocusReason::kManual, fs.reason) << t;
    EXPECT_NEAR(fb / fs.distance_m, fs.disparity_px, 1e-3f * fs.disparity_px) << t;
    nearest_frames += fs.reason == FocusReason::kNearestObstacle;
    const bool at_rest = (t >= rest_far && t < push) || t >= rest_near;
    if (at_rest) {
      const double z = scene.box(index).front_depth_m;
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
