// depthcuesrc end to end: pipelines (gst_parse_launch in this process, and the
// gst-launch-1.0 and gst-inspect-1.0 programs) against a real depthcued process
// on loopback with its test-pattern camera. They check what a pipeline sees:
// caps, rising timestamps, the buffer count, the latency, the messages of a
// lost connection, and what the element's properties do to the device.
//
// It asks the device through depthcue-ctl, another process, as a field
// installer would; the SDK and the plugin in one process are
// sdk_and_plugin_test.cpp.
#include <gst/app/gstappsink.h>
#include <gst/gst.h>
#include <gst/video/video.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "process.h"

namespace depthcue::testing {
namespace {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
// gst-launch-1.0 and gst-inspect-1.0 are not built with sanitizers and cannot
// load a plugin that is: the tests that run them skip in such a build.
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif
#define SKIP_IF_SANITIZED() \
  if (kSanitized) GTEST_SKIP() << "the GStreamer tools cannot load a plugin built with sanitizers"

const std::string kDaemon = DEPTHCUED_PATH;
const std::string kCtl = DEPTHCUE_CTL_PATH;
const std::string kPluginDir = DEPTHCUE_GST_PLUGIN_DIR;

// depthcued with the test pattern (160x120 at 20 fps, CPU backend) on a
// loopback listener of the test's choosing (port 0: a free one), like
// process.h's Daemon; the same port again for a restart.
class Camera {
 public:
  bool start(const TempDir& dir, const std::string& listen = "tcp://127.0.0.1:0",
             const std::vector<std::string>& extra = {}) {
    static int serial = 0;
    ++serial;
    ready_ = dir.file("gst-ready-" + std::to_string(serial) + ".json");
    log_ = dir.file("gst-depthcued-" + std::to_string(serial) + ".log");
    std::vector<std::string> args = {kDaemon, "--source", "test-pattern", "--size", "160x120", "--fps", "20",
                                     "--listen", listen, "--discovery-port", "0", "--ready-file", ready_,
                                     "--backend", "cpu", "--config-dir", dir.file("cfg")};
    args.insert(args.end(), extra.begin(), extra.end());
    // The H.264 test runs with AddressSanitizer's full unwinding on malloc
    // (tests/gst/CMakeLists.txt); depthcued keeps the fast one, many times cheaper
    // (with it the camera did not start within 20 s on a loaded machine).
    std::vector<std::string> env;
    if (const char* asan = std::getenv("ASAN_OPTIONS"))
      env.push_back(std::string("ASAN_OPTIONS=") + asan + ":fast_unwind_on_malloc=1");
    if (!p_.start(args, dir.file("gst-depthcued.out"), log_, env)) return false;
    if (!eventually([&] { return exists(ready_) || p_.wait(std::chrono::milliseconds(0)) >= 0; },
                    std::chrono::milliseconds(20000)))
      return false;
    if (!exists(ready_)) return false;
    const std::string json = read_text(ready_);
    const auto a = json.find("\"control_uri\": \"") + 16;
    uri_ = json.substr(a, json.find('"', a) - a);
    return true;
  }
  int stop() {
    p_.signal(SIGTERM);
    return p_.wait(std::chrono::milliseconds(15000));
  }
  const std::string& uri() const { return uri_; }
  std::string log() const { return read_text(log_); }

 private:
  ChildProcess p_;
  std::string ready_, log_, uri_;
};

// A message of the bus, as a test looks at it.
struct Message {
  GstMessageType type = GST_MESSAGE_UNKNOWN;
  std::string text, event;  // event: the details' "depthcue-event"
};

// A pipeline from gst_parse_launch whose appsink (if any) is named "sink".
class Pipeline {
 public:
  explicit Pipeline(const std::string& description) {
    GError* e = nullptr;
    pipeline_ = gst_parse_launch(description.c_str(), &e);
    if (e) {
      parse_error_ = e->message;
      g_error_free(e);
    }
    if (pipeline_) {
      sink_ = gst_bin_get_by_name(GST_BIN(pipeline_), "sink");
      bus_ = gst_element_get_bus(pipeline_);
    }
  }
  ~Pipeline() {
    if (pipeline_) gst_element_set_state(pipeline_, GST_STATE_NULL);
    for (GstSample* s : samples_) gst_sample_unref(s);
    if (sink_) gst_object_unref(sink_);
    if (bus_) gst_object_unref(bus_);
    if (pipeline_) gst_object_unref(pipeline_);
  }
  bool ok() const { return pipeline_ && parse_error_.empty(); }
  const std::string& parse_error() const { return parse_error_; }
  GstElement* element() const { return pipeline_; }
  GstElement* source() const { return gst_bin_get_by_name(GST_BIN(pipeline_), "src"); }  // caller unrefs

