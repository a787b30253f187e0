// The frame loop as a client sees it, over real loopback sockets with the host
// SDK: the cold-start plain picture and its switch to enhanced frames, the
// fall-back to the plain picture after a processing fault and the recovery
// (on the host path here; on the GPU path too where a GPU is usable), and the
// pipelined loop's ordering and bounds under a processor slower than the camera.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <future>
#include <mutex>
#include <thread>
#include <vector>

#include "depthcue/device/frame_processor.h"
#include "depthcue/device/service.h"
#include "depthcue/capture/test_pattern_source.h"
#include "depthcue/host/device.h"

namespace depthcue::testing {
namespace {

using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;

bool eventually(const std::function<bool()>& pred, milliseconds limit) {
  const auto until = Clock::now() + limit;
  while (Clock::now() < until) {
    if (pred()) return true;
    std::this_thread::sleep_for(milliseconds(10));
  }
  return pred();
}

// A processor that forwards to a real one, optionally slower than the camera.
class SlowProcessor final : public device::FrameProcessor {
 public:
  SlowProcessor(std::unique_ptr<device::FrameProcessor> inner, milliseconds delay)
      : inner_(std::move(inner)), delay_(delay) {}
  const char* kind() const override { return inner_->kind(); }
  const char* backend() const override { return inner_->backend(); }
  const char* matcher() const override { return inner_->matcher(); }
  bool uses_gpu() const override { return inner_->uses_gpu(); }
  Status prepare(const device::FrameGeometry& g) override { return inner_->prepare(g); }
  const device::FrameGeometry& geometry() const override { return inner_->geometry(); }
  void pin(const void* d, std::size_t n) override { inner_->pin(d, n); }
  void inject_fault() override { inner_->inject_fault(); }
  Status process(const device::FrameWork& w, device::FrameResult* out,
                 std::vector<protocol::StageTiming>* stages) override {
    std::this_thread::sleep_for(delay_);
    return inner_->process(w, out, stages);
  }

 private:
  std::unique_ptr<device::FrameProcessor> inner_;
  milliseconds delay_;
};

struct Harness {
  std::unique_ptr<device::Service> svc;
  std::unique_ptr<host::Device> dev;
  std::unique_ptr<host::Subscription> sub;
  std::mutex mu;
  std::vector<protocol::Event> events;

