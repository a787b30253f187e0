// End to end: the device service with `--source aravis:...` (the registry's
// "aravis" FrameSource, as depthcued builds it) on a fake GigE Vision camera
// over loopback, and the host SDK as its client: the raw left stream at the
// device's output is the camera's view bit for bit, enhanced frames flow, the
// camera's death is a camera_lost event and its return a camera_back event,
// after which frames flow again -- without restarting anything.
#include <gtest/gtest.h>

#include <cstring>
#include <memory>
#include <mutex>
#include <vector>

#include "depthcue/device/service.h"
#include "depthcue/host/device.h"
#include "fake_camera.h"
#include "loopback_env.h"
#include "loopback_util.h"

namespace depthcue::capture {
namespace {

using namespace testing_util;
namespace proto = depthcue::protocol;

struct EventLog {
  std::mutex mu;
  std::vector<proto::Event> events;
  int count(proto::Event::Kind k) {
    std::lock_guard<std::mutex> lock(mu);
    int n = 0;
    for (const auto& e : events) n += e.kind == k;
    return n;
  }
};

// Which Middlebury left view a raw-left frame is, bit for bit (-1: none).
int raw_left_scene(const host::Frame& f) {
  const Scenes& s = middlebury();
  if (f.meta.codec != proto::Codec::kRaw || f.meta.pixel_format != proto::PixelFormat::kRgb8) return -1;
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

  device::ServiceOptions o;
  o.listen = "tcp://127.0.0.1:0";
  o.backend = Backend::kCpu;
  o.discovery_port = -1;
  o.source = "aravis:camera=E2E01,format=rgb8,width=450,height=375,fps=10,loss_timeout_ms=700,reconnect_ms=200";
  o.frame_loop.lost_after = milliseconds(2000);
  o.frame_loop.max_backoff = milliseconds(500);
  Status st;
  auto svc = device::Service::create(o, nullptr, &st);
  ASSERT_NE(svc, nullptr) << st.to_string();
  ASSERT_TRUE(svc->start().is_ok());
  struct Stop {
    device::Service* s;
    ~Stop() { s->stop(); }
  } stop_service{svc.get()};

  auto dev = host::Device::connect(svc->endpoint().uri(), {}, &st);
  ASSERT_NE(dev, nullptr) << st.to_string();
  EventLog log;
  dev->set_event_callback([&](const proto::Event& e) {
    std::lock_guard<std::mutex> lock(log.mu);
    log.events.push_back(e);
  });
  EXPECT_TRUE(dev->set_levels(2).is_ok());  // fewer levels: quicker frames on a busy 2-core machine

  proto::SubscribeOptions raw;
  raw.stream = proto::StreamKind::kRawLeft;
  auto raw_sub = dev->subscribe(raw, &st);
  ASSERT_NE(raw_sub, nullptr) << st.to_string();
  proto::SubscribeOptions enh;
  enh.stream = proto::StreamKind::kEnhanced;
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
  proto::Statistics s;
  ASSERT_TRUE(dev->get_statistics(&s).is_ok());
  EXPECT_TRUE(s.camera_connected);

  cam.reset();  // the camera dies
  EXPECT_TRUE(wait_for(seconds(15), [&] { return log.count(proto::Event::Kind::kCameraLost) >= 1; }))
      << "no camera_lost event";
  ASSERT_TRUE(dev->get_statistics(&s).is_ok());
  EXPECT_FALSE(s.camera_connected);

  cam = std::make_unique<FakeCamera>("127.0.0.1", "E2E01");  // it comes back with its default settings
  serve_side_by_side(*cam, AravisPixelFormat::kRgb8);
  EXPECT_TRUE(wait_for(seconds(30), [&] { return log.count(proto::Event::Kind::kCameraBack) >= 1; }))
      << "no camera_back event";
  frames_flow("after the camera came back");
  ASSERT_TRUE(dev->get_statistics(&s).is_ok());
  EXPECT_TRUE(s.camera_connected);
}

}  // namespace
}  // namespace depthcue::capture