  GstStateChangeReturn play() { return gst_element_set_state(pipeline_, GST_STATE_PLAYING); }
  // Pulls until `n` samples are held in all, EOS, an error, or `limit`; the number held.
  std::size_t pull(std::size_t n, std::chrono::milliseconds limit = std::chrono::milliseconds(20000)) {
    const auto end = std::chrono::steady_clock::now() + limit;
    while (samples_.size() < n && std::chrono::steady_clock::now() < end && !has_error()) {
      if (GstSample* s = gst_app_sink_try_pull_sample(GST_APP_SINK(sink_), 100 * GST_MSECOND)) {
        samples_.push_back(s);
      } else if (gst_app_sink_is_eos(GST_APP_SINK(sink_))) {
        eos_ = true;
        break;
      }
      drain();
    }
    drain();
    return samples_.size();
  }
  // Waits at most `limit` for EOS (after num-buffers) with nothing more coming.
  bool wait_eos(std::chrono::milliseconds limit = std::chrono::milliseconds(20000)) {
    const auto end = std::chrono::steady_clock::now() + limit;
    while (!eos_ && std::chrono::steady_clock::now() < end) {
      if (GstSample* s = gst_app_sink_try_pull_sample(GST_APP_SINK(sink_), 100 * GST_MSECOND)) samples_.push_back(s);
      else if (gst_app_sink_is_eos(GST_APP_SINK(sink_))) eos_ = true;
      drain();
    }
    return eos_;
  }
  // Reads every message now on the bus.
  void drain() {
    while (GstMessage* m = gst_bus_pop(bus_)) {
      Message out;
      out.type = GST_MESSAGE_TYPE(m);
      GError* e = nullptr;
      gchar* debug = nullptr;
      const GstStructure* details = nullptr;
      if (out.type == GST_MESSAGE_ERROR) {
        gst_message_parse_error(m, &e, &debug);
        gst_message_parse_error_details(m, &details);
      } else if (out.type == GST_MESSAGE_WARNING) {
        gst_message_parse_warning(m, &e, &debug);
        gst_message_parse_warning_details(m, &details);
      } else if (out.type == GST_MESSAGE_INFO) {
        gst_message_parse_info(m, &e, &debug);
        gst_message_parse_info_details(m, &details);
      } else if (out.type == GST_MESSAGE_EOS) {
        bus_eos_ = true;
      } else if (out.type == GST_MESSAGE_LATENCY) {
        ++latency_messages_;
      }
      if (e) {
        out.text = e->message;
        g_error_free(e);
        if (details && gst_structure_has_field(details, "depthcue-event"))
          out.event = gst_structure_get_string(details, "depthcue-event");
        messages_.push_back(out);
      }
      g_free(debug);
      gst_message_unref(m);
    }
  }
  bool has_error() const {
    for (const auto& m : messages_)
      if (m.type == GST_MESSAGE_ERROR) return true;
    return false;
  }
  std::string errors() const { return texts(GST_MESSAGE_ERROR); }
  std::string warnings() const { return texts(GST_MESSAGE_WARNING); }
  std::string texts(GstMessageType t) const {
    std::string all;
    for (const auto& m : messages_)
      if (m.type == t) all += "[" + m.event + "] " + m.text + "\n";
    return all;
  }
  int count(GstMessageType t, const std::string& event) const {
    int n = 0;
    for (const auto& m : messages_) n += m.type == t && m.event == event;
    return n;
  }
  const std::vector<GstSample*>& samples() const { return samples_; }
  bool eos() const { return eos_ || bus_eos_; }
  int latency_messages() const { return latency_messages_; }

 private:
  GstElement* pipeline_ = nullptr;
  GstElement* sink_ = nullptr;
  GstBus* bus_ = nullptr;
  std::string parse_error_;
  std::vector<GstSample*> samples_;
  std::vector<Message> messages_;
  bool eos_ = false, bus_eos_ = false;
  int latency_messages_ = 0;
};

const GstStructure* caps_of(GstSample* s) { return gst_caps_get_structure(gst_sample_get_caps(s), 0); }

int int_field(const GstStructure* st, const char* name) {
  int v = -1;
  gst_structure_get_int(st, name, &v);
  return v;
}

// Checks that every sample has a PTS, each later than the one before, and a duration.
void expect_rising_timestamps(const std::vector<GstSample*>& samples) {
  GstClockTime last = GST_CLOCK_TIME_NONE;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    GstBuffer* b = gst_sample_get_buffer(samples[i]);
    ASSERT_TRUE(GST_BUFFER_PTS_IS_VALID(b)) << "buffer " << i;
    if (last != GST_CLOCK_TIME_NONE) {
      EXPECT_GT(GST_BUFFER_PTS(b), last) << "buffer " << i;
    }
    last = GST_BUFFER_PTS(b);
    EXPECT_TRUE(GST_BUFFER_DURATION_IS_VALID(b)) << "buffer " << i;
  }
}

// Runs a program with the plugin path set (and the test registry); its result.
RunResult run_with_plugin(const std::vector<std::string>& args, const TempDir& dir,
                          std::chrono::milliseconds limit = std::chrono::milliseconds(60000)) {
  static int n = 0;
  const std::string o = dir.file("gst-run" + std::to_string(++n) + ".out");
  const std::string e = dir.file("gst-run" + std::to_string(n) + ".err");
  ChildProcess p;
  RunResult r;
  const char* registry = g_getenv("GST_REGISTRY");
  if (!p.start(args, o, e,
               {"GST_PLUGIN_PATH=" + kPluginDir, std::string("GST_REGISTRY=") + (registry ? registry : "")}))
    return r;
  r.status = p.wait(limit);
  r.out = read_text(o);
  r.err = read_text(e);
  return r;
}

std::vector<std::string> split_words(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> w;
  std::string x;
  while (in >> x) w.push_back(x);
  return w;
}

class DepthcueSrc : public ::testing::Test {
 protected:
  void SetUp() override {
    camera_started_ = true;
    ASSERT_TRUE(camera_.start(dir_, "tcp://127.0.0.1:0", camera_options())) << camera_.log();
  }
  // depthcued's options beyond Camera's.
  virtual std::vector<std::string> camera_options() const { return {}; }
  void TearDown() override {
    if (camera_started_) EXPECT_EQ(0, camera_.stop()) << camera_.log();
  }

