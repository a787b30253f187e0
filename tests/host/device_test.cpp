// The host SDK against an in-process device on loopback: connect, versions,
// typed setters, refusals, conditional sets, events, subscriptions, snapshots,
// reconnection with subscription restore.
#include "depthcue/host/device.h"

#include <gtest/gtest.h>

#include <atomic>
#include <limits>
#include <mutex>

#include "depthcue/host/frame_file.h"
#include "service_fixture.h"

namespace depthcue::testing {
namespace {

using host::ConnectionState;
using host::Device;

std::unique_ptr<Device> connect(const std::string& uri, host::ConnectOptions o = {}) {
  Status s;
  o.client_name = "sdk test";
  auto d = Device::connect(uri, o, &s);
  EXPECT_TRUE(s.is_ok()) << s.to_string();
  return d;
}

TEST(HostDevice, ConnectRefusedNamesTheAddress) {
  std::uint16_t port;
  {
    auto t = TestService::start();
    ASSERT_TRUE(t);
    port = t->port;
  }
  Status s;
  auto d = Device::connect("tcp://127.0.0.1:" + std::to_string(port), {}, &s);
  EXPECT_FALSE(d);
  EXPECT_EQ(StatusCode::kUnavailable, s.code());
  EXPECT_NE(std::string::npos, s.message().find("127.0.0.1:" + std::to_string(port))) << s.message();
  d = Device::connect("http://x", {}, &s);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
}

TEST(HostDevice, NewerMinorConnectsOtherMajorIsRefused) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  host::ConnectOptions o;
  o.protocol_minor = protocol::kProtocolMinor + 3;
  auto d = connect(t->uri, o);
  ASSERT_TRUE(d);
  EXPECT_EQ(ConnectionState::kConnected, d->state());
  EXPECT_EQ(protocol::kProtocolMajor, d->info().protocol_major);
  o.protocol_major = protocol::kProtocolMajor + 1;
  Status s;
  auto bad = Device::connect(t->uri, o, &s);
  EXPECT_FALSE(bad);
  EXPECT_EQ(StatusCode::kFailedPrecondition, s.code());
  EXPECT_NE(std::string::npos, s.message().find("protocol version 2.")) << s.message();
}

TEST(HostDevice, InfoDescribesTheDevice) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto d = connect(t->uri);
  ASSERT_TRUE(d);
  const auto i = d->info();
  EXPECT_EQ("depthcue-sim", i.identity.model);
  EXPECT_EQ(protocol::kSoftwareVersion, i.identity.firmware_version);
  EXPECT_EQ(160, i.width_px);
  EXPECT_TRUE(i.source_is_test);
  EXPECT_EQ("cpu", i.backend);
  EXPECT_TRUE(i.capabilities.has_codec(protocol::Codec::kRaw));
  // Every stream kind the device serves: enhanced, disparity, raw left and the raw pair.
  const std::vector<protocol::StreamKind> kinds = {protocol::StreamKind::kEnhanced, protocol::StreamKind::kDisparity,
                                                   protocol::StreamKind::kRawLeft, protocol::StreamKind::kRawPair};
  EXPECT_EQ(kinds, i.capabilities.streams);
}

TEST(HostDevice, TypedSettersChangeTheConfiguration) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto d = connect(t->uri);
  ASSERT_TRUE(d);
  std::uint64_t g0 = 0;
  protocol::DeviceConfig c;
  ASSERT_TRUE(d->get_config(&c, &g0).is_ok());
  ASSERT_TRUE(d->set_focus_distance_m(3.5f).is_ok());
  ASSERT_TRUE(d->set_aperture_mm(4.6f).is_ok());
  ASSERT_TRUE(d->set_effect("contrast", false).is_ok());
  ASSERT_TRUE(d->set_contrast_gains({1.2f, 1.4f}).is_ok());
  ASSERT_TRUE(d->set_usm_strength(-2.0f).is_ok());
  ASSERT_TRUE(d->set_desaturation_xi(5.0f).is_ok());
  ASSERT_TRUE(d->set_levels(3).is_ok());
  std::uint64_t g1 = 0;
  ASSERT_TRUE(d->get_config(&c, &g1).is_ok());
  EXPECT_EQ(g0 + 7, g1);
  EXPECT_FLOAT_EQ(3.5f, c.params.focus_distance_m);
  EXPECT_FLOAT_EQ(4.6f, c.params.aperture_mm);
  EXPECT_FALSE(c.params.effects.local_contrast);
  EXPECT_TRUE(c.params.effects.dof);
  EXPECT_FLOAT_EQ(1.4f, c.params.gamma[1]);
  EXPECT_FLOAT_EQ(1.0f, c.params.gamma[2]);
  EXPECT_FLOAT_EQ(-2.0f, c.params.rho);
  EXPECT_FLOAT_EQ(5.0f, c.params.xi);
  EXPECT_EQ(3, c.params.levels);
  ASSERT_TRUE(d->set_focus_disparity_px(12.0f).is_ok());
  ASSERT_TRUE(d->get_config(&c).is_ok());
  EXPECT_EQ(FocusMode::kDisparity, c.params.focus_mode);
  std::uint64_t g2 = 0;
  ASSERT_TRUE(d->reset(&g2).is_ok());
  ASSERT_TRUE(d->get_config(&c).is_ok());
  EXPECT_FLOAT_EQ(protocol::DeviceConfig{}.params.focus_distance_m, c.params.focus_distance_m);
}

