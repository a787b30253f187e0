// The host SDK's picture watch: frozen, late and stalled. First its rules on
// frames made up here (no clock, no threads: every case exact), then the three
// malfunctions injected into a real in-process depthcued on loopback and seen
// through the SDK's event callback: a camera that repeats one frame (frozen), a
// slow encoder (late), and an encoder that stops (stalled, raised by the
// watchdog while no frame arrives). Waits are liveness bounds, never timing claims.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <vector>

#include "service_fixture.h"

#include "depthcue/host/device.h"
#include "depthcue/host/picture_watch.h"

extern "C" int depthcue_c_api_events_test(const char* uri, char* why, size_t why_len);

namespace depthcue::testing {
namespace {

using Kind = protocol::Event::Kind;
constexpr std::int64_t kMs = 1'000'000;

protocol::FrameMeta frame(std::uint64_t seq, std::uint64_t hash, std::int64_t exposure_ns, bool stale = false) {
  protocol::FrameMeta m;
  m.capture_sequence = seq;
  m.content_hash = hash;
  m.capture_time_unix_ns = exposure_ns;
  m.stale = stale;
  return m;
}

int count(const std::vector<protocol::Event>& ev, Kind k, bool raised) {
  int n = 0;
  for (const auto& e : ev) n += e.kind == k && e.raised == raised;
  return n;
}

// --- the rules ---------------------------------------------------------------------

TEST(PictureWatch, FrozenNeedsTheFramesAndTheTimeThenClearsOnANewPicture) {
  host::PictureWatchOptions o;  // 3 frames spanning 500 ms
  host::PictureWatch w(o, 7, protocol::StreamKind::kEnhanced, 0, 0);
  std::vector<protocol::Event> ev;
  // 30 fps, the same picture: raised at the first frame that is both the third
  // and 500 ms after the first of the run (frame 15 at 500 ms).
  int raised_at = -1;
  for (int i = 0; i < 30; ++i) {
    const std::int64_t t = i * 100 * kMs / 3;
    w.on_frame(frame(i, 42, t), 10 * kMs, t, t, &ev);
    if (raised_at < 0 && count(ev, Kind::kFrozen, true) == 1) raised_at = i;
  }
  EXPECT_EQ(15, raised_at);
  ASSERT_EQ(1, count(ev, Kind::kFrozen, true)) << "raised once per episode";
  EXPECT_EQ(7u, ev[0].subscription_id);
  EXPECT_GE(ev[0].duration_ms, 500.0);
  EXPECT_TRUE(w.frozen());
  w.on_frame(frame(30, 43, 1000 * kMs), 10 * kMs, 1000 * kMs, 1000 * kMs, &ev);
  EXPECT_EQ(1, count(ev, Kind::kFrozen, false));
  EXPECT_FALSE(w.frozen());

  // Slow frames: the time is there at once, the third frame is what counts.
  host::PictureWatch slow(o, 1, protocol::StreamKind::kEnhanced, 1, 0);
  ev.clear();
  slow.on_frame(frame(0, 5, 0), 0, 0, 0, &ev);
  slow.on_frame(frame(1, 5, 1000 * kMs), 0, 0, 1000 * kMs, &ev);
  EXPECT_EQ(0, count(ev, Kind::kFrozen, true));
  slow.on_frame(frame(2, 5, 2000 * kMs), 0, 0, 2000 * kMs, &ev);
  EXPECT_EQ(1, count(ev, Kind::kFrozen, true));
}

TEST(PictureWatch, StaleAndUnhashedFramesAreNeverFrozen) {
  host::PictureWatchOptions o;
  o.frozen_after = std::chrono::milliseconds(0);
  host::PictureWatch w(o, 1, protocol::StreamKind::kEnhanced, 0, 0);
  std::vector<protocol::Event> ev;
  // The device repeats its last good frame, marked stale, while the camera is lost.
  for (int i = 0; i < 10; ++i) w.on_frame(frame(5, 42, 0, true), 0, 0, i * kMs, &ev);
  // A device that does not hash (content_hash 0).
  for (int i = 0; i < 10; ++i) w.on_frame(frame(i, 0, i * 33 * kMs), 0, 0, i * kMs, &ev);
  EXPECT_TRUE(ev.empty());
  // Live frames that change: never.
  for (int i = 0; i < 10; ++i) w.on_frame(frame(i, 100 + i, i * 33 * kMs), 0, 0, i * kMs, &ev);
  EXPECT_TRUE(ev.empty());
}

TEST(PictureWatch, LateAboveTheLimitClearedAfterFramesOnTime) {
  host::PictureWatchOptions o;  // 200 ms, cleared after 3 on time
  host::PictureWatch w(o, 1, protocol::StreamKind::kEnhanced, 0, 0);
  std::vector<protocol::Event> ev;
  int seq = 0;
  auto at = [&](std::int64_t age_ms) { w.on_frame(frame(seq, 1000 + seq, 0), age_ms * kMs, 0, seq * kMs, &ev), ++seq; };
  at(50);
  at(200);  // at the limit: on time
  EXPECT_TRUE(ev.empty());
  at(201);
  ASSERT_EQ(1, count(ev, Kind::kLate, true));
  EXPECT_NEAR(201.0, ev.back().duration_ms, 1e-6);
  at(300);
  at(20);
  at(20);
  at(250);  // late again before three on time: no new event, the run starts over
  at(20);
  at(20);
  EXPECT_EQ(1, count(ev, Kind::kLate, true));
  EXPECT_EQ(0, count(ev, Kind::kLate, false));
  at(20);
  EXPECT_EQ(1, count(ev, Kind::kLate, false));
  EXPECT_FALSE(w.late());
  // A stale frame is old by design: not late.
  w.on_frame(frame(1, 1, 0, true), 5000 * kMs, 0, 100 * kMs, &ev);
  EXPECT_FALSE(w.late());
}

TEST(PictureWatch, StalledByTheWatchdogWithoutAFrameClearedByTheNext) {
  host::PictureWatchOptions o;  // 500 ms
  host::PictureWatch w(o, 3, protocol::StreamKind::kRawLeft, 0, 0);
  std::vector<protocol::Event> ev;
  w.check(0, 500 * kMs, "", &ev);
  EXPECT_TRUE(ev.empty()) << "at the limit: not yet";
  w.check(0, 501 * kMs, "the connection is reconnecting", &ev);
  ASSERT_EQ(1, count(ev, Kind::kStalled, true));
  EXPECT_EQ(protocol::StreamKind::kRawLeft, ev[0].stream);
  EXPECT_NE(std::string::npos, ev[0].text.find("reconnecting"));
  w.check(0, 900 * kMs, "", &ev);
  EXPECT_EQ(1, count(ev, Kind::kStalled, true)) << "raised once";
  // A stale frame does not end a stall; a live one does.
  w.on_frame(frame(9, 9, 0, true), 0, 0, 950 * kMs, &ev);
  EXPECT_TRUE(w.stalled());
  w.on_frame(frame(10, 10, 0), 0, 0, 1000 * kMs, &ev);
  EXPECT_EQ(1, count(ev, Kind::kStalled, false));
  EXPECT_NEAR(1000.0, ev.back().duration_ms, 1e-6);
  // A subscription limited to 1 frame/s gets three of its intervals.
  host::PictureWatch slow(o, 4, protocol::StreamKind::kEnhanced, 1.0f, 0);
  EXPECT_EQ(3000 * kMs, slow.stall_limit_ns());
  ev.clear();
  slow.check(0, 2000 * kMs, "", &ev);
  EXPECT_TRUE(ev.empty());
}

TEST(PictureWatch, OptionsAreValidatedNamingTheField) {
  host::PictureWatchOptions o;
  EXPECT_TRUE(host::validate(o).is_ok());
  o.frozen_frames = 1;
  Status s = host::validate(o);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_NE(std::string::npos, s.message().find("picture_watch.frozen_frames = 1")) << s.message();
  o = {};
  o.late_after = std::chrono::milliseconds(-1);
  EXPECT_NE(std::string::npos, host::validate(o).message().find("late_after_ms")) << host::validate(o).message();
  o = {};
  o.frozen_frames = 0;
  o.late_after = o.stalled_after = std::chrono::milliseconds(0);
  EXPECT_TRUE(host::validate(o).is_ok()) << "every check off";
}

TEST(DeviceClock, TheSmallestDelayIsTheOffsetWhateverTheClocks) {
  // The device's clock 3.2 s behind the host's; records take 0.3 to 40 ms to arrive.
  const std::int64_t offset = 3200 * kMs;
  host::DeviceClockEstimator c;
  EXPECT_FALSE(c.known());
  const std::int64_t delays[] = {40 * kMs, 12 * kMs, 300'000, 25 * kMs, 7 * kMs};
  std::int64_t t = 1'700'000'000'000'000'000;
  for (std::int64_t d : delays) {
    c.sample(t, t + offset + d, t);
    t += 33 * kMs;
  }
  ASSERT_TRUE(c.known());
  EXPECT_EQ(offset + 300'000, c.offset_ns());
  // A clock ahead of the host's: a negative offset, found the same way.
  host::DeviceClockEstimator ahead;
  ahead.sample(t, t - 5000 * kMs + 2 * kMs, 0);
  ahead.sample(t + kMs, t + kMs - 5000 * kMs + kMs, kMs);
  EXPECT_EQ(-5000 * kMs + kMs, ahead.offset_ns());
  // The window forgets: after two windows only the new samples count (a drift).
  host::DeviceClockEstimator drift;
  const std::int64_t d0 = 1'700'000'000'000'000'000;
  drift.sample(d0, d0 + 10 * kMs, 0);
  drift.sample(d0, d0 + 50 * kMs, host::DeviceClockEstimator::kWindowNs + 1);
  EXPECT_EQ(10 * kMs, drift.offset_ns()) << "the previous window still counts";
  drift.sample(d0, d0 + 60 * kMs, 2 * host::DeviceClockEstimator::kWindowNs + 2);
  EXPECT_EQ(50 * kMs, drift.offset_ns());
  // A device that does not stamp (0) gives no sample.
  drift.reset();
  drift.sample(0, 5 * kMs, 0);
  EXPECT_FALSE(drift.known());
}

// --- against a real device ---------------------------------------------------------

// A camera that repeats one frame while told to: its sequence numbers and
// timestamps go on, the picture stays the one it had when the repeat began.
class RepeatingSource final : public capture::FrameSource {
 public:
  RepeatingSource(std::unique_ptr<capture::FrameSource> inner, std::shared_ptr<std::atomic<bool>> repeat)
      : inner_(std::move(inner)), repeat_(std::move(repeat)) {}
  capture::SourceInfo info() const override { return inner_->info(); }
  Status start() override { return inner_->start(); }
  void interrupt() override { inner_->interrupt(); }
  void stop() override { inner_->stop(); }
  Status next(capture::CapturedFrame& f, std::chrono::milliseconds timeout) override {
    Status s = inner_->next(f, timeout);
    if (!s.is_ok()) return s;
    if (!repeat_->load()) {
      holding_ = false;
      return s;
    }
    if (!holding_) {
      copy(f.left, &held_left_);
      copy(f.right, &held_right_);
      holding_ = true;
    } else {
      copy(held_left_, &f.left);
      copy(held_right_, &f.right);
    }
    return s;
  }

 private:
  static void copy(const ImageU8& from, ImageU8* to) {
    to->resize(from.width(), from.height(), from.channels());
    for (int y = 0; y < from.height(); ++y)
      std::memcpy(to->row(y), from.row(y), static_cast<std::size_t>(from.width()) * from.channels());
  }
  std::unique_ptr<capture::FrameSource> inner_;
  std::shared_ptr<std::atomic<bool>> repeat_;
  bool holding_ = false;
  ImageU8 held_left_, held_right_;
};

struct EventLog {
  std::mutex mu;
  std::vector<protocol::Event> events;
  std::vector<std::uint64_t> received_at;  // the subscription's frame count when each event came
  const host::Subscription* sub = nullptr;  // set and cleared through watch(), under mu
  // The events come on the SDK's callback thread from the moment the callback is set,
  // so the subscription they count against is handed over under the lock too.
  void watch(const host::Subscription* s) {
    std::lock_guard<std::mutex> lock(mu);
    sub = s;
  }
  void add(const protocol::Event& e) {
    std::lock_guard<std::mutex> lock(mu);
    events.push_back(e);
    received_at.push_back(sub ? sub->received() : 0);
  }
  int count(Kind k, bool raised) {
    std::lock_guard<std::mutex> lock(mu);
    int n = 0;
    for (const auto& e : events) n += e.kind == k && e.raised == raised;
    return n;
  }
  // The first such event after `skip` of them.
  protocol::Event first(Kind k, bool raised, std::uint64_t* received = nullptr, int skip = 0) {
    std::lock_guard<std::mutex> lock(mu);
    for (std::size_t i = 0; i < events.size(); ++i)
      if (events[i].kind == k && events[i].raised == raised && skip-- == 0) {
        if (received) *received = received_at[i];
        return events[i];
      }
    return {};
  }
};

struct Watched {
  std::unique_ptr<TestService> svc;
  std::unique_ptr<host::Device> dev;
  std::unique_ptr<host::Subscription> sub;
  EventLog log;

  Watched(ServiceConfig c, const host::PictureWatchOptions& limits) {
    svc = TestService::start(std::move(c));
    if (!svc) throw std::runtime_error("no service");
    host::ConnectOptions o;
    o.client_name = "picture-watch-test";
    o.picture_watch = limits;
    Status s;
    dev = host::Device::connect(svc->uri, o, &s);
    if (!dev) throw std::runtime_error(s.to_string());
    dev->set_event_callback([this](const protocol::Event& e) { log.add(e); });
    protocol::SubscribeOptions so;
    so.codec = protocol::Codec::kRaw;
    sub = dev->subscribe(so, &s, 4);
    if (!sub) throw std::runtime_error(s.to_string());
    log.watch(sub.get());
  }
  ~Watched() {
    log.watch(nullptr);
    sub.reset();
    dev.reset();
  }
  // Reads frames (the queue must keep moving) until `pred` or the limit.
  bool until(const std::function<bool()>& pred, milliseconds limit = milliseconds(20000)) {
    const auto end = std::chrono::steady_clock::now() + limit;
    host::Frame f;
    while (std::chrono::steady_clock::now() < end) {
      if (pred()) return true;
      sub->next(&f, milliseconds(20));
    }
    return pred();
  }
};

ServiceConfig moving_pattern() {
  ServiceConfig c;
  c.width = 96;
  c.height = 64;
  c.fps = 30;
  c.still = false;  // a live camera: every frame differs
  return c;
}

TEST(PictureWatchDevice, ACameraThatRepeatsOneFrameIsFrozenAndComesBack) {
  auto repeat = std::make_shared<std::atomic<bool>>(false);
  ServiceConfig c = moving_pattern();
  capture::TestPatternConfig tp;
  tp.width = c.width;
  tp.height = c.height;
  tp.fps = c.fps;
  c.source = std::make_unique<RepeatingSource>(std::make_unique<capture::TestPatternSource>(tp), repeat);
  // The default frozen limits (3 frames, 500 ms): the test pattern's box eases in and
  // out, and stands still at each end for up to 9 frames (267 ms at 30 fps), as
  // a real scene may stand still for a moment.
  host::PictureWatchOptions limits;
  limits.late_after = milliseconds(0);     // not about latency on a busy machine
  limits.stalled_after = milliseconds(0);
  Watched w(std::move(c), limits);

  // Live: the hash follows the picture, and nothing is frozen.
  host::Frame f;
  std::set<std::uint64_t> hashes;
  for (int i = 0; i < 45; ++i) {
    ASSERT_TRUE(w.sub->next(&f, milliseconds(10000)));
    EXPECT_NE(0u, f.meta.content_hash);
    hashes.insert(f.meta.content_hash);
  }
  EXPECT_GT(hashes.size(), 10u) << "a moving picture";
  EXPECT_EQ(0, w.log.count(Kind::kFrozen, true));

  repeat->store(true);
  ASSERT_TRUE(w.until([&] { return w.log.count(Kind::kFrozen, true) == 1; })) << "no frozen event";
  const protocol::Event e = w.log.first(Kind::kFrozen, true);
  EXPECT_EQ(w.sub->id(), e.subscription_id);
  EXPECT_EQ(protocol::StreamKind::kEnhanced, e.stream);
  EXPECT_GE(e.duration_ms, 500.0);
  EXPECT_EQ(0u, e.event_sequence) << "raised by the SDK, not the device";
  EXPECT_TRUE(w.sub->frozen());
  // The frames still come, each with the held picture's hash and a new number.
  ASSERT_TRUE(w.sub->next(&f, milliseconds(10000)));
  host::Frame g;
  ASSERT_TRUE(w.sub->next(&g, milliseconds(10000)));
  EXPECT_EQ(f.meta.content_hash, g.meta.content_hash);
  EXPECT_GT(g.meta.capture_sequence, f.meta.capture_sequence);

  repeat->store(false);
  ASSERT_TRUE(w.until([&] { return w.log.count(Kind::kFrozen, false) == 1; })) << "frozen never cleared";
  EXPECT_FALSE(w.sub->frozen());
  EXPECT_EQ(1, w.log.count(Kind::kFrozen, true));
}

TEST(PictureWatchDevice, ASlowEncoderMakesFramesLate) {
  host::PictureWatchOptions limits;
  limits.frozen_frames = 0;
  limits.stalled_after = milliseconds(0);  // 1.6 s a frame is not a stall here
  // Late above 800 ms, not the default 200: in a sanitizer build on a busy machine the
  // pipeline alone takes frames past 200 ms, and they would never be on time again.
  limits.late_after = milliseconds(800);
  Watched w(moving_pattern(), limits);
  host::Frame f;
  ASSERT_TRUE(w.sub->next(&f, milliseconds(10000)));
  w.svc->svc->inject_delays(milliseconds(0), milliseconds(1600));
  ASSERT_TRUE(w.until([&] { return w.log.count(Kind::kLate, true) == 1; })) << "no late event";
  const protocol::Event e = w.log.first(Kind::kLate, true);
  EXPECT_GT(e.duration_ms, 800.0);
  EXPECT_NE(std::string::npos, e.text.find("after its exposure")) << e.text;
  EXPECT_TRUE(w.sub->late());
  w.svc->svc->inject_delays(milliseconds(0), milliseconds(0));
  ASSERT_TRUE(w.until([&] { return w.log.count(Kind::kLate, false) == 1; })) << "late never cleared";
  // On loopback the clocks agree: the estimated offset is the smallest transport
  // time of a record header, far below the limit.
  ASSERT_TRUE(w.sub->next(&f, milliseconds(10000)));
  EXPECT_LT(std::abs(f.device_clock_offset_ns), 50 * kMs);
  EXPECT_LE(f.age_ms(), f.end_to_end_ms() + 50.0);
}

TEST(PictureWatchDevice, FramesThatStopAreStalledBeforeAnyFrameComes) {
  host::PictureWatchOptions limits;
  limits.frozen_frames = 0;
  limits.late_after = milliseconds(0);
  limits.stalled_after = milliseconds(300);
  Watched w(moving_pattern(), limits);
  host::Frame f;
  ASSERT_TRUE(w.sub->next(&f, milliseconds(10000)));
  // Where frames come slowly (a sanitizer build, a busy machine), the start may
  // already have been stalled and cleared: count the events from a flowing stream.
  ASSERT_TRUE(w.until([&] { return !w.sub->stalled(); }));
  const int raised_before = w.log.count(Kind::kStalled, true);
  const int cleared_before = w.log.count(Kind::kStalled, false);
  ASSERT_EQ(raised_before, cleared_before);
  // The encoder stops for 4 s: no frame, and the watchdog says so meanwhile.
  w.svc->svc->inject_delays(milliseconds(0), milliseconds(4000));
  ASSERT_TRUE(w.until([&] { return w.log.count(Kind::kStalled, true) > raised_before; })) << "no stalled event";
  std::uint64_t at_raise = 0;
  const protocol::Event e = w.log.first(Kind::kStalled, true, &at_raise, raised_before);
  EXPECT_GT(e.duration_ms, 300.0);
  EXPECT_TRUE(w.sub->stalled());
  w.svc->svc->inject_delays(milliseconds(0), milliseconds(0));
  ASSERT_TRUE(w.until([&] { return w.log.count(Kind::kStalled, false) > cleared_before; })) << "stalled never cleared";
  std::uint64_t at_clear = 0;
  w.log.first(Kind::kStalled, false, &at_clear, cleared_before);
  EXPECT_GT(at_clear, at_raise) << "raised without a frame, cleared by one";
  EXPECT_FALSE(w.sub->stalled());
}

TEST(PictureWatchDevice, BadLimitsAreRefusedAtConnectAndLater) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  host::ConnectOptions o;
  o.picture_watch.late_clear_frames = 0;
  Status s;
  EXPECT_FALSE(host::Device::connect(t->uri, o, &s));
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_NE(std::string::npos, s.message().find("late_clear_frames")) << s.message();
  auto dev = host::Device::connect(t->uri, {}, &s);
  ASSERT_TRUE(dev) << s.to_string();
  host::PictureWatchOptions bad;
  bad.stalled_after = milliseconds(-5);
  EXPECT_EQ(StatusCode::kInvalidArgument, dev->set_picture_watch(bad).code());
  EXPECT_EQ(milliseconds(500), dev->picture_watch().stalled_after) << "a refused change changes nothing";
}

// The C ABI: the events, the limits and the new frame fields, from C (the still
// test pattern of the default service is a frozen picture).
TEST(PictureWatchDevice, EventsFromC) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  char why[512] = "";
  EXPECT_EQ(0, depthcue_c_api_events_test(t->uri.c_str(), why, sizeof why)) << why;
}

}  // namespace
}  // namespace depthcue::testing
