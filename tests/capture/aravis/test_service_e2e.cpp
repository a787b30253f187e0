// End to end: the device service with `--source aravis:...` (the registry's
// "aravis" FrameSource, as depthcued builds it) on a fake GigE Vision camera
// over loopback, and the host SDK as its client: the raw left stream at the
// device's output is the camera's view bit for bit, enhanced frames flow, the
// camera's death is a camera_lost event (each stream: STALLED, then its last good
// frame once more, marked stale) and its return a camera_back event,
// after which frames flow again -- without restarting anything.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <memory>
#include <mutex>
#include <set>
#include <vector>

#include "depthcue/device/service.h"
#include "depthcue/host/device.h"
#include "fake_camera.h"
#include "loopback_env.h"
#include "loopback_util.h"

namespace depthcue::capture {
namespace {

using namespace testing_util;

struct EventLog {
  std::mutex mu;
  std::vector<protocol::Event> events;
  int count(protocol::Event::Kind k) {
    std::lock_guard<std::mutex> lock(mu);
    int n = 0;
    for (const auto& e : events) n += e.kind == k;
    return n;
  }
  // How many subscriptions got a stream-state event of this kind.
  std::size_t subscriptions_in(protocol::StreamStateKind state) {
    std::lock_guard<std::mutex> lock(mu);
    std::set<std::uint32_t> ids;
    for (const auto& e : events)
      if (e.kind == protocol::Event::Kind::kStreamState && e.state == state) ids.insert(e.subscription_id);
    return ids.size();
  }
};

// The device service on `source` (loopback TCP, CPU backend, no discovery) and an
// SDK client logging every event. Stops the service when destroyed.
struct ServiceAndClient {
  std::unique_ptr<device::Service> svc;
  std::unique_ptr<host::Device> dev;
  EventLog log;
  ~ServiceAndClient() {
    dev.reset();
    if (svc) svc->stop();
  }
};

std::unique_ptr<ServiceAndClient> start_service(const std::string& source, milliseconds lost_after, Status* st) {
  device::ServiceOptions o;
  o.listen = "tcp://127.0.0.1:0";
  o.backend = Backend::kCpu;
  o.discovery_port = -1;
  o.source = source;
  o.frame_loop.lost_after = lost_after;
  o.frame_loop.max_backoff = milliseconds(500);
  auto t = std::make_unique<ServiceAndClient>();
  t->svc = device::Service::create(o, nullptr, st);
  if (!t->svc) return nullptr;
  if (*st = t->svc->start(); !st->is_ok()) return nullptr;
  t->dev = host::Device::connect(t->svc->endpoint().uri(), {}, st);
  if (!t->dev) return nullptr;
  ServiceAndClient* raw = t.get();
  t->dev->set_event_callback([raw](const protocol::Event& e) {
    std::lock_guard<std::mutex> lock(raw->log.mu);
    raw->log.events.push_back(e);
  });
  return t;
}

// Which Middlebury left view a raw-left frame is, bit for bit (-1: none).
int raw_left_scene(const host::Frame& f) {
  const Scenes& s = middlebury();
  if (f.meta.codec != protocol::Codec::kRaw || f.meta.pixel_format != protocol::PixelFormat::kRgb8) return -1;
  for (int i = 0; i < 2; ++i) {
    const ImageU8& v = s.left[i];
    if (f.meta.width_px != v.width() || f.meta.height_px != v.height()) continue;
    bool same = true;
    for (int y = 0; y < v.height() && same; ++y)
      same = std::memcmp(f.payload.data() + static_cast<std::size_t>(y) * f.meta.row_stride_bytes, v.row(y),
                         static_cast<std::size_t>(v.width()) * 3) == 0;
    if (same) return i;
  }
  return -1;
}

TEST(AravisServiceEndToEnd, StreamsToTheHostSdkAndSurvivesTheCameraDying) {
  DEPTHCUE_REQUIRE_LOOPBACK_NAMESPACE();
  auto cam = std::make_unique<FakeCamera>("127.0.0.1", "E2E01");
  ASSERT_TRUE(cam->running());
  serve_side_by_side(*cam, AravisPixelFormat::kRgb8);

  Status st;
  auto t = start_service(
      "aravis:camera=E2E01,format=rgb8,width=450,height=375,fps=10,loss_timeout_ms=2000,reconnect_ms=200",
      milliseconds(2000), &st);
  ASSERT_NE(t, nullptr) << st.to_string();
  auto& dev = t->dev;
  EventLog& log = t->log;
  EXPECT_TRUE(dev->set_levels(2).is_ok());  // fewer levels: quicker frames on a busy 2-core machine

  protocol::SubscribeOptions raw;
  raw.stream = protocol::StreamKind::kRawLeft;
  auto raw_sub = dev->subscribe(raw, &st);
  ASSERT_NE(raw_sub, nullptr) << st.to_string();
  protocol::SubscribeOptions enh;
  enh.stream = protocol::StreamKind::kEnhanced;
  auto enh_sub = dev->subscribe(enh, &st);
  ASSERT_NE(enh_sub, nullptr) << st.to_string();

  auto frames_flow = [&](const char* when) {
    host::Frame f;
    int exact = 0, enhanced = 0;
    const auto deadline = TestClock::now() + seconds(30);
    while ((exact < 2 || enhanced < 2) && TestClock::now() < deadline) {
      if (exact < 2 && raw_sub->next(&f, milliseconds(200))) {
        EXPECT_GE(raw_left_scene(f), 0) << when << ": the raw left frame is not the camera's view";
        ++exact;
      }
      if (enhanced < 2 && enh_sub->next(&f, milliseconds(200))) {
        EXPECT_EQ(f.meta.width_px, 450);
        EXPECT_EQ(f.meta.height_px, 375);
        EXPECT_GE(f.stage_ms("capture"), 0.0);
        ++enhanced;
      }
    }
    EXPECT_EQ(exact, 2) << when;
    EXPECT_EQ(enhanced, 2) << when;
  };
  frames_flow("before the loss");
  protocol::Statistics s;
  ASSERT_TRUE(dev->get_statistics(&s).is_ok());
  EXPECT_TRUE(s.camera_connected);

  cam.reset();  // the camera dies
  EXPECT_TRUE(wait_for(seconds(15), [&] { return log.count(protocol::Event::Kind::kCameraLost) >= 1; }))
      << "no camera_lost event";
  ASSERT_TRUE(dev->get_statistics(&s).is_ok());
  EXPECT_FALSE(s.camera_connected);
  // Each stream is told it stalled; what was queued before the loss drains, then
  // each stream gets the last good frame once more, marked stale, and no live frame
  // comes while the camera is gone (the last picture is never passed off as live).
  EXPECT_TRUE(wait_for(seconds(5), [&] { return log.subscriptions_in(protocol::StreamStateKind::kStalled) >= 2; }))
      << "not both streams were told STALLED";
  auto drain = [](auto& sub, const char* name) {
    host::Frame f;
    int stale = 0, live_after_stale = 0;
    while (sub->next(&f, milliseconds(1000))) {
      if (f.meta.stale) ++stale;
      else if (stale > 0) ++live_after_stale;
    }
    EXPECT_EQ(stale, 1) << name << ": the last good frame, marked stale, once";
    EXPECT_EQ(live_after_stale, 0) << name << ": a live frame while the camera is lost";
  };
  drain(raw_sub, "raw");
  drain(enh_sub, "enhanced");

  cam = std::make_unique<FakeCamera>("127.0.0.1", "E2E01");  // it comes back with its default settings
  serve_side_by_side(*cam, AravisPixelFormat::kRgb8);
  EXPECT_TRUE(wait_for(seconds(30), [&] { return log.count(protocol::Event::Kind::kCameraBack) >= 1; }))
      << "no camera_back event";
  frames_flow("after the camera came back");
  EXPECT_GE(log.subscriptions_in(protocol::StreamStateKind::kResumed), 2u) << "not both streams were told RESUMED";
  ASSERT_TRUE(dev->get_statistics(&s).is_ok());
  EXPECT_TRUE(s.camera_connected);
}

// The capture backend's counters reach an SDK client through the service's
// statistics and the protocol: on a lossy link (the fake camera's lost-packet
// ratio) with packet resend on, missing packets, failed (incomplete) frames and
// resend requests are counted; the counters only go up across the camera's death
// and return, and the camera events are counted too.
TEST(AravisServiceEndToEnd, CaptureCountersReachTheSdkAndSurviveTheCameraDying) {
  DEPTHCUE_REQUIRE_LOOPBACK_NAMESPACE();
  auto cam = std::make_unique<FakeCamera>("127.0.0.1", "STAT01");
  ASSERT_TRUE(cam->running());
  serve_side_by_side(*cam, AravisPixelFormat::kRgb8);
  // About 740 packets per 900x375 RGB frame: at 0.03 % lost, ~20 % of the frames lose one.
  cam->set_lost_ratio(0.0003);

  Status st;
  auto t = start_service("aravis:camera=STAT01,format=rgb8,width=450,height=375,fps=10,resend=always,"
                         "loss_timeout_ms=1500,reconnect_ms=200",
                         milliseconds(3000), &st);
  ASSERT_NE(t, nullptr) << st.to_string();
  auto& dev = t->dev;
  EventLog& log = t->log;

  protocol::Statistics s;
  auto stream = [&]() -> const protocol::CaptureStreamStatistics& { return s.capture.streams.at(0); };
  // Lost packets are counted where they fall: wait (bounded) until a frame has failed
  // and Aravis has asked for a packet again (a lost trailing packet only times the
  // frame out, so one failed frame is not always a request).
  const bool lossy = wait_for(seconds(30), [&] {
    if (!dev->get_statistics(&s).is_ok() || s.capture.streams.size() != 1) return false;
    return stream().frames_received >= 5 && stream().packets_missing > 0 && stream().frames_failed > 0 &&
           stream().resend_requests > 0;
  });
  ASSERT_EQ(s.capture.streams.size(), 1u);
  std::printf("[ stats    ] before the loss: %llu received, %llu failed, %llu missing, %llu packets missing, "
              "%llu resend requests, %llu resent, %llu pairs\n",
              static_cast<unsigned long long>(stream().frames_received),
              static_cast<unsigned long long>(stream().frames_failed),
              static_cast<unsigned long long>(stream().frames_missing),
              static_cast<unsigned long long>(stream().packets_missing),
              static_cast<unsigned long long>(stream().resend_requests),
              static_cast<unsigned long long>(stream().packets_resent),
              static_cast<unsigned long long>(s.capture.pairs));
  ASSERT_TRUE(lossy) << "no lost packet, failed frame and resend request counted at the client within 30 s";
  EXPECT_EQ(s.capture.source_kind, "aravis");
  EXPECT_EQ(stream().role, "camera");
  EXPECT_EQ(stream().name, cam->device_id());
  EXPECT_GT(s.capture.pairs, 0u);  // side-by-side frames split into pairs
  EXPECT_EQ(s.capture.camera_lost, 0u);
  EXPECT_EQ(s.capture.camera_returned, 0u);
  // Aravis 0.8's fake camera has no PACKETRESEND handler (arvgvfakecamera.c answers
  // discovery and register/memory reads and writes only): requests go out, nothing
  // comes back. If this fails, it answers now: assert recovered packets instead.
  EXPECT_EQ(stream().packets_resent, 0u);
  const protocol::Statistics before = s;

  cam.reset();  // the camera dies
  ASSERT_TRUE(wait_for(seconds(20), [&] {
    return dev->get_statistics(&s).is_ok() && s.capture.camera_lost >= 1 && !s.camera_connected;
  })) << "camera_lost not counted";
  // The statistics change just before the event is sent: wait for it too.
  EXPECT_TRUE(wait_for(seconds(5), [&] { return log.count(protocol::Event::Kind::kCameraLost) >= 1; }))
      << "camera_lost counted but no camera_lost event";
  auto expect_not_below = [&](const protocol::Statistics& a, const protocol::Statistics& b, const char* when) {
    ASSERT_EQ(a.capture.streams.size(), b.capture.streams.size()) << when;
    const auto &x = a.capture.streams[0], &y = b.capture.streams[0];
    EXPECT_GE(x.frames_received, y.frames_received) << when;
    EXPECT_GE(x.frames_failed, y.frames_failed) << when;
    EXPECT_GE(x.frames_missing, y.frames_missing) << when;
    EXPECT_GE(x.packets_missing, y.packets_missing) << when;
    EXPECT_GE(x.resend_requests, y.resend_requests) << when;
    EXPECT_GE(a.capture.pairs, b.capture.pairs) << when;
    EXPECT_GE(a.capture.camera_lost, b.capture.camera_lost) << when;
    EXPECT_GE(a.capture.camera_returned, b.capture.camera_returned) << when;
  };
  expect_not_below(s, before, "while the camera is lost");
  const protocol::Statistics lost = s;

  cam = std::make_unique<FakeCamera>("127.0.0.1", "STAT01");  // back, lossless now
  serve_side_by_side(*cam, AravisPixelFormat::kRgb8);
  ASSERT_TRUE(wait_for(seconds(30), [&] {
    return dev->get_statistics(&s).is_ok() && s.capture.camera_returned >= 1 && s.camera_connected &&
           s.capture.streams.size() == 1 && stream().frames_received > lost.capture.streams[0].frames_received + 3;
  })) << "camera_returned not counted, or no new frame counted after the return";
  EXPECT_TRUE(wait_for(seconds(5), [&] { return log.count(protocol::Event::Kind::kCameraBack) >= 1; }))
      << "camera_returned counted but no camera_back event";
  expect_not_below(s, lost, "after the camera came back");
  EXPECT_EQ(s.capture.camera_lost, 1u);
  EXPECT_EQ(s.capture.camera_returned, 1u);
}

}  // namespace
}  // namespace depthcue::capture