  Harness(device::ServiceOptions o, capture::TestPatternConfig tp) {
    o.listen = "tcp://127.0.0.1:0";
    o.discovery_port = -1;
    Status s;
    svc = device::Service::create(o, std::make_unique<capture::TestPatternSource>(tp), &s);
    if (!svc) throw std::runtime_error(s.to_string());
    if (!(s = svc->start())) throw std::runtime_error(s.to_string());
    host::ConnectOptions co;
    co.client_name = "frame-loop-test";
    dev = host::Device::connect(svc->endpoint().uri(), co, &s);
    if (!dev) throw std::runtime_error(s.to_string());
    dev->set_event_callback([this](const protocol::Event& e) {
      std::lock_guard<std::mutex> lock(mu);
      events.push_back(e);
    });
    protocol::SubscribeOptions so;
    so.codec = protocol::Codec::kRaw;
    so.queue_depth = 4;
    sub = dev->subscribe(so, &s, 8);
    if (!sub) throw std::runtime_error(s.to_string());
  }
  ~Harness() {
    sub.reset();
    dev.reset();
    if (svc) svc->stop();
  }
  int count(protocol::Event::Kind k) {
    std::lock_guard<std::mutex> lock(mu);
    int n = 0;
    for (const auto& e : events) n += e.kind == k;
    return n;
  }
  host::Frame next() {
    host::Frame f;
    if (!sub->next(&f, milliseconds(20000))) throw std::runtime_error("no frame within 20 s");
    return f;
  }
};

device::ServiceOptions cpu_options() {
  device::ServiceOptions o;
  o.backend = Backend::kCpu;
  o.stereo = "none";
  return o;
}

capture::TestPatternConfig small_pattern(double fps = 30) {
  capture::TestPatternConfig tp;
  tp.width = 96;
  tp.height = 64;
  tp.fps = fps;
  return tp;
}

TEST(FrameLoop, ColdStartSendsThePlainPictureUntilTheProcessorIsReady) {
  std::promise<void> go;
  std::shared_future<void> released = go.get_future().share();
  device::ServiceOptions o = cpu_options();
  o.wrap_processors = [released](device::ProcessorFactory f) {
    auto inner = f.make;
    f.make = [inner, released](Status* why) {
      released.wait();  // the processor is "still starting" until the test says
      return inner(why);
    };
    return f;
  };
  Harness h(o, small_pattern());
  // The first picture does not wait for the enhancement: plain frames, marked so.
  for (int i = 0; i < 3; ++i) {
    host::Frame f = h.next();
    EXPECT_TRUE(f.meta.plain) << "frame " << i << " before the processor is ready";
    EXPECT_EQ(protocol::DisparitySource::kNone, f.meta.disparity_source);
  }
  protocol::Statistics st = h.svc->statistics();
  EXPECT_FALSE(st.enhanced_ready);
  EXPECT_GE(st.frames_plain, 3u);
  go.set_value();
  // Then enhanced frames, and no plain one after the first enhanced one.
  int plain_before = 0;
  host::Frame f = h.next();
  while (f.meta.plain && plain_before < 200) {
    ++plain_before;
    f = h.next();
  }
  ASSERT_FALSE(f.meta.plain) << "no enhanced frame after the processor was released";
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(h.next().meta.plain) << "a plain frame after the switch";
  EXPECT_TRUE(h.svc->statistics().enhanced_ready);
  EXPECT_EQ(protocol::DisparitySource::kGroundTruth, f.meta.disparity_source);
}

void fault_and_recover(device::ServiceOptions o, bool gpu) {
  capture::TestPatternConfig tp = small_pattern();
  tp.width = 320;  // wider than the default search range (128) for the GPU matcher
  tp.height = 96;
  Harness h(o, tp);
  // Enhanced frames first. How many plain ones come before depends on how long the
  // processor takes to start (seconds in a sanitizer build): bounded in time.
  host::Frame f = h.next();
  for (const auto end = Clock::now() + std::chrono::seconds(60); f.meta.plain && Clock::now() < end;) f = h.next();
  ASSERT_FALSE(f.meta.plain);
  h.svc->inject_processing_fault();
  // The picture never stops: plain frames while the processor is rebuilt, then
  // enhanced ones again.
  int plain = 0, after = 0;
  for (const auto end = Clock::now() + std::chrono::seconds(60); Clock::now() < end && after < 3;) {
    f = h.next();
    if (f.meta.plain) ++plain;
    else if (plain > 0) ++after;
  }
  EXPECT_GE(plain, 1) << "no plain frame after the fault";
  EXPECT_TRUE(eventually([&] { return h.count(protocol::Event::Kind::kProcessingFault) >= 1; }, milliseconds(5000)));
  EXPECT_EQ(gpu ? 1u : 0u, h.svc->statistics().gpu_faults);
  if (gpu && after < 3) {
    // The picture went on (plain frames); was the GPU refused to this process?
    std::lock_guard<std::mutex> lock(h.mu);
    for (const auto& e : h.events)
      if (e.kind == protocol::Event::Kind::kProcessingFault && e.text.find("busy or unavailable") != std::string::npos)
        GTEST_SKIP() << "fault reported and the plain picture kept (" << plain
                     << " plain frames), but this machine gives a faulted process no new CUDA context: " << e.text;
  }
  EXPECT_EQ(3, after) << "no enhanced frames after the recovery";
  EXPECT_EQ(1, h.count(protocol::Event::Kind::kProcessingFault));
  EXPECT_TRUE(
      eventually([&] { return h.count(protocol::Event::Kind::kProcessingRecovered) == 1; }, milliseconds(5000)));
  const protocol::Statistics st = h.svc->statistics();
  EXPECT_TRUE(st.enhanced_ready);
  EXPECT_GE(st.frames_plain, 1u);
  EXPECT_EQ(gpu ? 1u : 0u, st.gpu_recoveries);
  EXPECT_EQ(0u, st.frames_failed);
}

TEST(FrameLoop, AFaultFallsBackToThePlainPictureAndRecovers) { fault_and_recover(cpu_options(), false); }

TEST(FrameLoopGpu, AGpuFaultFallsBackToThePlainPictureAndRecovers) {
  device::ServiceOptions o;
  o.backend = Backend::kCuda;
  o.stereo = "cuda";
  device::ProcessorChoice c;
  c.backend = Backend::kCuda;
  c.stereo = "cuda";
  Status s;
  const device::ProcessorFactory f = device::make_processor_factory(c, &s);
  if (!f.make) GTEST_SKIP() << "no GPU path here: " << s.message();
  ASSERT_TRUE(f.reset_gpu) << "the GPU path must be resettable";
  fault_and_recover(o, true);
}

TEST(FrameLoop, ASlowProcessorDropsAtCaptureAndKeepsTheOrder) {
  device::ServiceOptions o = cpu_options();
  o.wrap_processors = [](device::ProcessorFactory f) {
    auto inner = f.make;
    f.make = [inner](Status* why) -> std::unique_ptr<device::FrameProcessor> {
      auto p = inner(why);
      if (!p) return nullptr;
      return std::make_unique<SlowProcessor>(std::move(p), milliseconds(40));
    };
    return f;
  };
  Harness h(o, small_pattern(100));  // the camera at 100 fps, processing at < 25
  host::Frame f = h.next();
  for (int i = 0; i < 200 && f.meta.plain; ++i) f = h.next();
  std::uint64_t last_out = f.meta.output_sequence, last_cap = f.meta.capture_sequence;
  int gaps = 0;
  for (int i = 0; i < 20; ++i) {
    f = h.next();
    EXPECT_EQ(last_out + 1, f.meta.output_sequence) << "every processed frame is sent, in order";
    EXPECT_GT(f.meta.capture_sequence, last_cap) << "frames never go backwards";
    gaps += f.meta.capture_sequence > last_cap + 1;
    last_out = f.meta.output_sequence;
    last_cap = f.meta.capture_sequence;
  }
  EXPECT_GT(gaps, 0) << "a camera 4x faster than processing must lose frames at capture";
  const protocol::Statistics st = h.svc->statistics();
  EXPECT_GT(st.frames_dropped_before_processing, 0u);
  // Bounded: what was captured is processed, dropped, or among the few in flight
  // (capture 1, ready 1, processing 1, waiting 1, encoding 1).
  const std::uint64_t accounted = st.frames_processed + st.frames_dropped_before_processing;
  EXPECT_LE(st.frames_captured, accounted + 5);
  EXPECT_GE(st.frames_captured + 1, accounted);
  // The header carries each stage, the rectify stage included (zero without a calibration).
  bool has_rectify = false;
  for (const auto& s : f.meta.stages) has_rectify = has_rectify || s.name == "rectify";
  EXPECT_TRUE(has_rectify);
  EXPECT_GT(f.meta.capture_time_unix_ns, 0);
}

// The device rectifies an unrectified camera with the calibration it installed:
// the matcher's bad-2.0 against the ground truth (the device's own sample) with the
// calibration, then without it (cleared: the raw pair goes to the matcher).
TEST(FrameLoop, RectifyingTheUnrectifiedCameraIsWhatMakesTheDepthRight) {
  device::ProcessorChoice c;
  c.backend = Backend::kCpu;
  c.stereo = "opencv";
  Status s;
  if (!device::make_processor_factory(c, &s).make) GTEST_SKIP() << "no opencv matcher here: " << s.message();
  device::ServiceOptions o;
  o.listen = "tcp://127.0.0.1:0";
  o.discovery_port = -1;
  o.backend = Backend::kCpu;
  o.stereo = "opencv";
  o.source = "synthetic";
  o.source_options.width = 480;
  o.source_options.height = 272;
  o.source_options.fps = 10;
  o.source_options.unrectified = true;
  o.frame_loop.quality_every = 1;
  auto svc = device::Service::create(o, nullptr, &s);
  if (!svc && s.code() == StatusCode::kUnavailable) GTEST_SKIP() << s.message();
  ASSERT_TRUE(svc) << s.to_string();
  ASSERT_TRUE(svc->start());
  // The waits below are for events (a quality sample, the calibration cleared, three
  // frames); their limits only guard against a hang: under TSan on a loaded machine
  // fewer than 3 frames came in the 60 s this test once allowed (the frame processor's
  // start, then OpenCV's SGBM and the instrumented pipeline at 480x272).
  const milliseconds hang_guard(300000);
  ASSERT_TRUE(eventually([&] { return svc->statistics().disparity_bad2_percent >= 0; }, hang_guard));
  protocol::Statistics st = svc->statistics();
  EXPECT_TRUE(st.rectifying);
  EXPECT_EQ("opencv", st.matcher);
  EXPECT_EQ(protocol::DisparitySource::kMatcher, st.disparity_source);
  const double rectified = st.disparity_bad2_percent;
  bool has_rectify = false;
  for (const auto& x : st.stages) has_rectify = has_rectify || (x.name == "rectify" && x.mean_ms > 0);
  EXPECT_TRUE(has_rectify) << "the rectify stage takes time with a calibration";

  host::ConnectOptions co;
  auto dev = host::Device::connect(svc->endpoint().uri(), co, &s);
  ASSERT_TRUE(dev) << s.to_string();
  ASSERT_TRUE(dev->clear_calibration());
  // Wait for samples of frames matched without rectification.
  ASSERT_TRUE(eventually([&] { return !svc->statistics().rectifying; }, hang_guard));
  const std::uint64_t at = svc->statistics().frames_processed;
  ASSERT_TRUE(eventually([&] { return svc->statistics().frames_processed >= at + 3; }, hang_guard));
  const double raw = svc->statistics().disparity_bad2_percent;
  std::printf("[ bad-2.0 ] 480x272 unrectified synthetic camera, opencv: rectified %.2f %%, raw %.2f %%\n",
              rectified, raw);
  // Measured 1.7 % and 73 % (docs/SIMULATION.md has the 960x540 numbers); wide margins.
  EXPECT_LT(rectified, 10.0);
  EXPECT_GT(raw, 40.0);
  dev.reset();
  svc->stop();
}

}  // namespace
}  // namespace depthcue::testing