  std::string src(const std::string& props = "") const {
    return "depthcuesrc name=src uri=" + camera_.uri() + (props.empty() ? "" : " " + props);
  }
  // The device's value of a configuration path (depthcue-ctl get).
  std::string device_value(const std::string& path) {
    const RunResult r = run({kCtl, "--device", camera_.uri(), "get", path}, dir_);
    if (r.status != 0) return "depthcue-ctl: " + r.err;
    std::string v = r.out;
    while (!v.empty() && (v.back() == '\n' || v.back() == ' ')) v.pop_back();
    return v;
  }

  TempDir dir_;
  Camera camera_;
  bool camera_started_ = false;
};

// The tests that run gst-launch-1.0 or gst-inspect-1.0: in a sanitizer build they
// skip before a camera is started for them.
class DepthcueSrcTools : public DepthcueSrc {
 protected:
  void SetUp() override {
    SKIP_IF_SANITIZED();
    DepthcueSrc::SetUp();
  }
};

TEST_F(DepthcueSrcTools, GstInspectListsTheElementItsPropertiesAndCaps) {
  const RunResult r = run_with_plugin({DEPTHCUE_GST_INSPECT, "depthcuesrc"}, dir_);
  ASSERT_EQ(0, r.status) << r.out << r.err;
  for (const char* s : {"depthcuesrc", "libgstdepthcue.so", "GstPushSrc", "uri", "stream", "codec", "focus-m",
                        "effects", "credentials-file", "jpeg-quality", "max-rate-fps", "enhanced", "raw-left",
                        "disparity", "jpeg", "h264", "image/jpeg", "video/x-raw", "GRAY16_LE", "RGB",
                        "video/x-h264", "byte-stream"})
    EXPECT_NE(std::string::npos, r.out.find(s)) << s << "\n" << r.out;
  // The plugin loads without a complaint (an undefined symbol, a bad licence).
  EXPECT_EQ(std::string::npos, r.err.find("WARNING")) << r.err;
  const RunResult all = run_with_plugin({DEPTHCUE_GST_INSPECT, "depthcue"}, dir_);
  ASSERT_EQ(0, all.status) << all.err;
  EXPECT_NE(std::string::npos, all.out.find("depthcuesrc")) << all.out;
}

TEST_F(DepthcueSrc, JpegFramesWithTheirCapsRisingTimestampsAndTheCount) {
  Pipeline p(src("num-buffers=12") + " ! appsink name=sink sync=false");
  ASSERT_TRUE(p.ok()) << p.parse_error();
  ASSERT_NE(GST_STATE_CHANGE_FAILURE, p.play());
  EXPECT_EQ(12u, p.pull(12)) << p.errors();
  EXPECT_TRUE(p.wait_eos()) << "no EOS after num-buffers";
  EXPECT_EQ(12u, p.samples().size());  // and nothing after it
  EXPECT_EQ("", p.errors());
  const GstStructure* caps = caps_of(p.samples()[0]);
  EXPECT_STREQ("image/jpeg", gst_structure_get_name(caps));
  EXPECT_EQ(160, int_field(caps, "width"));
  EXPECT_EQ(120, int_field(caps, "height"));
  int n = 0, d = 0;
  ASSERT_TRUE(gst_structure_get_fraction(caps, "framerate", &n, &d));
  EXPECT_EQ(20, n / d);
  expect_rising_timestamps(p.samples());
  for (GstSample* s : p.samples()) {
    GstBuffer* b = gst_sample_get_buffer(s);
    GstMapInfo map;
    ASSERT_TRUE(gst_buffer_map(b, &map, GST_MAP_READ));
    ASSERT_GT(map.size, 4u);
    EXPECT_EQ(0xff, map.data[0]);  // a whole JPEG file: SOI ... EOI
    EXPECT_EQ(0xd8, map.data[1]);
    EXPECT_EQ(0xd9, map.data[map.size - 1]);
    gst_buffer_unmap(b, &map);
    // The device's exposure time rides along as a reference timestamp (Unix ns).
    GstCaps* unix_caps = gst_caps_new_empty_simple("timestamp/x-unix");
    GstReferenceTimestampMeta* ref = gst_buffer_get_reference_timestamp_meta(b, unix_caps);
    gst_caps_unref(unix_caps);
    ASSERT_NE(nullptr, ref);
    EXPECT_GT(ref->timestamp, 1'600'000'000ull * GST_SECOND);
  }
  EXPECT_TRUE(GST_BUFFER_FLAG_IS_SET(gst_sample_get_buffer(p.samples()[0]), GST_BUFFER_FLAG_DISCONT));
}

TEST_F(DepthcueSrc, AnswersTheLatencyQueryAsALiveSource) {
  Pipeline p(src() + " ! appsink name=sink sync=true");  // a sink that synchronises asks for the latency
  ASSERT_TRUE(p.ok());
  ASSERT_NE(GST_STATE_CHANGE_FAILURE, p.play());
  ASSERT_GE(p.pull(3), 3u) << p.errors();
  GstElement* s = p.source();
  GstQuery* q = gst_query_new_latency();
  ASSERT_TRUE(gst_element_query(s, q));
  gboolean live = FALSE;
  GstClockTime min = 0, max = 0;
  gst_query_parse_latency(q, &live, &min, &max);
  EXPECT_TRUE(live);
  EXPECT_GT(min, 0u);              // the device's pipeline, or at least a frame period
  EXPECT_GE(max, min + 50 * GST_MSECOND);  // room for at least one queued frame at 20 fps
  gst_query_unref(q);
  // The pipeline's answer includes it.
  q = gst_query_new_latency();
  ASSERT_TRUE(gst_element_query(p.element(), q));
  GstClockTime pmin = 0;
  gst_query_parse_latency(q, &live, &pmin, nullptr);
  EXPECT_TRUE(live);
  EXPECT_GE(pmin, min);
  gst_query_unref(q);
  gst_object_unref(s);
}

TEST_F(DepthcueSrc, ASynchronisingSinkShowsTheFramesTheLatencyCoversTheirAge) {
  // A strict sink (max-lateness 0): a buffer arriving later than PTS + the
  // pipeline's latency is dropped. With the exposure time as PTS and no
  // latency, every frame would be (each is some ms old when it is pushed).
  Pipeline p(src("num-buffers=40") + " ! fakesink name=fs sync=true max-lateness=0 qos=true");
  ASSERT_TRUE(p.ok());
  ASSERT_NE(GST_STATE_CHANGE_FAILURE, p.play());
  GstBus* bus = gst_element_get_bus(p.element());
  GstMessage* m = gst_bus_timed_pop_filtered(bus, 30 * GST_SECOND,
                                             static_cast<GstMessageType>(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  ASSERT_NE(nullptr, m);
  EXPECT_EQ(GST_MESSAGE_EOS, GST_MESSAGE_TYPE(m));
  gst_message_unref(m);
  gst_object_unref(bus);
  GstElement* fs = gst_bin_get_by_name(GST_BIN(p.element()), "fs");
  GstStructure* stats = nullptr;
  g_object_get(fs, "stats", &stats, nullptr);
  guint64 rendered = 0, dropped = 0;
  gst_structure_get_uint64(stats, "rendered", &rendered);
  gst_structure_get_uint64(stats, "dropped", &dropped);
  std::printf("sync sink: %llu rendered, %llu dropped of 40\n", static_cast<unsigned long long>(rendered),
              static_cast<unsigned long long>(dropped));
  EXPECT_EQ(40u, rendered + dropped);
  // Some are lost before the latency has risen to the ages seen, and more on a
  // loaded machine, whose ages jitter past the headroom (15 of 40 were shown on
  // the 2-core machine under other builds, 24 and 40 when quieter).
  EXPECT_GE(rendered, 8u);
  gst_structure_free(stats);
  gst_object_unref(fs);
}

TEST_F(DepthcueSrc, RawRgbOfTheEnhancedAndTheLeftPicture) {
  for (const char* stream : {"enhanced", "raw-left"}) {
    SCOPED_TRACE(stream);
    Pipeline p(src(std::string("codec=raw num-buffers=5 stream=") + stream) + " ! appsink name=sink sync=false");
    ASSERT_TRUE(p.ok());
    ASSERT_NE(GST_STATE_CHANGE_FAILURE, p.play());
    ASSERT_EQ(5u, p.pull(5)) << p.errors();
    EXPECT_TRUE(p.wait_eos());
    GstVideoInfo info;
    ASSERT_TRUE(gst_video_info_from_caps(&info, gst_sample_get_caps(p.samples()[0])));
    EXPECT_EQ(GST_VIDEO_FORMAT_RGB, GST_VIDEO_INFO_FORMAT(&info));
    EXPECT_EQ(160, GST_VIDEO_INFO_WIDTH(&info));
    EXPECT_EQ(120, GST_VIDEO_INFO_HEIGHT(&info));
    expect_rising_timestamps(p.samples());
    GstBuffer* b = gst_sample_get_buffer(p.samples()[0]);
    EXPECT_EQ(GST_VIDEO_INFO_SIZE(&info), gst_buffer_get_size(b));
    GstMapInfo map;
    ASSERT_TRUE(gst_buffer_map(b, &map, GST_MAP_READ));
    std::size_t nonzero = 0;
    for (gsize i = 0; i < map.size; ++i) nonzero += map.data[i] != 0;
    EXPECT_GT(nonzero, map.size / 4);  // a picture, not an empty buffer
    gst_buffer_unmap(b, &map);
  }
}

// A disparity comes only with an enhanced frame; a frame whose enhancement misses
// the frame deadline (150 ms from exposure) goes out as the plain picture, which
// has none. A sanitizer build on a loaded machine missed it with every frame, so
// the stream stayed empty: this camera has no deadline, and each frame is
// enhanced however long it takes.
class DepthcueSrcWithoutDeadline : public DepthcueSrc {
 protected:
  std::vector<std::string> camera_options() const override { return {"--frame-deadline-ms", "0"}; }
};

TEST_F(DepthcueSrcWithoutDeadline, TheDisparityIsGray16InSixteenthsOfAPixel) {
  Pipeline p(src("stream=disparity codec=raw num-buffers=3") + " ! appsink name=sink sync=false");
  ASSERT_TRUE(p.ok());
  ASSERT_NE(GST_STATE_CHANGE_FAILURE, p.play());
  // The first three enhanced frames, after the frame processor is made (off the
  // frame path: seconds in a sanitizer build); the limit only guards against a hang.
  ASSERT_EQ(3u, p.pull(3, std::chrono::milliseconds(180000))) << p.errors() << camera_.log();
  GstVideoInfo info;
  ASSERT_TRUE(gst_video_info_from_caps(&info, gst_sample_get_caps(p.samples()[0])));
  EXPECT_EQ(GST_VIDEO_FORMAT_GRAY16_LE, GST_VIDEO_INFO_FORMAT(&info));
  EXPECT_EQ(160, GST_VIDEO_INFO_WIDTH(&info));
  expect_rising_timestamps(p.samples());
  // A disparity of the same camera through the SDK (depthcue-ctl snapshot, a
  // PFM of float px, < 0 missing) has the range the buffer holds, at 1/16 px.
  const std::string pfm = dir_.file("disparity.pfm");
  const RunResult r = run({kCtl, "--device", camera_.uri(), "snapshot", "--stream", "disparity", pfm}, dir_);
  ASSERT_EQ(0, r.status) << r.err;
  std::ifstream in(pfm, std::ios::binary);
  std::string magic;
  int w = 0, h = 0;
  float scale = 0;
  in >> magic >> w >> h >> scale;
  in.get();
  ASSERT_EQ("Pf", magic);
  ASSERT_EQ(160, w);
  ASSERT_EQ(120, h);
  ASSERT_LT(scale, 0) << "little-endian PFM";
  std::vector<float> d(static_cast<std::size_t>(w) * h);
  in.read(reinterpret_cast<char*>(d.data()), static_cast<std::streamsize>(d.size() * sizeof(float)));
  ASSERT_TRUE(in);
  float lo = 1e9f, hi = -1e9f;
  for (float v : d)
    if (v >= 0) lo = std::min(lo, v), hi = std::max(hi, v);
  GstMapInfo map;
  GstBuffer* b = gst_sample_get_buffer(p.samples()[0]);
  ASSERT_TRUE(gst_buffer_map(b, &map, GST_MAP_READ));
  int vlo = 65536, vhi = -1, measured = 0;
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) {
      const int v = map.data[y * GST_VIDEO_INFO_PLANE_STRIDE(&info, 0) + 2 * x] |
                    (map.data[y * GST_VIDEO_INFO_PLANE_STRIDE(&info, 0) + 2 * x + 1] << 8);
      if (v == 0) continue;
      ++measured;
      vlo = std::min(vlo, v);
      vhi = std::max(vhi, v);
    }
  gst_buffer_unmap(b, &map);
  ASSERT_GT(measured, 160 * 120 / 2);
  // Another frame of a moving pattern: the range, not the pixels, is the same.
  EXPECT_NEAR(lo * 16, vlo, 16 * 2.0 + 1) << "SDK " << lo << "..." << hi << " px, buffer " << vlo << "..." << vhi;
  EXPECT_NEAR(hi * 16, vhi, 16 * 2.0 + 1) << "SDK " << lo << "..." << hi << " px, buffer " << vlo << "..." << vhi;
}

TEST_F(DepthcueSrc, JpegDecodesDownstreamIntoRawVideo) {
  Pipeline p(src("num-buffers=4") + " ! jpegdec ! videoconvert ! video/x-raw,format=BGRx ! appsink name=sink sync=false");
  ASSERT_TRUE(p.ok()) << p.parse_error();
  ASSERT_NE(GST_STATE_CHANGE_FAILURE, p.play());
  ASSERT_EQ(4u, p.pull(4)) << p.errors();
  const GstStructure* caps = caps_of(p.samples()[0]);
  EXPECT_STREQ("BGRx", gst_structure_get_string(caps, "format"));
  EXPECT_EQ(160, int_field(caps, "width"));
  expect_rising_timestamps(p.samples());
}

TEST_F(DepthcueSrcTools, GstLaunchWritesTheFramesToFiles) {
  const std::string pattern = dir_.file("frame-%02d.jpg");
  const RunResult r = run_with_plugin({DEPTHCUE_GST_LAUNCH, "-q", "depthcuesrc", "uri=" + camera_.uri(),
                                       "num-buffers=5", "!", "multifilesink", "location=" + pattern},
                                      dir_);
  ASSERT_EQ(0, r.status) << r.out << r.err;
  for (int i = 0; i < 6; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "frame-%02d.jpg", i);
    const std::string bytes = read_text(dir_.file(name));
    if (i == 5) {
      EXPECT_TRUE(bytes.empty()) << "a sixth file";
      continue;
    }
    ASSERT_GT(bytes.size(), 100u) << name;
    EXPECT_EQ('\xff', bytes[0]);
    EXPECT_EQ('\xd8', bytes[1]);
    EXPECT_EQ('\xd9', bytes.back());
  }
}

// The pipelines of README.md and docs/SDK.md's "GStreamer" section (the lines
// of their code blocks that run gst-launch-1.0 with depthcuesrc), each as
// written but for the camera's address, a fakesink for the display (no screen
// here) and num-buffers (to end: 20, 1 s at 20 fps; for H.264 60, as a
// decoder shows its first clean picture only once an intra refresh has run
// through, and again after any access unit lost on a loaded machine).
TEST_F(DepthcueSrcTools, TheDocumentedPipelinesRun) {
  std::vector<std::string> lines;
  for (const char* doc : {"/README.md", "/docs/SDK.md"}) {
    std::ifstream in(std::string(DEPTHCUE_SOURCE_DIR) + doc);
    ASSERT_TRUE(in) << doc;
    const bool whole = std::string(doc) == "/README.md";
    bool in_section = whole, in_code = false;
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("```", 0) == 0) in_code = !in_code;
      if (!in_code && line.rfind("## ", 0) == 0) in_section = whole || line.find("GStreamer") != std::string::npos;
      const std::size_t at = line.find("gst-launch-1.0 ");
      if (!in_code || !in_section || at == std::string::npos || line.find("depthcuesrc") == std::string::npos)
        continue;
      lines.push_back(line.substr(at));
    }
  }
  ASSERT_GE(lines.size(), 3u) << "the README's and SDK.md's pipelines";
  int ran = 0;
  for (const std::string& line : lines) {
    SCOPED_TRACE(line);
    std::string cmd = std::regex_replace(line, std::regex("uri=[^ ]+"), "uri=" + camera_.uri());
    cmd = std::regex_replace(cmd, std::regex("autovideosink( sync=[a-z]+)?"), "fakesink");
    cmd = std::regex_replace(cmd, std::regex("location=[^ ]+"), "location=" + dir_.file("doc-%02d.out"));
    if (cmd.find("num-buffers=") == std::string::npos)
      cmd = std::regex_replace(cmd, std::regex("depthcuesrc "),
                               cmd.find("codec=h264") == std::string::npos ? "depthcuesrc num-buffers=20 "
                                                                           : "depthcuesrc num-buffers=60 ");
    if (cmd.find("codec=h264") != std::string::npos && cmd.find("avdec_h264") != std::string::npos &&
        !gst_registry_check_feature_version(gst_registry_get(), "avdec_h264", 1, 0, 0)) {
      std::printf("skipped (no avdec_h264 here: gstreamer1.0-libav): %s\n", line.c_str());
      continue;
    }
    std::vector<std::string> args = split_words(cmd);
    args[0] = DEPTHCUE_GST_LAUNCH;
    const RunResult r = run_with_plugin(args, dir_);
    EXPECT_EQ(0, r.status) << cmd << "\n" << r.out << r.err;
    ++ran;
  }
  EXPECT_GE(ran, 3);
}