TEST(HostDevice, RefusalsNameTheFieldAndChangeNothing) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto d = connect(t->uri);
  ASSERT_TRUE(d);
  protocol::DeviceConfig before;
  std::uint64_t g0 = 0;
  ASSERT_TRUE(d->get_config(&before, &g0).is_ok());
  struct Case {
    std::function<Status()> call;
    const char* field;
  } cases[] = {
      {[&] { return d->set_focus_distance_m(std::numeric_limits<float>::quiet_NaN()); }, "focus.distance_m"},
      {[&] { return d->set_aperture_mm(-1.0f); }, "dof.aperture_mm"},
      {[&] { return d->set_levels(0); }, "decomposition.levels"},
      {[&] { return d->set_levels(99); }, "decomposition.levels"},
      {[&] { return d->set_effect("sparkle", true); }, "sparkle.enabled"},
      {[&] { return d->set({"focus.distance_m=2", "desat.xi=-1"}); }, "desat.xi"},
  };
  for (const auto& k : cases) {
    Status s = k.call();
    EXPECT_EQ(StatusCode::kInvalidArgument, s.code()) << k.field;
    EXPECT_NE(std::string::npos, s.message().find(k.field)) << s.message();
  }
  Status s = d->set({"focus.distance_m=far"});  // refused before it is sent
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  protocol::DeviceConfig after;
  std::uint64_t g1 = 0;
  ASSERT_TRUE(d->get_config(&after, &g1).is_ok());
  EXPECT_EQ(g0, g1);
  EXPECT_TRUE(protocol::changed_paths(before, after).empty());
}

TEST(HostDevice, ConditionalSetAndEvents) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto a = connect(t->uri);
  auto b = connect(t->uri);
  ASSERT_TRUE(a && b);
  std::mutex mu;
  std::vector<protocol::Event> seen;
  b->set_event_callback([&](const protocol::Event& e) {
    std::lock_guard<std::mutex> lock(mu);
    seen.push_back(e);
  });
  protocol::DeviceConfig c;
  std::uint64_t g = 0;
  ASSERT_TRUE(a->get_config(&c, &g).is_ok());
  ASSERT_TRUE(b->set_focus_distance_m(9.0f).is_ok());
  protocol::ConfigUpdate u;
  u.focus_distance_m(1.0f);
  u.if_generation = g;
  Status s = a->set_config(u);
  EXPECT_EQ(StatusCode::kAborted, s.code()) << s.to_string();
  ASSERT_TRUE(a->set_aperture_mm(20.0f).is_ok());
  EXPECT_TRUE(eventually([&] {
    std::lock_guard<std::mutex> lock(mu);
    for (const auto& e : seen)
      if (e.kind == protocol::Event::Kind::kConfigChanged && !e.paths.empty() && e.paths[0] == "dof.aperture_mm")
        return true;
    return false;
  }));
}

