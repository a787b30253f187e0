// One side-by-side camera over the real GVCP/GVSP protocol on loopback: an
// in-process ArvGvFakeCamera serving Middlebury stereo pairs; the backend's
// output is checked bit for bit against the served images.
#include <arv.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <set>

#include "depthcue/capture/aravis/aravis_source.h"
#include "fake_camera.h"
#include "loopback_env.h"
#include "loopback_util.h"

namespace depthcue::capture {
namespace {

using namespace testing_util;

class SideBySide : public ::testing::Test {
 protected:
  void SetUp() override { DEPTHCUE_REQUIRE_LOOPBACK_NAMESPACE(); }

  static AravisConfig config(const std::string& camera, AravisPixelFormat f) {
    AravisConfig c;
    c.layout = AravisLayout::kSideBySide;
    c.camera = camera;
    c.pixel_format = f;
    c.width_px = middlebury().left[0].width();
    c.height_px = middlebury().left[0].height();
    c.frame_rate_hz = 20;
    return c;
  }
};

TEST_F(SideBySide, Rgb8FramesArriveBitExactWithTimestampsAndStatistics) {
  FakeCamera cam("127.0.0.1", "SBS01");
  ASSERT_TRUE(cam.running());
  serve_side_by_side(cam, AravisPixelFormat::kRgb8);
  auto src = make_source(config("SBS01", AravisPixelFormat::kRgb8));  // by serial number
  const Status st = src->start();
  ASSERT_TRUE(st.is_ok()) << st.to_string();
  EXPECT_EQ(src->width(), 450);
  EXPECT_EQ(src->height(), 375);
  EXPECT_NEAR(src->frame_rate_hz(), 20.0, 0.2);
  EXPECT_NE(src->description().find("Aravis-Fake-SBS01"), std::string::npos) << src->description();

  std::set<int> scenes;
  std::uint64_t last_seq = 0, last_id = 0;
  std::int64_t last_t = 0;
  int bad = 0;
  const int n = collect(*src, seconds(20), [&](const AravisStereoFrame& f) {
    const int sl = which_scene(f.left, true, AravisPixelFormat::kRgb8);
    const int sr = which_scene(f.right, false, AravisPixelFormat::kRgb8);
    if (sl < 0 || sl != sr) ++bad;
    scenes.insert(sl);
    // The scene follows the frame id's parity (the fake camera's fill); the
    // first id is not wrapped yet (65401 + a few), so raw and unwrapped agree.
    if (f.left_frame_id < 65536 && sl >= 0) {
      EXPECT_EQ(sl, static_cast<int>(f.left_frame_id % 2));
    }
    if (last_id != 0) {
      EXPECT_GT(f.sequence, last_seq);
      EXPECT_GT(f.left_frame_id, last_id);
      EXPECT_GT(f.capture_mono_ns, last_t);
      EXPECT_EQ(f.sequence - last_seq, f.left_frame_id - last_id) << "sequence counts camera frames";
    }
    EXPECT_LE(f.capture_mono_ns, f.arrival_mono_ns) << "captured before it arrived";
    EXPECT_LE(f.arrival_mono_ns, mono_ns());
    EXPECT_GT(f.arrival_mono_ns, mono_ns() - 5'000'000'000LL);
    EXPECT_EQ(f.left_device_ns, f.right_device_ns);
    EXPECT_GT(f.left_device_ns, 0u);
    last_seq = f.sequence;
    last_id = f.left_frame_id;
    last_t = f.capture_mono_ns;
    return last_seq < 19 || scenes.size() < 2;
  });
  EXPECT_GE(n, 10);
  EXPECT_EQ(bad, 0) << "frames that are not exactly a served stereo pair";
  EXPECT_EQ(scenes.size(), 2u) << "both scenes (consecutive frames differ)";
  EXPECT_EQ(cam.mismatches(), 0) << "the camera was asked for another size or format";

  const AravisStatistics s = src->statistics();
  ASSERT_EQ(s.cameras.size(), 1u);
  const auto& c = s.cameras[0];
  EXPECT_EQ(c.device_id, "Aravis-Fake-SBS01");
  EXPECT_TRUE(c.connected);
  EXPECT_TRUE(c.packet_socket_disabled) << "loopback: the packet socket receives nothing there";
  EXPECT_EQ(c.packet_size_bytes, 1400);
  EXPECT_GE(c.frames_completed + 1, static_cast<std::uint64_t>(n));  // the snapshot may lag one frame
  EXPECT_GE(s.frames_formed, static_cast<std::uint64_t>(n));
  EXPECT_EQ(s.frames_delivered, static_cast<std::uint64_t>(n));
  EXPECT_EQ(s.losses, 0u) << s.last_loss_reason;
  EXPECT_EQ(c.frames_rejected, 0u);
  std::printf("[ stats    ] %d frames delivered, %llu completed, %llu failed, %llu rejected, %llu missing packets, "
              "%llu resent, %llu ids missing, %llu overwritten, %llu losses%s%s\n",
              n, static_cast<unsigned long long>(c.frames_completed), static_cast<unsigned long long>(c.frames_failed),
              static_cast<unsigned long long>(c.frames_rejected), static_cast<unsigned long long>(c.packets_missing),
              static_cast<unsigned long long>(c.packets_resent), static_cast<unsigned long long>(c.frame_ids_missing),
              static_cast<unsigned long long>(s.frames_overwritten), static_cast<unsigned long long>(s.losses),
              s.losses ? ": " : "", s.last_loss_reason.c_str());
  src->stop();
  EXPECT_EQ(src->state(), AravisState::kStopped);
  AravisStereoFrame f;
  EXPECT_EQ(src->next_frame(&f, milliseconds(10)).code(), StatusCode::kFailedPrecondition);
}

class SideBySideFormat : public SideBySide, public ::testing::WithParamInterface<AravisPixelFormat> {};

TEST_P(SideBySideFormat, EveryFormatArrivesExactlyAsServed) {
  const AravisPixelFormat f = GetParam();
  FakeCamera cam("127.0.0.1", "FMT01");
  ASSERT_TRUE(cam.running());
  serve_side_by_side(cam, f);
  auto src = make_source(config("Aravis-Fake-FMT01", f));  // by device id
  const Status st = src->start();
  ASSERT_TRUE(st.is_ok()) << st.to_string();
  std::set<int> scenes;
  int bad = 0, seen = 0;
  // At least 3 frames: where conversion is slower than the camera (a sanitizer
  // build), frames are skipped and the sequence passes 5 after fewer.
  const int n = collect(*src, seconds(15), [&](const AravisStereoFrame& fr) {
    const int sl = which_scene(fr.left, true, f), sr = which_scene(fr.right, false, f);
    if (sl < 0 || sl != sr) ++bad;
    scenes.insert(sl);
    return ++seen < 3 || scenes.size() < 2 || fr.sequence < 5;
  });
  EXPECT_GE(n, 3);
  EXPECT_EQ(bad, 0);
  EXPECT_EQ(scenes.size(), 2u);
  EXPECT_EQ(cam.mismatches(), 0);
}

INSTANTIATE_TEST_SUITE_P(Formats, SideBySideFormat,
                         ::testing::Values(AravisPixelFormat::kMono8, AravisPixelFormat::kBayerRg8,
                                           AravisPixelFormat::kBayerBg8),
                         [](const auto& p) { return std::string(to_string(p.param)); });

TEST_F(SideBySide, SixteenBitFrameIdsWrapWithoutABreak) {
  // The fake camera starts at id 65401: at 200 fps the ids wrap after 0.7 s.
  FakeCamera cam("127.0.0.1", "WRAP01");
  ASSERT_TRUE(cam.running());
  const int w = 32, h = 16;
  std::vector<std::uint8_t> a(2 * w * h, 10), b(2 * w * h, 200);
  cam.serve(a, b, AravisPixelFormat::kMono8, 2 * w, h);
  AravisConfig c = config("127.0.0.1", AravisPixelFormat::kMono8);  // by address
  c.width_px = w;
  c.height_px = h;
  c.frame_rate_hz = 200;
  auto src = make_source(c);
  const Status st = src->start();
  ASSERT_TRUE(st.is_ok()) << st.to_string();
  std::uint64_t first = 0, first_seq = 0, last = 0, last_seq = 0;
  int n = 0, bad = 0;
  collect(*src, seconds(20), [&](const AravisStereoFrame& f) {
    if (n++ == 0) {
      first = f.left_frame_id;
      first_seq = f.sequence;
    } else {
      EXPECT_GT(f.left_frame_id, last);
      EXPECT_GT(f.sequence, last_seq);
    }
    EXPECT_EQ(f.sequence - first_seq, f.left_frame_id - first) << "sequence counts camera frames";
    // Even ids serve 10, odd ids 200: the unwrapped id keeps the parity only
    // before the wrap (65535 -> 1 skips 0), after it the parity flips.
    const std::uint64_t raw = f.left_frame_id <= 65535 ? f.left_frame_id : f.left_frame_id - 65535;
    if (f.left.at(0, 0, 0) != (raw % 2 == 0 ? 10 : 200)) ++bad;
    last = f.left_frame_id;
    last_seq = f.sequence;
    return last < 65535 + 150;
  });
  EXPECT_GT(last, 65535u + 100) << "the ids went past the 16-bit wrap";
  EXPECT_LT(first, 65535u);
  EXPECT_EQ(bad, 0) << "frame content does not match its (unwrapped) frame id";
  const auto s = src->statistics().cameras[0];
  std::printf("[ stats    ] ids %llu..%llu, %d delivered, %llu ids missing, %llu failed\n",
              static_cast<unsigned long long>(first), static_cast<unsigned long long>(last), n,
              static_cast<unsigned long long>(s.frame_ids_missing), static_cast<unsigned long long>(s.frames_failed));
  EXPECT_LT(s.frame_ids_missing, (last - first) / 10) << "the wrap must not look like lost frames";
}

TEST_F(SideBySide, IncompleteFramesNeverMoveTheFrameIds) {
  // An incomplete frame whose leader packet was lost carries no frame id of its
  // own: Aravis leaves the buffer's earlier one, 0 in a buffer not used before.
  // Near the 16-bit wrap (this camera starts at 65401) a 0 taken as the next id
  // would put every later id behind it and reject frame after frame.
  FakeCamera cam("127.0.0.1", "LEAD01");
  ASSERT_TRUE(cam.running());
  const int w = 32, h = 16;  // one payload packet: leader, payload, trailer
  std::vector<std::uint8_t> a(2 * w * h, 10), b(2 * w * h, 200);
  cam.serve(a, b, AravisPixelFormat::kMono8, 2 * w, h);
  cam.set_lost_ratio(0.25);  // a leader in a quarter of the frames
  AravisConfig c = config("LEAD01", AravisPixelFormat::kMono8);
  c.width_px = w;
  c.height_px = h;
  c.frame_rate_hz = 100;
  c.buffers = 32;  // the first 32 frames are all in fresh buffers
  c.packet_resend = AravisPacketResend::kNever;
  c.loss_timeout_ms = 10000;
  auto src = make_source(c);
  ASSERT_TRUE(src->start().is_ok());
  int n = 0, bad = 0;
  std::uint64_t last_id = 0;
  collect(*src, seconds(20), [&](const AravisStereoFrame& f) {
    ++n;
    const std::uint64_t raw = f.left_frame_id <= 65535 ? f.left_frame_id : f.left_frame_id - 65535;
    if (f.left.at(0, 0, 0) != (raw % 2 == 0 ? 10 : 200)) ++bad;
    EXPECT_GT(f.left_frame_id, last_id);
    last_id = f.left_frame_id;
    return n < 10 || src->statistics().cameras[0].frames_failed < 8 || f.left_frame_id < 65401 + 40;
  });
  const auto s = src->statistics().cameras[0];
  std::printf("[ stats    ] %d delivered, %llu completed, %llu failed, %llu rejected, %llu ids missing, "
              "%llu id restarts, last id %llu\n",
              n, static_cast<unsigned long long>(s.frames_completed), static_cast<unsigned long long>(s.frames_failed),
              static_cast<unsigned long long>(s.frames_rejected), static_cast<unsigned long long>(s.frame_ids_missing),
              static_cast<unsigned long long>(s.frame_id_restarts), static_cast<unsigned long long>(last_id));
  EXPECT_GE(s.frames_failed, 8u);
  EXPECT_GE(n, 10);
  EXPECT_EQ(bad, 0) << "frame content does not match its (unwrapped) frame id";
  EXPECT_EQ(s.frames_rejected, 0u) << s.last_reject_reason;
  EXPECT_EQ(s.frame_id_restarts, 0u);
}

TEST_F(SideBySide, SoftwareTriggerPacesTheCamera) {
  FakeCamera cam("127.0.0.1", "TRIG01");
  ASSERT_TRUE(cam.running());
  serve_side_by_side(cam, AravisPixelFormat::kMono8);
  AravisConfig c = config("TRIG01", AravisPixelFormat::kMono8);
  c.trigger = AravisTrigger::kSoftware;
  c.frame_rate_hz = 15;
  auto src = make_source(c);
  const Status st = src->start();
  ASSERT_TRUE(st.is_ok()) << st.to_string();
  EXPECT_NE(src->description().find("software trigger"), std::string::npos);
  int bad = 0;
  const int n = collect(*src, seconds(15), [&](const AravisStereoFrame& f) {
    if (which_scene(f.left, true, AravisPixelFormat::kMono8) < 0) ++bad;
    return f.sequence < 8;
  });
  EXPECT_GE(n, 3);
  EXPECT_EQ(bad, 0);
  const auto s = src->statistics().cameras[0];
  EXPECT_GT(s.triggers, 0u);
  // Every frame was triggered: the camera itself runs at its maximum rate, so
  // without the triggers it would have sent far more.
  EXPECT_LE(s.frames_completed, s.triggers + 1);
}

TEST_F(SideBySide, SettingsTheCameraRefusesAreErrorsNamingTheField) {
  FakeCamera cam("127.0.0.1", "REF01");
  ASSERT_TRUE(cam.running());
  {
    AravisConfig c = config("REF01", AravisPixelFormat::kRgb8);
    c.width_px = 1500;  // 3000 px region on a 2048 px sensor
    auto src = make_source(c);
    const Status st = src->start();
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(st.message().find("aravis.width_px"), std::string::npos) << st.message();
    EXPECT_EQ(src->state(), AravisState::kStopped);
  }
  {
    AravisConfig c = config("REF01", AravisPixelFormat::kRgb8);
    c.gain = 50;  // the fake camera's gain is [0, 10]
    auto src = make_source(c);
    const Status st = src->start();
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(st.message().find("aravis.gain = 50 is out of the camera's range"), std::string::npos) << st.message();
  }
  {
    AravisConfig c = config("REF01", AravisPixelFormat::kRgb8);
    c.exposure_us = 5000;
    c.gain = 2;
    auto src = make_source(c);
    const Status st = src->start();
    ASSERT_TRUE(st.is_ok()) << st.to_string();  // in range: accepted, and written to the camera
    EXPECT_EQ(cam.read_register(ARV_FAKE_CAMERA_REGISTER_EXPOSURE_TIME_US), 5000u);
    EXPECT_EQ(cam.read_register(ARV_FAKE_CAMERA_REGISTER_GAIN_RAW), 2u);
    EXPECT_EQ(cam.read_register(ARV_FAKE_CAMERA_REGISTER_WIDTH), 900u);
    EXPECT_EQ(cam.read_register(ARV_FAKE_CAMERA_REGISTER_HEIGHT), 375u);
    EXPECT_EQ(cam.read_register(ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT), ARV_PIXEL_FORMAT_RGB_8_PACKED);
    EXPECT_EQ(cam.read_register(ARV_FAKE_CAMERA_REGISTER_ACQUISITION_FRAME_PERIOD_US), 50000u);  // 20 fps
  }
  {
    // format=current on a camera left in a format the backend does not take.
    cam.write_register(ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT, ARV_PIXEL_FORMAT_MONO_16);
    AravisConfig c = config("REF01", AravisPixelFormat::kCurrent);
    auto src = make_source(c);
    const Status st = src->start();
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(st.message().find("delivers PixelFormat Mono16"), std::string::npos) << st.message();
    EXPECT_NE(st.message().find("set aravis format= to mono8, rgb8 or bayer_*"), std::string::npos) << st.message();
    EXPECT_EQ(src->state(), AravisState::kStopped);
  }
  {
    AravisConfig c = config("NOSUCHCAM", AravisPixelFormat::kRgb8);
    auto src = make_source(c);
    const Status st = src->start();
    EXPECT_EQ(st.code(), StatusCode::kNotFound);
    EXPECT_NE(st.message().find("'NOSUCHCAM' not found"), std::string::npos) << st.message();
    EXPECT_NE(st.message().find("Aravis-Fake-REF01"), std::string::npos) << "lists what was found: " << st.message();
  }
}

TEST_F(SideBySide, FramesNotAsConfiguredAreRejectedAndTheLossSaysWhy) {
  FakeCamera cam("127.0.0.1", "REJ01");
  ASSERT_TRUE(cam.running());
  serve_side_by_side(cam, AravisPixelFormat::kRgb8);
  AravisConfig c = config("REJ01", AravisPixelFormat::kRgb8);
  c.loss_timeout_ms = 1500;
  c.reconnect_interval_ms = 200;
  auto src = make_source(c);
  ASSERT_TRUE(src->start().is_ok());
  ASSERT_GE(collect(*src, seconds(10), [](const AravisStereoFrame& f) { return f.sequence < 2; }), 1);
  // Something else switches the camera to Mono8 mid-stream: its frames are
  // complete but not what was configured.
  cam.write_register(ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT, ARV_PIXEL_FORMAT_MONO_8);
  ASSERT_TRUE(wait_for(seconds(10), [&] { return src->statistics().losses >= 1; }));
  const AravisStatistics lost = src->statistics();
  const auto& l = lost.cameras[0];
  std::printf("[ loss     ] %s\n", lost.last_loss_reason.c_str());
  EXPECT_GT(l.frames_rejected, 0u);
  EXPECT_EQ(l.last_reject_reason, "mono8 900x375, configured rgb8 900x375");
  EXPECT_NE(lost.last_loss_reason.find("camera Aravis-Fake-REJ01: no usable frame for "), std::string::npos)
      << lost.last_loss_reason;
  EXPECT_NE(lost.last_loss_reason.find(" complete but rejected, the latest: mono8 900x375, configured rgb8 900x375)"),
            std::string::npos)
      << lost.last_loss_reason;
  // The camera streamed on all along; the reconnection stops it, writes every
  // setting again and starts it: exact RGB8 pairs once more.
  ASSERT_TRUE(wait_for(seconds(20), [&] { return src->state() == AravisState::kStreaming; }))
      << src->statistics().last_loss_reason;
  int bad = 0, k = 0;
  const int n = collect(*src, seconds(15), [&](const AravisStereoFrame& f) {
    const int sl = which_scene(f.left, true, AravisPixelFormat::kRgb8);
    if (sl < 0 || sl != which_scene(f.right, false, AravisPixelFormat::kRgb8)) ++bad;
    return ++k < 3;
  });
  EXPECT_EQ(n, 3);
  EXPECT_EQ(bad, 0);
  EXPECT_EQ(cam.read_register(ARV_FAKE_CAMERA_REGISTER_PIXEL_FORMAT), ARV_PIXEL_FORMAT_RGB_8_PACKED);
  EXPECT_GE(src->statistics().recoveries, 1u);
}

TEST_F(SideBySide, StopGivesTheControlPrivilegeBack) {
  FakeCamera cam("127.0.0.1", "REL01");
  ASSERT_TRUE(cam.running());
  serve_side_by_side(cam, AravisPixelFormat::kMono8);
  auto src = make_source(config("REL01", AravisPixelFormat::kMono8));
  ASSERT_TRUE(src->start().is_ok());
  EXPECT_GE(collect(*src, seconds(10), [](const AravisStereoFrame& f) { return f.sequence < 2; }), 1);
  src->stop();
  // Another client gets control at once (not after the 3 s heartbeat timeout).
  GError* e = nullptr;
  ArvCamera* other = arv_camera_new("127.0.0.1", &e);
  ASSERT_NE(other, nullptr) << (e != nullptr ? e->message : "");
  EXPECT_TRUE(arv_gv_device_is_controller(ARV_GV_DEVICE(arv_camera_get_device(other))));
  g_object_unref(other);
  // And the source can start again on the same camera.
  ASSERT_TRUE(src->start().is_ok());
  EXPECT_GE(collect(*src, seconds(10), [](const AravisStereoFrame& f) { return f.sequence < 2; }), 1);
}

TEST_F(SideBySide, LostPacketsAreAskedForAgainAndIncompleteFramesNeverDelivered) {
  FakeCamera cam("127.0.0.1", "LOSS01");
  ASSERT_TRUE(cam.running());
  serve_side_by_side(cam, AravisPixelFormat::kRgb8);
  // About 740 packets per 900x375 RGB frame: at 0.05 % lost, ~30 % of the frames lose one.
  cam.set_lost_ratio(0.0005);
  for (AravisPacketResend resend : {AravisPacketResend::kAlways, AravisPacketResend::kNever}) {
    AravisConfig c = config("LOSS01", AravisPixelFormat::kRgb8);
    c.packet_resend = resend;
    auto src = make_source(c);
    const Status st = src->start();
    ASSERT_TRUE(st.is_ok()) << st.to_string();
    int bad = 0, good = 0;
    const int n = collect(*src, seconds(25), [&](const AravisStereoFrame& f) {
      const int sl = which_scene(f.left, true, AravisPixelFormat::kRgb8);
      if (sl < 0 || sl != which_scene(f.right, false, AravisPixelFormat::kRgb8)) ++bad;
      ++good;
      // Keep going (bounded by the 25 s above) until a frame has failed and, with
      // resend on, Aravis has asked for a packet again: whether a given lost packet
      // triggers a request depends on where in the frame it falls (a lost trailing
      // packet only times the frame out), so one failed frame is not always enough.
      const auto cs = src->statistics().cameras[0];
      const bool want_request = resend == AravisPacketResend::kAlways && cs.resend_requests == 0;
      return good < 10 || cs.frames_failed == 0 || want_request;
    });
    const auto s = src->statistics().cameras[0];
    std::printf("[ stats    ] resend %s: %d delivered, %llu completed, %llu failed, %llu packets missing, "
                "%llu resend requests, %llu resent\n",
                to_string(resend), n, static_cast<unsigned long long>(s.frames_completed),
                static_cast<unsigned long long>(s.frames_failed), static_cast<unsigned long long>(s.packets_missing),
                static_cast<unsigned long long>(s.resend_requests), static_cast<unsigned long long>(s.packets_resent));
    EXPECT_GE(n, 5);
    EXPECT_EQ(bad, 0) << "an incomplete frame was delivered";
    EXPECT_GT(s.packets_missing, 0u);
    EXPECT_GT(s.frames_failed, 0u);
    if (resend == AravisPacketResend::kAlways) {
      EXPECT_TRUE(s.packet_resend);
      EXPECT_GT(s.resend_requests, 0u);
      // Aravis 0.8's fake camera cannot answer resend requests: its GVCP handler
      // has no PACKETRESEND case ("Unknown command") and it keeps no sent frame,
      // so packets_resent stays 0 here (docs/CAPTURE.md, "Packet resend"); a real
      // camera answers them and the frame completes. If this fails, the fake
      // camera answers now: assert recovered packets instead.
      EXPECT_EQ(s.packets_resent, 0u);
    } else {
      EXPECT_FALSE(s.packet_resend);
      EXPECT_EQ(s.resend_requests, 0u);
    }
    EXPECT_EQ(src->statistics().losses, 0u) << "a lossy link is not a lost camera";
  }
}

}  // namespace
}  // namespace depthcue::capture