TEST_F(DepthcueSrc, FocusAndEffectsReachTheDeviceAtStartAndWhilePlaying) {
  Pipeline p(src("focus-m=3.5 effects=dof,desat") + " ! appsink name=sink sync=false");
  ASSERT_TRUE(p.ok());
  ASSERT_NE(GST_STATE_CHANGE_FAILURE, p.play());
  ASSERT_GE(p.pull(2), 2u) << p.errors();
  EXPECT_EQ("3.5", device_value("focus.distance_m"));
  EXPECT_EQ("on", device_value("dof.enabled"));
  EXPECT_EQ("off", device_value("contrast.enabled"));
  EXPECT_EQ("off", device_value("usm.enabled"));
  EXPECT_EQ("on", device_value("desat.enabled"));
  GstElement* s = p.source();
  g_object_set(s, "focus-m", 7.25, "effects", "contrast", nullptr);
  EXPECT_EQ("7.25", device_value("focus.distance_m"));
  EXPECT_EQ("off", device_value("dof.enabled"));
  EXPECT_EQ("on", device_value("contrast.enabled"));
  // A value the device refuses while playing is a WARNING naming the field; the stream goes on.
  g_object_set(s, "focus-m", 1e9, nullptr);
  const std::size_t had = p.samples().size();
  EXPECT_GE(p.pull(had + 2), had + 2) << p.errors();
  EXPECT_EQ(1, p.count(GST_MESSAGE_WARNING, "setting-refused")) << p.warnings();
  EXPECT_NE(std::string::npos, p.warnings().find("focus.distance_m")) << p.warnings();
  EXPECT_EQ("7.25", device_value("focus.distance_m"));
  gst_object_unref(s);
}