TEST(HostDevice, QueueAndCallbackSubscriptions) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto d = connect(t->uri);
  ASSERT_TRUE(d);
  protocol::SubscribeOptions o;
  Status s;
  auto q = d->subscribe(o, &s);
  ASSERT_TRUE(q) << s.to_string();
  std::atomic<int> called{0};
  std::atomic<std::uint64_t> last_seq{0};
  protocol::SubscribeOptions r;
  r.stream = protocol::StreamKind::kRawLeft;
  auto cb = d->subscribe(r, [&](const host::Frame& f) {
    last_seq = f.meta.output_sequence;
    ++called;
  }, &s);
  ASSERT_TRUE(cb) << s.to_string();
  host::Frame f;
  ASSERT_TRUE(q->next(&f, milliseconds(10000)));
  // Past the cold-start plain pictures (no depth-cue stages in their headers).
  for (int i = 0; i < 300 && f.meta.plain; ++i) ASSERT_TRUE(q->next(&f, milliseconds(10000)));
  ASSERT_FALSE(f.meta.plain);
  EXPECT_EQ(protocol::StreamKind::kEnhanced, f.meta.stream);
  EXPECT_EQ(160 * 120 * 3, static_cast<int>(f.payload.size()));
  EXPECT_GE(f.stage_ms("recompose"), 0.0);
  EXPECT_GE(f.stage_ms("capture"), 0.0);
  EXPECT_LT(f.stage_ms("nonesuch"), 0.0);
  EXPECT_GT(f.end_to_end_ms(), 0.0);
  ImageU8 img;
  ASSERT_TRUE(f.to_rgb(&img).is_ok());
  EXPECT_EQ(160, img.width());
  EXPECT_TRUE(eventually([&] { return called.load() >= 2; }));
  EXPECT_GT(q->received(), 0u);
  cb->cancel();
  const int after_cancel = called.load();
  ASSERT_TRUE(q->next(&f, milliseconds(10000)));
  ASSERT_TRUE(q->next(&f, milliseconds(10000)));
  EXPECT_LE(called.load(), after_cancel + 1);  // at most one already in delivery
  protocol::SubscribeOptions bad;
  bad.queue_depth = 99;
  EXPECT_FALSE(d->subscribe(bad, &s));
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
}

// Frames that came in after the last next() and before cancel() are not handed out
// after it: the application asked for the end.
TEST(HostDevice, CancelDropsTheFramesNotYetTaken) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto d = connect(t->uri);
  ASSERT_TRUE(d);
  protocol::SubscribeOptions o;
  o.queue_depth = 4;
  Status s;
  auto q = d->subscribe(o, &s);
  ASSERT_TRUE(q) << s.to_string();
  host::Frame f;
  ASSERT_TRUE(q->next(&f, milliseconds(10000)));
  const std::uint64_t taken = q->received();
  // More frames arrive and wait in the queue, untaken.
  ASSERT_TRUE(eventually([&] { return q->received() >= taken + 2; }));
  q->cancel();
  EXPECT_TRUE(q->ended());
  EXPECT_FALSE(q->next(&f, milliseconds(100)));
}

TEST(HostDevice, SnapshotsOfEveryStream) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto d = connect(t->uri);
  ASSERT_TRUE(d);
  host::Frame f;
  ASSERT_TRUE(d->snapshot(protocol::StreamKind::kDisparity, protocol::Codec::kRaw, &f).is_ok());
  ImageF disp;
  ASSERT_TRUE(f.to_disparity(&disp).is_ok());
  EXPECT_NEAR(6.0f, disp.at(2, 2), 0.5f);  // the test pattern's background
  EXPECT_FALSE(f.to_rgb(nullptr).is_ok());
  ASSERT_TRUE(d->snapshot(protocol::StreamKind::kRawLeft, protocol::Codec::kRaw, &f).is_ok());
  EXPECT_EQ(protocol::StreamKind::kRawLeft, f.meta.stream);
  if (d->info().capabilities.has_codec(protocol::Codec::kJpeg)) {
    ASSERT_TRUE(d->snapshot(protocol::StreamKind::kEnhanced, protocol::Codec::kJpeg, &f, milliseconds(10000), 90).is_ok());
    EXPECT_EQ(protocol::Codec::kJpeg, f.meta.codec);
    EXPECT_EQ(0xFF, f.payload[0]);
    EXPECT_EQ(0xD8, f.payload[1]);
    ImageU8 img;
    Status s = f.to_rgb(&img);
    EXPECT_TRUE(s.is_ok()) << s.to_string();
    EXPECT_EQ(120, img.height());
  }
  // Files by extension.
  TempDir dir;
  ASSERT_TRUE(d->snapshot(protocol::StreamKind::kEnhanced, protocol::Codec::kRaw, &f).is_ok());
  ASSERT_TRUE(host::write_frame(f, dir.file("a.ppm")).is_ok());
  EXPECT_EQ("P6", read_text(dir.file("a.ppm")).substr(0, 2));
  EXPECT_EQ(StatusCode::kInvalidArgument, host::write_frame(f, dir.file("a.pfm")).code());
  EXPECT_FALSE(host::write_frame(f, dir.file("a.xyz")).is_ok());
  EXPECT_FALSE(exists(dir.file("a.xyz")));
}

TEST(HostDevice, StatisticsListThisClient) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto d = connect(t->uri);
  ASSERT_TRUE(d);
  protocol::Statistics st;
  ASSERT_TRUE(eventually([&] { return d->get_statistics(&st).is_ok() && st.frames_processed > 0; }));
  ASSERT_EQ(1u, st.connections.size());
  EXPECT_EQ("sdk test", st.connections[0].client_name);
  EXPECT_FALSE(st.stages.empty());
}

