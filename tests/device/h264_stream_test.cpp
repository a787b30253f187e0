// H.264 streams end to end: an in-process depthcued on loopback, the host SDK's
// subscription and FrameDecoder. Every subscription starts on a keyframe with
// its parameter sets, subscribers with the same settings share one encoder, a
// late subscriber shows a clean picture within one refresh period of its first
// frame, and bad settings are refused naming the field.
#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <string>
#include <vector>

#include "depthcue/host/device.h"
#include "depthcue/host/frame_decoder.h"
#include "service_fixture.h"

namespace depthcue::testing {
namespace {

using Clock = std::chrono::steady_clock;

// A moving test pattern and no depth-cue processor: every frame is the plain
// picture, so the frames come at the camera's rate even where the enhancement
// would be slow (a sanitizer build on a busy machine); the H.264 path is the
// same for plain and enhanced frames.
std::unique_ptr<TestService> moving_service() {
  ServiceConfig c;
  c.width = 320;
  c.height = 240;
  c.fps = 20;
  c.still = false;  // a moving picture: P-frames with motion, not copies
  c.wait_enhanced = false;
  c.adjust = [](device::ServiceOptions& o) {
    o.wrap_processors = [](device::ProcessorFactory f) {
      f.make = nullptr;
      return f;
    };
  };
  return TestService::start(std::move(c));
}

protocol::SubscribeOptions h264_options(int refresh_frames, int bitrate_kbps = 2000) {
  protocol::SubscribeOptions o;
  o.stream = protocol::StreamKind::kEnhanced;
  o.codec = protocol::Codec::kH264;
  o.queue_depth = protocol::kMaxQueueDepth;
  o.h264_bitrate_kbps = bitrate_kbps;
  o.h264_refresh_frames = refresh_frames;
  return o;
}

bool has_unit(const host::Frame& f, int type) {
  for (const auto& u : host::h264_nal_units(f))
    if (u.type == type) return true;
  return false;
}

TEST(H264Stream, ASubscriptionStartsOnAKeyframeAndEveryFrameDecodes) {
  auto t = moving_service();
  ASSERT_TRUE(t);
  Status st;
  auto dev = host::Device::connect(t->uri, {}, &st);
  ASSERT_TRUE(dev) << st.to_string();
  ASSERT_TRUE(dev->info().capabilities.has_codec(protocol::Codec::kH264));
  const int refresh = 5;
  auto sub = dev->subscribe(h264_options(refresh), &st, 64);
  ASSERT_TRUE(sub) << st.to_string();
  EXPECT_EQ(2000 / 15, sub->options().h264_vbv_buffer_kbit);  // the default resolved by the device
  host::FrameDecoder decoder;
  host::Frame f;
  int frames = 0, pictures = 0, keyframes = 0, first_picture = -1;
  std::uint64_t last_seq = 0;
  while (frames < 3 * refresh) {
    ASSERT_TRUE(sub->next(&f, milliseconds(10000))) << "frame " << frames;
    EXPECT_EQ(protocol::Codec::kH264, f.meta.codec);
    EXPECT_EQ(320, f.meta.width_px);
    if (frames == 0) {
      EXPECT_TRUE(f.meta.keyframe) << "a subscription starts on a keyframe";
      EXPECT_TRUE(has_unit(f, 7) && has_unit(f, 8)) << "the first frame carries the SPS and the PPS";
    } else {
      EXPECT_EQ(last_seq + 1, f.meta.output_sequence) << "every frame of the stream, none skipped";
    }
    last_seq = f.meta.output_sequence;
    EXPECT_EQ(f.meta.keyframe, has_unit(f, 7)) << "SPS with every keyframe, only there";
    keyframes += f.meta.keyframe;
    ImageU8 rgb;
    bool got = false;
    const Status ds = decoder.decode(f, &rgb, &got);
    EXPECT_TRUE(ds.is_ok()) << ds.to_string();
    if (got) {
      EXPECT_EQ(320, rgb.width());
      EXPECT_EQ(240, rgb.height());
      if (first_picture < 0) first_picture = frames;
      ++pictures;
    }
    ++frames;
  }
  EXPECT_GE(keyframes, 2);
  // The first frame is the stream's IDR (the first subscriber) or a refresh
  // start: a clean picture within one refresh period, then every frame.
  ASSERT_GE(first_picture, 0);
  EXPECT_LT(first_picture, refresh);
  EXPECT_EQ(frames - first_picture, pictures);
}

TEST(H264Stream, SubscribersWithTheSameSettingsShareOneEncoderAndALateOneJoins) {
  auto t = moving_service();
  ASSERT_TRUE(t);
  Status st;
  auto dev = host::Device::connect(t->uri, {}, &st);
  ASSERT_TRUE(dev) << st.to_string();
  const int refresh = 6;
  auto first = dev->subscribe(h264_options(refresh), &st, 64);
  ASSERT_TRUE(first) << st.to_string();
  std::map<std::uint64_t, std::vector<std::uint8_t>> seen;  // output_sequence -> payload
  host::Frame f;
  for (int i = 0; i < 2 * refresh + 3; ++i) {  // the stream is past its IDR and a refresh or two
    ASSERT_TRUE(first->next(&f, milliseconds(10000)));
    seen[f.meta.output_sequence] = f.payload;
  }
  // A second client joins mid-stream with the same settings.
  auto dev2 = host::Device::connect(t->uri, {}, &st);
  ASSERT_TRUE(dev2) << st.to_string();
  const auto joined = Clock::now();
  auto late = dev2->subscribe(h264_options(refresh), &st, 64);
  ASSERT_TRUE(late) << st.to_string();
  host::FrameDecoder decoder;
  int frames = 0, first_picture = -1, shared = 0;
  double first_picture_ms = -1;
  while (frames < 3 * refresh && first_picture < 0) {
    ASSERT_TRUE(late->next(&f, milliseconds(10000)));
    if (frames == 0) EXPECT_TRUE(f.meta.keyframe) << "the late subscription starts on a keyframe";
    ImageU8 rgb;
    bool got = false;
    EXPECT_TRUE(decoder.decode(f, &rgb, &got).is_ok());
    if (got) {
      first_picture = frames;
      first_picture_ms = std::chrono::duration<double, std::milli>(Clock::now() - joined).count();
    }
    ++frames;
    // The same frame through the first subscription: the same bytes (one encoder).
    host::Frame g;
    while (seen.count(f.meta.output_sequence) == 0 && first->next(&g, milliseconds(10000)))
      seen[g.meta.output_sequence] = g.payload;
    ASSERT_EQ(1u, seen.count(f.meta.output_sequence));
    EXPECT_EQ(seen[f.meta.output_sequence], f.payload) << "frame " << f.meta.output_sequence;
    ++shared;
  }
  ASSERT_GE(first_picture, 0) << "no picture in " << frames << " frames";
  // The keyframe is its first frame; the refresh that starts there sweeps the
  // picture in one period.
  EXPECT_LT(first_picture, refresh);
  EXPECT_GT(shared, 0);
  std::printf("late subscriber: first picture at its frame %d, %.0f ms after subscribing (%d-frame refresh, "
              "%.0f fps source)\n",
              first_picture, first_picture_ms, refresh, 20.0);
}

TEST(H264Stream, BadSettingsAreRefusedNamingTheField) {
  auto t = moving_service();
  ASSERT_TRUE(t);
  Status st;
  auto dev = host::Device::connect(t->uri, {}, &st);
  ASSERT_TRUE(dev) << st.to_string();
  struct Case {
    void (*bend)(protocol::SubscribeOptions&);
    const char* field;
  } cases[] = {
      {[](protocol::SubscribeOptions& o) { o.h264_bitrate_kbps = 99; }, "subscribe.h264_bitrate_kbps"},
      {[](protocol::SubscribeOptions& o) { o.h264_bitrate_kbps = 100001; }, "subscribe.h264_bitrate_kbps"},
      {[](protocol::SubscribeOptions& o) { o.h264_vbv_buffer_kbit = 5; }, "subscribe.h264_vbv_buffer_kbit"},
      {[](protocol::SubscribeOptions& o) { o.h264_refresh_frames = 1; }, "subscribe.h264_refresh_frames"},
      {[](protocol::SubscribeOptions& o) { o.h264_refresh_frames = 301; }, "subscribe.h264_refresh_frames"},
      {[](protocol::SubscribeOptions& o) { o.max_rate_fps = 10; }, "subscribe.max_rate_fps"},
      {[](protocol::SubscribeOptions& o) { o.stream = protocol::StreamKind::kDisparity; }, "subscribe.codec"},
  };
  for (const auto& c : cases) {
    protocol::SubscribeOptions o = h264_options(7);
    c.bend(o);
    auto sub = dev->subscribe(o, &st, 4);
    EXPECT_FALSE(sub) << c.field;
    EXPECT_EQ(StatusCode::kInvalidArgument, st.code()) << st.to_string();
    EXPECT_NE(std::string::npos, st.message().find(c.field)) << st.message();
  }
  host::Frame f;
  st = dev->snapshot(protocol::StreamKind::kEnhanced, protocol::Codec::kH264, &f, milliseconds(5000));
  EXPECT_EQ(StatusCode::kInvalidArgument, st.code()) << st.to_string();
  EXPECT_NE(std::string::npos, st.message().find("snapshot.codec")) << st.message();

  // Two encoders device-wide: a third distinct setting is refused, naming those
  // in use; one that shares an encoder is not.
  auto a = dev->subscribe(h264_options(7, 1000), &st, 4);
  ASSERT_TRUE(a) << st.to_string();
  auto b = dev->subscribe(h264_options(7, 2000), &st, 4);
  ASSERT_TRUE(b) << st.to_string();
  auto c = dev->subscribe(h264_options(7, 3000), &st, 4);
  EXPECT_FALSE(c);
  EXPECT_EQ(StatusCode::kUnavailable, st.code()) << st.to_string();
  EXPECT_NE(std::string::npos, st.message().find("subscribe.h264_bitrate_kbps")) << st.message();
  EXPECT_NE(std::string::npos, st.message().find("1000 kbit/s")) << st.message();
  auto d = dev->subscribe(h264_options(7, 2000), &st, 4);
  EXPECT_TRUE(d) << st.to_string();
  // The service still streams to the accepted ones.
  EXPECT_TRUE(a->next(&f, milliseconds(10000)));
  EXPECT_EQ(protocol::Codec::kH264, f.meta.codec);
}

}  // namespace
}  // namespace depthcue::testing