// A refusal at start: the state change fails and the ERROR message says why.
std::string start_error(const std::string& description) {
  Pipeline p(description + " ! fakesink");
  if (!p.ok()) return "parse: " + p.parse_error();
  const GstStateChangeReturn r = p.play();
  p.drain();
  if (r != GST_STATE_CHANGE_FAILURE) return "started";
  return p.errors();
}

TEST_F(DepthcueSrc, RefusalsAtStartAreErrorsThatSayWhy) {
  std::string e = start_error(src("effects=dof,sparkle"));
  EXPECT_NE(std::string::npos, e.find("'sparkle' is not an effect")) << e;
  e = start_error(src("focus-m=100000"));
  EXPECT_NE(std::string::npos, e.find("focus.distance_m")) << e;
  e = start_error(src("stream=disparity codec=jpeg"));
  EXPECT_NE(std::string::npos, e.find("subscribe.codec = jpeg is not offered for the disparity stream")) << e;
  e = start_error("depthcuesrc uri=tcp://127.0.0.1:1");
  EXPECT_NE(std::string::npos, e.find("127.0.0.1:1")) << e;
  e = start_error("depthcuesrc uri=bogus://x");
  EXPECT_NE(std::string::npos, e.find("bogus")) << e;
  e = start_error(src("credentials-file=" + dir_.file("no-such.cred")));
  EXPECT_NE(std::string::npos, e.find("no-such.cred")) << e;
}