TEST(HostDevice, ReconnectsAfterADeviceRestartAndSubscriptionsResume) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  const std::uint16_t port = t->port;
  auto d = connect(t->uri);
  ASSERT_TRUE(d);
  std::atomic<int> lost{0}, back{0};
  d->set_connection_callback([&](ConnectionState s, const std::string&) {
    if (s == ConnectionState::kReconnecting) ++lost;
    if (s == ConnectionState::kConnected) ++back;
  });
  protocol::SubscribeOptions o;
  o.queue_depth = 4;
  Status s;
  auto sub = d->subscribe(o, &s, 64);
  ASSERT_TRUE(sub) << s.to_string();
  host::Frame f;
  ASSERT_TRUE(sub->next(&f, milliseconds(10000)));
  ASSERT_TRUE(d->set_focus_distance_m(8.0f).is_ok());

  t.reset();  // the device goes away
  ASSERT_TRUE(eventually([&] { return d->state() == ConnectionState::kReconnecting; }));
  while (sub->next(&f, milliseconds(0))) {
  }
  // A request made during the outage waits for the connection to come back.
  Status during;
  std::thread waiter([&] {
    protocol::DeviceConfig c;
    during = d->get_config(&c);
  });
  std::this_thread::sleep_for(milliseconds(300));
  ServiceConfig cfg;
  cfg.port = port;  // the same address
  const auto t_back = std::chrono::steady_clock::now();
  auto t2 = TestService::start(std::move(cfg));
  ASSERT_TRUE(t2);
  ASSERT_TRUE(eventually([&] { return d->state() == ConnectionState::kConnected; }));
  const double reconnect_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_back).count();
  // The subscription resumes by itself: the same object gets the new device's frames.
  ASSERT_TRUE(sub->next(&f, milliseconds(10000))) << "no frame after the reconnect";
  const double resume_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_back).count();
  waiter.join();
  EXPECT_TRUE(during.is_ok()) << during.to_string();
  EXPECT_EQ(1u, d->reconnects());
  EXPECT_EQ(1, lost.load());
  EXPECT_TRUE(eventually([&] { return back.load() == 1; }));  // the reconnect (the callback came after the first)
  EXPECT_FALSE(sub->ended());
  // The new device has its own (default) configuration; the SDK does not replay sets.
  protocol::DeviceConfig c;
  ASSERT_TRUE(d->get_config(&c).is_ok());
  EXPECT_FLOAT_EQ(protocol::DeviceConfig{}.params.focus_distance_m, c.params.focus_distance_m);
  std::printf("[ reconnect ] device back -> SDK connected in %.0f ms, first frame of the restored subscription "
              "after %.0f ms (backoff 100 ms doubling to 1 s)\n",
              reconnect_ms, resume_ms);
}

TEST(HostDevice, WithoutReconnectALostConnectionFailsFast) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  host::ConnectOptions o;
  o.reconnect = false;
  auto d = connect(t->uri, o);
  ASSERT_TRUE(d);
  protocol::SubscribeOptions so;
  Status s;
  auto sub = d->subscribe(so, &s);
  ASSERT_TRUE(sub);
  t.reset();
  ASSERT_TRUE(eventually([&] { return d->state() == ConnectionState::kFailed; }));
  EXPECT_NE(std::string::npos, d->last_error().find("shutting down")) << d->last_error();
  protocol::DeviceConfig c;
  s = d->get_config(&c);
  EXPECT_EQ(StatusCode::kFailedPrecondition, s.code()) << s.to_string();
  EXPECT_TRUE(eventually([&] { return sub->ended(); }));
  host::Frame f;
  while (sub->next(&f, milliseconds(0))) {
  }
  EXPECT_FALSE(sub->next(&f, milliseconds(100)));
}

TEST(HostDevice, DestroyingTheDeviceWithLiveSubscriptionsIsSafe) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  auto d = connect(t->uri);
  ASSERT_TRUE(d);
  protocol::SubscribeOptions o;
  Status s;
  std::atomic<int> n{0};
  auto a = d->subscribe(o, [&](const host::Frame&) { ++n; }, &s);
  auto b = d->subscribe(o, &s);
  ASSERT_TRUE(a && b);
  ASSERT_TRUE(eventually([&] { return n.load() > 0; }));
  d.reset();  // before its subscriptions
  host::Frame f;
  while (b->next(&f, milliseconds(0))) {
  }
  EXPECT_TRUE(b->ended());
  a.reset();
  b.reset();
  EXPECT_TRUE(eventually([&] { return t->svc->statistics().connections.empty(); }));
}

}  // namespace
}  // namespace depthcue::testing
