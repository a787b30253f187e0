// The pure parts of depthcuesrc (host/gst/src): exposure times as running
// times, caps and buffers of the SDK's frames, the effects property, latency.
#include <gst/gst.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "exposure_clock.h"
#include "frame_caps.h"
#include "source_settings.h"

namespace depthcue::gst {
namespace {

// GStreamer for every test of this program (the pipeline tests too): the gst
// tests' registry in the build tree (not the user's cache; CTest's fixture
// gst_registry builds it first), and the plugin from the build tree.
class GstEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    g_setenv("GST_REGISTRY", DEPTHCUE_GST_REGISTRY, TRUE);
    g_setenv("GST_PLUGIN_PATH", DEPTHCUE_GST_PLUGIN_DIR, TRUE);
    // Scan plugins in this process, not in gst-plugin-scanner: a plugin built
    // under sanitizers loads only into a program built with them.
    g_setenv("GST_REGISTRY_FORK", "no", TRUE);
    gst_init(nullptr, nullptr);
  }
};
::testing::Environment* const kGstEnvironment = ::testing::AddGlobalTestEnvironment(new GstEnvironment);

TEST(GstExposureClock, TheFramesAgeIsTakenFromThePipelineClocksNow) {
  const ClockPair now{5'000'000'000, 1'700'000'000'000'000'000};
  // Exposed 42 ms before now on the host clock: 42 ms before now on the pipeline clock.
  EXPECT_EQ(5'000'000'000 - 42'000'000, exposure_pipeline_ns(now, now.host_unix_ns - 42'000'000));
  // An exposure "after" now (an offset estimate short by the transport time) is now.
  EXPECT_EQ(now.pipeline_ns, exposure_pipeline_ns(now, now.host_unix_ns + 300'000));
}

TEST(GstExposureClock, AHostileStampCannotOverflow) {
  constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
  constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
  EXPECT_EQ(kMax, exposure_host_unix_ns(kMax, 5));
  EXPECT_EQ(kMin, exposure_host_unix_ns(kMin, -5));
  const ClockPair now{5'000'000'000, 1'700'000'000'000'000'000};
  EXPECT_EQ(kMax, frame_age_ns(now, kMin));  // exposed "at the dawn of time"
  EXPECT_EQ(0, frame_age_ns(now, kMax));     // in the far future: now
  EXPECT_LT(exposure_pipeline_ns(now, kMin), 0);  // before any base time: dropped
  EXPECT_EQ(now.pipeline_ns, exposure_pipeline_ns(now, kMax));
  ExposureTimestamps t;
  std::int64_t pts = 0;
  EXPECT_FALSE(t.pts(exposure_pipeline_ns(now, kMin), 0, &pts));
}

TEST(GstExposureClock, RunningTimesRiseAndFramesBeforeTheBaseTimeHaveNone) {
  ExposureTimestamps t;
  std::int64_t pts = -7;
  EXPECT_FALSE(t.pts(999, 1000, &pts));  // exposed before PLAYING
  EXPECT_EQ(-7, pts);
  ASSERT_TRUE(t.pts(1000, 1000, &pts));
  EXPECT_EQ(0, pts);
  ASSERT_TRUE(t.pts(51'000, 1000, &pts));
  EXPECT_EQ(50'000, pts);
  ASSERT_TRUE(t.pts(40'000, 1000, &pts));  // the offset estimate moved back: still after the last
  EXPECT_EQ(50'001, pts);
  ASSERT_TRUE(t.pts(51'000, 1000, &pts));  // equal to the previous: also moved
  EXPECT_EQ(50'002, pts);
  EXPECT_EQ(2u, t.adjusted());
  t.reset();
  ASSERT_TRUE(t.pts(2000, 1000, &pts));  // a new run forgets the last
  EXPECT_EQ(1000, pts);
}

TEST(GstFrameCaps, DisparityIsSixteenthsOfAPixelAndZeroIsMissing) {
  EXPECT_EQ(0, disparity_to_gray16(-1.0f));
  EXPECT_EQ(0, disparity_to_gray16(std::numeric_limits<float>::quiet_NaN()));
  EXPECT_EQ(0, disparity_to_gray16(std::numeric_limits<float>::infinity()));
  EXPECT_EQ(1, disparity_to_gray16(0.0f));   // measured (at infinity): not missing
  EXPECT_EQ(1, disparity_to_gray16(0.01f));
  EXPECT_EQ(40, disparity_to_gray16(2.5f));
  EXPECT_EQ(8192, disparity_to_gray16(512.0f));  // the largest disparity range fits
  EXPECT_EQ(65535, disparity_to_gray16(1e6f));
}

std::string caps_text(GstCaps* c) {
  gchar* s = gst_caps_to_string(c);
  std::string t = s;
  g_free(s);
  gst_caps_unref(c);
  return t;
}

protocol::FrameMeta meta(protocol::Codec codec, protocol::PixelFormat f, int w, int h) {
  protocol::FrameMeta m;
  m.codec = codec;
  m.pixel_format = f;
  m.width_px = w;
  m.height_px = h;
  m.row_stride_bytes =
      codec == protocol::Codec::kRaw ? static_cast<std::uint32_t>(w * protocol::bytes_per_pixel(f)) : 0;
  return m;
}

TEST(GstFrameCaps, EachFormatHasItsCaps) {
  Status st;
  EXPECT_EQ("image/jpeg, width=(int)640, height=(int)480, pixel-aspect-ratio=(fraction)1/1, framerate=(fraction)30/1",
            caps_text(caps_for_frame(meta(protocol::Codec::kJpeg, protocol::PixelFormat::kRgb8, 640, 480), 30, &st)));
  EXPECT_EQ("video/x-raw, format=(string)RGB, width=(int)161, height=(int)9, pixel-aspect-ratio=(fraction)1/1, "
            "framerate=(fraction)0/1",
            caps_text(caps_for_frame(meta(protocol::Codec::kRaw, protocol::PixelFormat::kRgb8, 161, 9), 0, &st)));
  EXPECT_EQ("video/x-raw, format=(string)GRAY16_LE, width=(int)32, height=(int)16, "
            "pixel-aspect-ratio=(fraction)1/1, framerate=(fraction)20/1",
            caps_text(
                caps_for_frame(meta(protocol::Codec::kRaw, protocol::PixelFormat::kDisparityF32, 32, 16), 20, &st)));
  EXPECT_EQ("video/x-raw, format=(string)GRAY8, width=(int)8, height=(int)8, pixel-aspect-ratio=(fraction)1/1, "
            "framerate=(fraction)2997/100",
            caps_text(caps_for_frame(meta(protocol::Codec::kRaw, protocol::PixelFormat::kGray8, 8, 8), 29.97, &st)));
  // A raw frame of a pixel format this element does not know has none.
  protocol::FrameMeta odd = meta(protocol::Codec::kRaw, protocol::PixelFormat::kRgb8, 8, 8);
  odd.pixel_format = static_cast<protocol::PixelFormat>(77);
  EXPECT_EQ(nullptr, caps_for_frame(odd, 0, &st));
  EXPECT_EQ(StatusCode::kBadFormat, st.code());
  // Every caps it makes is within the pad template's.
  GstCaps* tmpl = gst_caps_from_string(DEPTHCUE_GST_SRC_CAPS);
  ASSERT_NE(nullptr, tmpl);
  for (auto f : {protocol::PixelFormat::kRgb8, protocol::PixelFormat::kGray8, protocol::PixelFormat::kDisparityF32}) {
    GstCaps* c = caps_for_frame(meta(protocol::Codec::kRaw, f, 1920, 1080), 60, &st);
    EXPECT_TRUE(gst_caps_is_subset(c, tmpl)) << caps_text(gst_caps_ref(c));
    gst_caps_unref(c);
  }
  GstCaps* j = caps_for_choice(protocol::StreamKind::kEnhanced, protocol::Codec::kJpeg, 1280, 720, 30);
  EXPECT_TRUE(gst_caps_is_subset(j, tmpl));
  gst_caps_unref(j);
  gst_caps_unref(tmpl);
  EXPECT_EQ("video/x-raw, format=(string)GRAY16_LE",
            caps_text(caps_for_choice(protocol::StreamKind::kDisparity, protocol::Codec::kRaw, 0, 0, 0)));
}

GstVideoInfo video_info(GstVideoFormat f, int w, int h) {
  GstVideoInfo info;
  gst_video_info_set_format(&info, f, w, h);
  return info;
}

TEST(GstFrameCaps, RawRowsWithGStreamersStrideAreHandedOverWithoutACopy) {
  host::Frame f;
  f.meta = meta(protocol::Codec::kRaw, protocol::PixelFormat::kRgb8, 4, 3);  // 12-byte rows: GStreamer's stride too
  for (int i = 0; i < 36; ++i) f.payload.push_back(static_cast<std::uint8_t>(i + 1));
  const std::uint8_t* bytes = f.payload.data();
  const GstVideoInfo info = video_info(GST_VIDEO_FORMAT_RGB, 4, 3);
  Status st;
  GstBuffer* b = frame_to_buffer(&f, &info, &st);
  ASSERT_NE(nullptr, b) << st.to_string();
  GstMapInfo map;
  ASSERT_TRUE(gst_buffer_map(b, &map, GST_MAP_READ));
  EXPECT_EQ(bytes, map.data);  // the very bytes the SDK received
  EXPECT_EQ(36u, map.size);
  EXPECT_EQ(36, map.data[35]);
  gst_buffer_unmap(b, &map);
  gst_buffer_unref(b);  // frees them (ASan would see a leak or a double free)
}

TEST(GstFrameCaps, RawRowsOfAnotherStrideAreCopiedRowByRow) {
  host::Frame f;
  f.meta = meta(protocol::Codec::kRaw, protocol::PixelFormat::kRgb8, 5, 2);  // 15-byte rows; GStreamer's are 16
  for (int i = 0; i < 30; ++i) f.payload.push_back(static_cast<std::uint8_t>(100 + i));
  const GstVideoInfo info = video_info(GST_VIDEO_FORMAT_RGB, 5, 2);
  ASSERT_EQ(16, GST_VIDEO_INFO_PLANE_STRIDE(&info, 0));
  Status st;
  GstBuffer* b = frame_to_buffer(&f, &info, &st);
  ASSERT_NE(nullptr, b) << st.to_string();
  GstMapInfo map;
  ASSERT_TRUE(gst_buffer_map(b, &map, GST_MAP_READ));
  ASSERT_EQ(32u, map.size);
  EXPECT_EQ(100, map.data[0]);
  EXPECT_EQ(114, map.data[14]);
  EXPECT_EQ(0, map.data[15]);  // padding
  EXPECT_EQ(115, map.data[16]);
  EXPECT_EQ(129, map.data[30]);
  gst_buffer_unmap(b, &map);
  gst_buffer_unref(b);
}

TEST(GstFrameCaps, DisparityIsConvertedToGray16LittleEndian) {
  host::Frame f;
  f.meta = meta(protocol::Codec::kRaw, protocol::PixelFormat::kDisparityF32, 3, 2);
  const float d[6] = {0.5f, -1.0f, 100.25f, std::nanf(""), 7.0f, 300.0f};
  f.payload.resize(sizeof d);
  std::memcpy(f.payload.data(), d, sizeof d);
  const GstVideoInfo info = video_info(GST_VIDEO_FORMAT_GRAY16_LE, 3, 2);  // rows 6 bytes, stride 8
  Status st;
  GstBuffer* b = frame_to_buffer(&f, &info, &st);
  ASSERT_NE(nullptr, b) << st.to_string();
  GstMapInfo map;
  ASSERT_TRUE(gst_buffer_map(b, &map, GST_MAP_READ));
  const int stride = GST_VIDEO_INFO_PLANE_STRIDE(&info, 0);
  auto at = [&](int x, int y) { return map.data[y * stride + 2 * x] | (map.data[y * stride + 2 * x + 1] << 8); };
  EXPECT_EQ(8, at(0, 0));
  EXPECT_EQ(0, at(1, 0));
  EXPECT_EQ(1604, at(2, 0));
  EXPECT_EQ(0, at(0, 1));
  EXPECT_EQ(112, at(1, 1));
  EXPECT_EQ(4800, at(2, 1));
  gst_buffer_unmap(b, &map);
  gst_buffer_unref(b);
}

TEST(GstFrameCaps, AShortPayloadOrAnotherFormatThanNegotiatedIsRefused) {
  host::Frame f;
  f.meta = meta(protocol::Codec::kRaw, protocol::PixelFormat::kRgb8, 4, 3);
  f.payload.assign(35, 1);
  GstVideoInfo info = video_info(GST_VIDEO_FORMAT_RGB, 4, 3);
  Status st;
  EXPECT_EQ(nullptr, frame_to_buffer(&f, &info, &st));
  EXPECT_EQ(StatusCode::kBadFormat, st.code()) << st.to_string();
  EXPECT_NE(std::string::npos, st.message().find("shorter")) << st.message();
  f.payload.assign(36, 1);
  info = video_info(GST_VIDEO_FORMAT_RGB, 4, 4);
  EXPECT_EQ(nullptr, frame_to_buffer(&f, &info, &st));
  EXPECT_EQ(StatusCode::kInternal, st.code());
  host::Frame j;
  j.meta = meta(protocol::Codec::kJpeg, protocol::PixelFormat::kRgb8, 4, 3);
  EXPECT_EQ(nullptr, frame_to_buffer(&j, nullptr, &st));
  EXPECT_EQ(StatusCode::kBadFormat, st.code());
}

TEST(GstFrameCaps, AJpegIsHandedOverAsItCame) {
  host::Frame f;
  f.meta = meta(protocol::Codec::kJpeg, protocol::PixelFormat::kRgb8, 4, 3);
  f.payload = {0xff, 0xd8, 0xff, 0xe0, 0x00, 0xff, 0xd9};
  const std::uint8_t* bytes = f.payload.data();
  Status st;
  GstBuffer* b = frame_to_buffer(&f, nullptr, &st);
  ASSERT_NE(nullptr, b);
  GstMapInfo map;
  ASSERT_TRUE(gst_buffer_map(b, &map, GST_MAP_READ));
  EXPECT_EQ(bytes, map.data);
  EXPECT_EQ(7u, map.size);
  gst_buffer_unmap(b, &map);
  EXPECT_TRUE(GST_MEMORY_IS_READONLY(gst_buffer_peek_memory(b, 0)));
  gst_buffer_unref(b);
}

TEST(GstSettings, EffectsSwitchTheNamedOnAndTheOthersOff) {
  std::vector<std::string> a;
  ASSERT_TRUE(effects_assignments("dof,contrast", &a).is_ok());
  EXPECT_EQ((std::vector<std::string>{"dof.enabled=on", "contrast.enabled=on", "usm.enabled=off", "desat.enabled=off"}),
            a);
  ASSERT_TRUE(effects_assignments(" desat  usm,", &a).is_ok());
  EXPECT_EQ((std::vector<std::string>{"dof.enabled=off", "contrast.enabled=off", "usm.enabled=on", "desat.enabled=on"}),
            a);
  ASSERT_TRUE(effects_assignments("none", &a).is_ok());
  EXPECT_EQ((std::vector<std::string>{"dof.enabled=off", "contrast.enabled=off", "usm.enabled=off",
                                      "desat.enabled=off"}),
            a);
  ASSERT_TRUE(effects_assignments("", &a).is_ok());
  EXPECT_TRUE(a.empty());  // leave the device's
  ASSERT_TRUE(effects_assignments(" , ", &a).is_ok());
  EXPECT_TRUE(a.empty());
}

TEST(GstSettings, AnUnknownEffectIsRefusedNamingItBounded) {
  std::vector<std::string> a;
  Status st = effects_assignments("dof,sparkle", &a);
  EXPECT_EQ(StatusCode::kInvalidArgument, st.code());
  EXPECT_EQ("effects: 'sparkle' is not an effect (dof, contrast, usm, desat, or none)", st.message());
  st = effects_assignments(std::string(1000, 'x') + "\n\x1b[2J", &a);
  EXPECT_EQ(StatusCode::kInvalidArgument, st.code());
  EXPECT_LT(st.message().size(), 120u) << st.message();
  EXPECT_EQ(std::string::npos, st.message().find('\x1b'));
  st = effects_assignments("none,dof", &a);
  EXPECT_EQ(StatusCode::kInvalidArgument, st.code());
  EXPECT_NE(std::string::npos, st.message().find("'none'")) << st.message();
}

TEST(GstSettings, LatencyStartsFromTheDevicesPipelineAndRisesToTheAgesSeen) {
  protocol::Statistics s;
  LatencyTracker t;
  t.reset(s, 20, 4);  // nothing reported: one frame period
  EXPECT_EQ(50'000'000u, t.min_ns());
  EXPECT_EQ(250'000'000u, t.max_ns());
  s.device_latency_mean_ms = 12.2;
  t.reset(s, 20, 4);
  EXPECT_EQ(13'000'000u, t.min_ns());
  s.exposure_to_sent_p99_ms = 31.5;  // exposure -> sent is preferred
  t.reset(s, 20, 4);
  EXPECT_EQ(32'000'000u, t.min_ns());
  EXPECT_EQ(232'000'000u, t.max_ns());
  // Ages within it change nothing; one above it raises it with 25 % headroom.
  for (int i = 0; i < 20; ++i) EXPECT_FALSE(t.observe(20'000'000 + i * 500'000));
  EXPECT_EQ(32'000'000u, t.min_ns());
  EXPECT_TRUE(t.observe(40'100'000));
  EXPECT_EQ(51'000'000u, t.min_ns());  // ceil(1.25 * 40.1 ms)
  EXPECT_EQ(251'000'000u, t.max_ns());
  EXPECT_FALSE(t.observe(50'000'000));  // within the headroom: no new message
  // Never lowered while running.
  for (int i = 0; i < 20; ++i) EXPECT_FALSE(t.observe(1'000'000));
  EXPECT_EQ(51'000'000u, t.min_ns());
  // An age past a second is a broken timestamp, not a latency to hold every frame back by.
  EXPECT_FALSE(t.observe(LatencyTracker::kMaxAgeNs + 1));
  EXPECT_FALSE(t.observe(std::numeric_limits<std::int64_t>::max()));
  EXPECT_EQ(51'000'000u, t.min_ns());
  EXPECT_TRUE(t.observe(LatencyTracker::kMaxAgeNs));
  EXPECT_EQ(1'250'000'000u, t.min_ns());
  t.reset(protocol::Statistics(), 0, 4);  // nothing known at all
  EXPECT_EQ(0u, t.min_ns());
}

}  // namespace
}  // namespace depthcue::gst