// H.264 (the camera offers it: x264 on the device): access units with their
// caps, rising timestamps, DELTA_UNIT on all but the intra-refresh starts (the
// first buffer is one: the element waits for one, as the access units before
// PLAYING are dropped), and a decoder downstream shows pictures.
TEST_F(DepthcueSrc, H264AccessUnitsThatADecoderDownstreamShows) {
  Pipeline p(src("codec=h264 num-buffers=30") + " ! appsink name=sink sync=false");
  ASSERT_TRUE(p.ok());
  ASSERT_NE(GST_STATE_CHANGE_FAILURE, p.play()) << (p.drain(), p.errors());
  ASSERT_EQ(30u, p.pull(30)) << p.errors();
  const GstStructure* caps = caps_of(p.samples()[0]);
  EXPECT_STREQ("video/x-h264", gst_structure_get_name(caps));
  EXPECT_STREQ("byte-stream", gst_structure_get_string(caps, "stream-format"));
  EXPECT_STREQ("au", gst_structure_get_string(caps, "alignment"));
  EXPECT_EQ(160, int_field(caps, "width"));
  expect_rising_timestamps(p.samples());
  int keyframes = 0;
  for (std::size_t i = 0; i < p.samples().size(); ++i) {
    GstBuffer* b = gst_sample_get_buffer(p.samples()[i]);
    const bool key = !GST_BUFFER_FLAG_IS_SET(b, GST_BUFFER_FLAG_DELTA_UNIT);
    keyframes += key;
    if (i == 0) {
      EXPECT_TRUE(key) << "the first access unit pushed starts an intra refresh";
    }
    GstMapInfo map;
    ASSERT_TRUE(gst_buffer_map(b, &map, GST_MAP_READ));
    ASSERT_GT(map.size, 4u);
    EXPECT_TRUE(map.data[0] == 0 && map.data[1] == 0 && (map.data[2] == 1 || (map.data[2] == 0 && map.data[3] == 1)))
        << "an Annex-B start code";
    gst_buffer_unmap(b, &map);
  }
  EXPECT_GE(keyframes, 2) << "the intra refresh repeats (every 7 frames by default)";
  EXPECT_LT(keyframes, 30);

  if (!gst_registry_check_feature_version(gst_registry_get(), "avdec_h264", 1, 0, 0)) {
    std::printf("decode not checked: no avdec_h264 here (gstreamer1.0-libav)\n");
    return;
  }
  Pipeline d(src("codec=h264 num-buffers=40") +
             " ! avdec_h264 ! videoconvert ! video/x-raw,format=RGB ! appsink name=sink sync=false");
  ASSERT_TRUE(d.ok()) << d.parse_error();
  ASSERT_NE(GST_STATE_CHANGE_FAILURE, d.play());
  EXPECT_TRUE(d.wait_eos(std::chrono::milliseconds(30000))) << d.errors();
  EXPECT_EQ("", d.errors());
  // The first clean picture comes once an intra refresh has run through (7 access
  // units); an access unit lost on a loaded machine costs the pictures up to the next.
  EXPECT_GE(d.samples().size(), 5u) << "decoded pictures of 40 access units";
  std::printf("h264: %zu pictures decoded of 40 access units\n", d.samples().size());
  ASSERT_FALSE(d.samples().empty());
  EXPECT_EQ(160, int_field(caps_of(d.samples()[0]), "width"));
  expect_rising_timestamps(d.samples());
}

TEST_F(DepthcueSrc, ALostConnectionIsAWarningNotAnEosAndTheStreamResumes) {
  Pipeline p(src() + " ! appsink name=sink sync=false");
  ASSERT_TRUE(p.ok());
  ASSERT_NE(GST_STATE_CHANGE_FAILURE, p.play());
  ASSERT_EQ(3u, p.pull(3)) << p.errors();
  const std::string port = camera_.uri().substr(camera_.uri().rfind(':') + 1);
  ASSERT_EQ(0, camera_.stop()) << camera_.log();
  ASSERT_TRUE(eventually(
      [&] {
        p.drain();
        return p.count(GST_MESSAGE_WARNING, "reconnecting") > 0;
      },
      std::chrono::milliseconds(10000)))
      << p.warnings();
  // The camera comes back on the same address; the SDK reconnects and resubscribes.
  ASSERT_TRUE(camera_.start(dir_, "tcp://127.0.0.1:" + port)) << camera_.log();
  EXPECT_EQ(6u, p.pull(6, std::chrono::milliseconds(30000))) << p.errors() << p.warnings();
  EXPECT_FALSE(p.eos());
  EXPECT_EQ("", p.errors());
  EXPECT_GE(p.count(GST_MESSAGE_INFO, "reconnected"), 1);
  EXPECT_NE(std::string::npos, p.warnings().find(camera_.uri())) << p.warnings();
  expect_rising_timestamps(p.samples());
  // The first buffer after the gap is a discontinuity (the appsink may have
  // queued a few more before the camera stopped: it is one of those after the third).
  int discont = 0;
  for (std::size_t i = 3; i < p.samples().size(); ++i)
    discont += GST_BUFFER_FLAG_IS_SET(gst_sample_get_buffer(p.samples()[i]), GST_BUFFER_FLAG_DISCONT);
  EXPECT_GE(discont, 1);
}

// One element started and stopped again and again (an application switching
// its display on and off) streams every time, and a stop while frames flow
// (with a property being set from another thread) neither hangs nor crashes.
TEST_F(DepthcueSrc, StartsAndStopsAgainAndAgain) {
  Pipeline p(src() + " ! appsink name=sink sync=false");
  ASSERT_TRUE(p.ok());
  GstElement* s = p.source();
  std::atomic<bool> done{false};
  std::thread setter([&] {
    for (int i = 0; !done; ++i) {
      g_object_set(s, "focus-m", 2.0 + (i % 5), nullptr);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  for (int round = 0; round < 4; ++round) {
    SCOPED_TRACE(round);
    const std::size_t had = p.samples().size();
    ASSERT_NE(GST_STATE_CHANGE_FAILURE, p.play());
    EXPECT_GE(p.pull(had + 3), had + 3) << p.errors();
    ASSERT_EQ(GST_STATE_CHANGE_SUCCESS, gst_element_set_state(p.element(), GST_STATE_NULL));
  }
  done = true;
  setter.join();
  gst_object_unref(s);
  EXPECT_EQ("", p.errors());
}

TEST_F(DepthcueSrc, CredentialsGiveTheRoleTheyHold) {
  // A second camera that needs credentials on loopback too, with one viewer key
  // (provisioned as a technician would: depthcue-ctl credentials create).
  TempDir secure;
  const RunResult made = run({kCtl, "credentials", "create", "--role", "viewer", "--key-id", "rear-display", "--out",
                              secure.file("viewer.cred"), "--store", secure.file("store")},
                             secure);
  ASSERT_EQ(0, made.status) << made.err;
  Camera locked;
  ASSERT_TRUE(locked.start(secure, "tcp://127.0.0.1:0",
                           {"--require-credentials", "--credentials-file", secure.file("store")}))
      << locked.log();
  const std::string base = "depthcuesrc name=src uri=" + locked.uri();
  {
    Pipeline p(base + " credentials-file=" + secure.file("viewer.cred") + " num-buffers=3 ! appsink name=sink sync=false");
    ASSERT_NE(GST_STATE_CHANGE_FAILURE, p.play());
    EXPECT_EQ(3u, p.pull(3)) << p.errors();
  }
  // From the environment, as depthcue-ctl takes it.
  g_setenv("DEPTHCUE_CREDENTIALS", secure.file("viewer.cred").c_str(), TRUE);
  {
    Pipeline p(base + " num-buffers=2 ! appsink name=sink sync=false");
    const GstStateChangeReturn r = p.play();
    g_unsetenv("DEPTHCUE_CREDENTIALS");
    ASSERT_NE(GST_STATE_CHANGE_FAILURE, r);
    EXPECT_EQ(2u, p.pull(2)) << p.errors();
  }
  // No credentials: no role, no stream. A viewer may not set the focus.
  std::string e = start_error(base);
  EXPECT_NE(std::string::npos, e.find("no role")) << e;
  e = start_error(base + " credentials-file=" + secure.file("viewer.cred") + " focus-m=3");
  EXPECT_NE(std::string::npos, e.find("needs role installer")) << e;
  EXPECT_EQ(0, locked.stop());
}

}  // namespace
}  // namespace depthcue::testing
