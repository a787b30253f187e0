#include "depthcue_src.h"

#include <gst/video/video.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "depthcue/host/device.h"
#include "exposure_clock.h"
#include "frame_caps.h"
#include "source_settings.h"

GST_DEBUG_CATEGORY_STATIC(depthcue_src_debug);
#define GST_CAT_DEFAULT depthcue_src_debug

namespace {

using namespace depthcue;

constexpr const char* kDefaultUri = "tcp://127.0.0.1:7530";
/// Frames the SDK keeps for the element (latest wins): few, for a display's latency.
constexpr int kHostQueueFrames = 2;
/// H.264: more, since an access unit lost costs every picture up to the next
/// intra refresh (the element then waits for one).
constexpr int kHostQueueAccessUnits = 8;
/// How often create() looks up from waiting for a frame (unlock, a failed connection).
constexpr std::chrono::milliseconds kPollInterval{50};

enum {
  PROP_0,
  PROP_URI,
  PROP_STREAM,
  PROP_CODEC,
  PROP_FOCUS_M,
  PROP_EFFECTS,
  PROP_CREDENTIALS_FILE,
  PROP_JPEG_QUALITY,
  PROP_MAX_RATE_FPS,
};

enum SrcStream { kStreamEnhanced = 0, kStreamRawLeft = 1, kStreamDisparity = 2 };
enum SrcCodec { kCodecJpeg = 0, kCodecRaw = 1, kCodecH264 = 2 };

GType stream_enum_type() {
  static gsize type = 0;
  if (g_once_init_enter(&type)) {
    static const GEnumValue values[] = {
        {kStreamEnhanced, "The depth-cue enhanced picture", "enhanced"},
        {kStreamRawLeft, "The left camera's picture (rectified), without depth cues", "raw-left"},
        {kStreamDisparity, "The refined disparity (raw only: GRAY16_LE, 1/16 px, 0 = missing)", "disparity"},
        {0, nullptr, nullptr}};
    g_once_init_leave(&type, g_enum_register_static("GstDepthcueSrcStream", values));
  }
  return type;
}

GType codec_enum_type() {
  static gsize type = 0;
  if (g_once_init_enter(&type)) {
    static const GEnumValue values[] = {{kCodecJpeg, "JPEG (image/jpeg)", "jpeg"},
                                        {kCodecRaw, "Uncompressed (video/x-raw)", "raw"},
                                        {kCodecH264, "H.264 (video/x-h264, byte-stream, one access unit a buffer)",
                                         "h264"},
                                        {0, nullptr, nullptr}};
    g_once_init_leave(&type, g_enum_register_static("GstDepthcueSrcCodec", values));
  }
  return type;
}

// The SDK's names of the element's choices (parsed by the SDK, so that a codec
// it does not know is refused with its own message).
const char* stream_name(int s) {
  switch (s) {
    case kStreamRawLeft: return "raw_left";
    case kStreamDisparity: return "disparity";
    default: return "enhanced";
  }
}
const char* codec_name(int c) {
  switch (c) {
    case kCodecRaw: return "raw";
    case kCodecH264: return "h264";
    default: return "jpeg";
  }
}

// What the SDK's callbacks post to: cleared (under its lock) by stop(), so that
// no callback still queued on an SDK thread touches the element after it.
struct CallbackTarget {
  std::mutex mu;
  GstDepthcueSrc* src = nullptr;
};

struct Settings {
  std::string uri = kDefaultUri;
  int stream = kStreamEnhanced;
  int codec = kCodecJpeg;
  double focus_m = -1;  ///< < 0: leave the device's focus
  std::string effects;  ///< empty: leave the device's effects
  std::string credentials_file;
  int jpeg_quality = 0;
  double max_rate_fps = 0;
};

// The element's C++ state (GObject instance structs hold a pointer to it).
struct State {
  std::mutex mu;  // guards settings, device, latency_min/max, started
  Settings settings;
  std::shared_ptr<host::Device> device;
  std::shared_ptr<CallbackTarget> callbacks;
  bool started = false;
  std::uint64_t latency_min_ns = 0, latency_max_ns = 0;

  // Streaming thread (start, stop, create, negotiate) only.
  std::unique_ptr<host::Subscription> sub;
  std::atomic<bool> flushing{false};
  std::atomic<bool> reconnected{false};  // set by the connection callback: the next buffer is DISCONT
  GstCaps* caps = nullptr;  // the caps of the last frame pushed
  GstVideoInfo info;
  bool raw = false;
  protocol::FrameMeta caps_meta;  // the format fields that made `caps`
  double fps = 0;
  depthcue::gst::ExposureTimestamps stamps;
  depthcue::gst::LatencyTracker latency;
  bool have_sequence = false;
  std::uint64_t last_output_sequence = 0;
  bool need_keyframe = true;  // H.264: wait for an intra refresh before pushing
  std::uint64_t dropped_stale = 0, dropped_before_playing = 0, dropped_before_keyframe = 0;
};

GstCaps* unix_reference_caps() {
  static GstCaps* caps = gst_caps_new_empty_simple("timestamp/x-unix");  // never freed: one per process
  return caps;
}

std::int64_t host_unix_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

gint resource_code(const Status& s) {
  switch (s.code()) {
    case StatusCode::kPermissionDenied: return GST_RESOURCE_ERROR_NOT_AUTHORIZED;
    case StatusCode::kInvalidArgument: return GST_RESOURCE_ERROR_SETTINGS;
    case StatusCode::kNotFound: return GST_RESOURCE_ERROR_NOT_FOUND;
    case StatusCode::kUnavailable:
    case StatusCode::kTimeout: return GST_RESOURCE_ERROR_OPEN_READ;
    default: return GST_RESOURCE_ERROR_FAILED;
  }
}

}  // namespace

struct _GstDepthcueSrc {
  GstPushSrc parent;
  State* state;
};

G_DEFINE_TYPE(GstDepthcueSrc, gst_depthcue_src, GST_TYPE_PUSH_SRC)
GST_ELEMENT_REGISTER_DEFINE(depthcuesrc, "depthcuesrc", GST_RANK_NONE, GST_TYPE_DEPTHCUE_SRC)

namespace {

GstStaticPadTemplate src_template =
    GST_STATIC_PAD_TEMPLATE("src", GST_PAD_SRC, GST_PAD_ALWAYS, GST_STATIC_CAPS(DEPTHCUE_GST_SRC_CAPS));

// Posts an ERROR, WARNING or INFO message whose details structure names the
// event ("depthcue-event" = event) and, if given, its reason.
void post(GstDepthcueSrc* src, GstMessageType type, GQuark domain, gint code, const std::string& text,
          const std::string& debug, const char* event, const std::string& reason = {}) {
  GstStructure* details = gst_structure_new("details", "depthcue-event", G_TYPE_STRING, event, nullptr);
  if (!reason.empty()) gst_structure_set(details, "reason", G_TYPE_STRING, reason.c_str(), nullptr);
  gst_element_message_full_with_details(GST_ELEMENT(src), type, domain, code, g_strdup(text.c_str()),
                                        debug.empty() ? nullptr : g_strdup(debug.c_str()), __FILE__, GST_FUNCTION,
                                        __LINE__, details);
}

void post_status_error(GstDepthcueSrc* src, const Status& s, const std::string& uri, const char* event) {
  post(src, GST_MESSAGE_ERROR, GST_RESOURCE_ERROR, resource_code(s), s.message(), "depthcue camera " + uri, event,
       s.to_string());
}

// focus-m and effects on a connected device, as one update each; the first refusal.
Status apply_controls(host::Device* dev, double focus_m, const std::string& effects) {
  std::vector<std::string> assignments;
  if (Status s = depthcue::gst::effects_assignments(effects, &assignments); !s.is_ok()) return s;
  if (focus_m >= 0)
    if (Status s = dev->set_focus_distance_m(static_cast<float>(focus_m)); !s.is_ok()) return s;
  if (!assignments.empty())
    if (Status s = dev->set(assignments); !s.is_ok()) return s;
  return Status::ok();
}

void on_connection(GstDepthcueSrc* src, const std::string& uri, host::ConnectionState st, const std::string& why) {
  switch (st) {
    case host::ConnectionState::kReconnecting:
      post(src, GST_MESSAGE_WARNING, GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_READ,
           "Lost the connection to the depthcue camera at " + uri + "; the SDK is reconnecting: " + why, {},
           "reconnecting", why);
      break;
    case host::ConnectionState::kConnected:
      src->state->reconnected = true;
      post(src, GST_MESSAGE_INFO, GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_READ,
           "Reconnected to the depthcue camera at " + uri + "; the stream resumes", {}, "reconnected");
      break;
    case host::ConnectionState::kFailed:
      // create() turns it into an ERROR (it sees the state); warn now with the reason.
      post(src, GST_MESSAGE_WARNING, GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_READ,
           "The connection to the depthcue camera at " + uri + " failed for good: " + why, {}, "failed", why);
      break;
    case host::ConnectionState::kClosed: break;
  }
}

void on_event(GstDepthcueSrc* src, const protocol::Event& e) {
  using K = protocol::Event::Kind;
  const char* name = nullptr;
  switch (e.kind) {
    case K::kCameraLost: name = "camera-lost"; break;
    case K::kCameraBack: name = "camera-back"; break;
    case K::kFrozen: name = e.raised ? "frozen" : "frozen-cleared"; break;
    case K::kLate: name = e.raised ? "late" : "late-cleared"; break;
    case K::kStalled: name = e.raised ? "stalled" : "stalled-cleared"; break;
    case K::kProcessingFault: name = "processing-fault"; break;
    case K::kProcessingRecovered: name = "processing-recovered"; break;
    default: return;  // configuration changes, stream states: nothing a pipeline acts on
  }
  const bool bad = e.kind == K::kCameraLost || e.kind == K::kProcessingFault ||
                   ((e.kind == K::kFrozen || e.kind == K::kLate || e.kind == K::kStalled) && e.raised);
  post(src, bad ? GST_MESSAGE_WARNING : GST_MESSAGE_INFO, GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_READ, e.describe(),
       {}, name, e.text);
}

// --- GObject ---------------------------------------------------------------

void set_property(GObject* object, guint id, const GValue* value, GParamSpec* pspec) {
  GstDepthcueSrc* src = GST_DEPTHCUE_SRC(object);
  State* s = src->state;
  std::shared_ptr<host::Device> dev;
  double focus = -1;
  std::string effects, uri;
  bool control = false, later = false;
  {
    std::lock_guard<std::mutex> lock(s->mu);
    Settings& o = s->settings;
    switch (id) {
      case PROP_URI: o.uri = g_value_get_string(value) ? g_value_get_string(value) : kDefaultUri; later = true; break;
      case PROP_STREAM: o.stream = g_value_get_enum(value); later = true; break;
      case PROP_CODEC: o.codec = g_value_get_enum(value); later = true; break;
      case PROP_CREDENTIALS_FILE:
        o.credentials_file = g_value_get_string(value) ? g_value_get_string(value) : "";
        later = true;
        break;
      case PROP_JPEG_QUALITY: o.jpeg_quality = g_value_get_int(value); later = true; break;
      case PROP_MAX_RATE_FPS: o.max_rate_fps = g_value_get_double(value); later = true; break;
      case PROP_FOCUS_M:
        o.focus_m = g_value_get_double(value);
        focus = o.focus_m;
        control = true;
        break;
      case PROP_EFFECTS:
        o.effects = g_value_get_string(value) ? g_value_get_string(value) : "";
        effects = o.effects;
        control = true;
        break;
      default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); return;
    }
    dev = s->device;
    uri = o.uri;
  }
  if (dev && later)
    GST_WARNING_OBJECT(src, "property '%s' applies from the next start (the element is connected)", pspec->name);
  if (dev && control) {
    // Applied now, outside the lock (a request to the device); a refusal is a
    // WARNING: the stream goes on with the device's settings.
    const Status st = apply_controls(dev.get(), focus, effects);
    if (!st.is_ok())
      post(src, GST_MESSAGE_WARNING, GST_RESOURCE_ERROR, resource_code(st), st.message(), "depthcue camera " + uri,
           "setting-refused", st.to_string());
  }
}

void get_property(GObject* object, guint id, GValue* value, GParamSpec* pspec) {
  State* s = GST_DEPTHCUE_SRC(object)->state;
  std::lock_guard<std::mutex> lock(s->mu);
  const Settings& o = s->settings;
  switch (id) {
    case PROP_URI: g_value_set_string(value, o.uri.c_str()); break;
    case PROP_STREAM: g_value_set_enum(value, o.stream); break;
    case PROP_CODEC: g_value_set_enum(value, o.codec); break;
    case PROP_FOCUS_M: g_value_set_double(value, o.focus_m); break;
    case PROP_EFFECTS: g_value_set_string(value, o.effects.c_str()); break;
    case PROP_CREDENTIALS_FILE: g_value_set_string(value, o.credentials_file.c_str()); break;
    case PROP_JPEG_QUALITY: g_value_set_int(value, o.jpeg_quality); break;
    case PROP_MAX_RATE_FPS: g_value_set_double(value, o.max_rate_fps); break;
    default: G_OBJECT_WARN_INVALID_PROPERTY_ID(object, id, pspec); break;
  }
}

void finalize(GObject* object) {
  GstDepthcueSrc* src = GST_DEPTHCUE_SRC(object);
  if (src->state->caps) gst_caps_unref(src->state->caps);
  delete src->state;
  src->state = nullptr;
  G_OBJECT_CLASS(gst_depthcue_src_parent_class)->finalize(object);
}

// --- GstBaseSrc --------------------------------------------------------------

gboolean src_start(GstBaseSrc* bs) {
  GstDepthcueSrc* src = GST_DEPTHCUE_SRC(bs);
  State* s = src->state;
  Settings o;
  {
    std::lock_guard<std::mutex> lock(s->mu);
    o = s->settings;
  }
  protocol::SubscribeOptions so;
  if (Status st = protocol::parse_stream_kind(stream_name(o.stream), &so.stream); !st.is_ok()) {
    post_status_error(src, st, o.uri, "bad-setting");
    return FALSE;
  }
  if (Status st = protocol::parse_codec(codec_name(o.codec), &so.codec); !st.is_ok()) {
    post(src, GST_MESSAGE_ERROR, GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_SETTINGS,
         std::string("codec ") + codec_name(o.codec) + " is not supported by this host SDK: " + st.message(), {},
         "bad-setting", st.to_string());
    return FALSE;
  }
  so.jpeg_quality = so.codec == protocol::Codec::kJpeg ? o.jpeg_quality : 0;
  so.max_rate_fps = static_cast<float>(o.max_rate_fps);
  std::string field;
  if (Status st = protocol::normalise(&so, &field); !st.is_ok()) {
    post_status_error(src, st, o.uri, "bad-setting");
    return FALSE;
  }
  // focus-m and effects are checked before connecting, so a typo costs no connection.
  std::vector<std::string> effects;
  if (Status st = depthcue::gst::effects_assignments(o.effects, &effects); !st.is_ok()) {
    post_status_error(src, st, o.uri, "bad-setting");
    return FALSE;
  }

  host::ConnectOptions co;
  co.client_name = "depthcuesrc";
  // Credentials as depthcue-ctl and the C ABI take them: the property, else
  // $DEPTHCUE_CREDENTIALS, else none (docs/SECURITY.md).
  co.credentials_file = o.credentials_file;
  if (co.credentials_file.empty())
    if (const char* env = std::getenv("DEPTHCUE_CREDENTIALS")) co.credentials_file = env;
  Status st;
  std::unique_ptr<host::Device> dev = host::Device::connect(o.uri, co, &st);
  if (!dev) {
    post_status_error(src, st, o.uri, "connect-failed");
    return FALSE;
  }
  const protocol::DeviceInfo info = dev->info();
  if (!info.capabilities.codecs.empty() && !info.capabilities.has_codec(so.codec)) {
    std::string offered;
    for (protocol::Codec c : info.capabilities.codecs)
      offered += std::string(offered.empty() ? "" : ", ") + protocol::to_string(c);
    post(src, GST_MESSAGE_ERROR, GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_SETTINGS,
         std::string("the depthcue camera at ") + o.uri + " does not offer codec " + protocol::to_string(so.codec) +
             " (it offers " + offered + ")",
         {}, "bad-setting");
    return FALSE;
  }
  if (st = apply_controls(dev.get(), o.focus_m, o.effects); !st.is_ok()) {
    post_status_error(src, st, o.uri, "setting-refused");
    return FALSE;
  }
  protocol::Statistics stats;
  // Without statistics the latency falls back to the frame period.
  if (!dev->get_statistics(&stats).is_ok()) stats = protocol::Statistics();

  double fps = info.nominal_fps;
  if (so.max_rate_fps > 0 && (fps <= 0 || so.max_rate_fps < fps)) fps = so.max_rate_fps;

  const int host_queue = so.codec == protocol::Codec::kH264 ? kHostQueueAccessUnits : kHostQueueFrames;
  auto sub = dev->subscribe(so, &st, host_queue);
  if (!sub) {
    post_status_error(src, st, o.uri, "subscribe-failed");
    return FALSE;
  }
  const std::string uri = o.uri;
  auto target = std::make_shared<CallbackTarget>();
  target->src = src;
  dev->set_connection_callback([target, uri](host::ConnectionState cs, const std::string& why) {
    std::lock_guard<std::mutex> lock(target->mu);
    if (target->src) on_connection(target->src, uri, cs, why);
  });
  dev->set_event_callback([target](const protocol::Event& e) {
    std::lock_guard<std::mutex> lock(target->mu);
    if (target->src) on_event(target->src, e);
  });

  s->fps = fps;
  s->latency.reset(stats, fps, host_queue + sub->options().queue_depth);
  s->stamps.reset();
  s->have_sequence = false;
  s->reconnected = false;
  s->need_keyframe = true;
  s->dropped_stale = s->dropped_before_playing = s->dropped_before_keyframe = 0;
  if (s->caps) gst_caps_unref(s->caps);
  s->caps = nullptr;
  s->sub = std::move(sub);
  GST_INFO_OBJECT(src, "connected to %s (%s, %dx%d at %.2f fps, role %s); %s %s; latency %.1f ms", uri.c_str(),
                  info.identity.model.c_str(), info.width_px, info.height_px, fps, protocol::to_string(dev->role()),
                  stream_name(o.stream), codec_name(o.codec), s->latency.min_ns() / 1e6);
  std::lock_guard<std::mutex> lock(s->mu);
  s->device = std::shared_ptr<host::Device>(dev.release());
  s->callbacks = target;
  s->latency_min_ns = s->latency.min_ns();
  s->latency_max_ns = s->latency.max_ns();
  s->started = true;
  return TRUE;
}

gboolean src_stop(GstBaseSrc* bs) {
  GstDepthcueSrc* src = GST_DEPTHCUE_SRC(bs);
  State* s = src->state;
  std::shared_ptr<host::Device> dev;
  std::shared_ptr<CallbackTarget> target;
  {
    std::lock_guard<std::mutex> lock(s->mu);
    dev.swap(s->device);
    target.swap(s->callbacks);
    s->started = false;
  }
  if (target) {
    std::lock_guard<std::mutex> lock(target->mu);
    target->src = nullptr;
  }
  s->sub.reset();  // unsubscribes
  if (dev) {
    dev->set_connection_callback(nullptr);
    dev->set_event_callback(nullptr);
  }
  dev.reset();  // disconnects (unless a property change still holds it: then when it is done)
  if (s->caps) gst_caps_unref(s->caps);
  s->caps = nullptr;
  GST_INFO_OBJECT(src, "stopped (dropped: %" G_GUINT64_FORMAT " stale frames, %" G_GUINT64_FORMAT
                       " exposed before playing, %" G_GUINT64_FORMAT " H.264 access units before a keyframe)",
                  s->dropped_stale, s->dropped_before_playing, s->dropped_before_keyframe);
  return TRUE;
}

gboolean src_unlock(GstBaseSrc* bs) {
  GST_DEPTHCUE_SRC(bs)->state->flushing = true;
  return TRUE;
}

gboolean src_unlock_stop(GstBaseSrc* bs) {
  GST_DEPTHCUE_SRC(bs)->state->flushing = false;
  return TRUE;
}

gboolean src_is_seekable(GstBaseSrc*) { return FALSE; }

// The device decides size and format, so the caps come from the first frame
// (create); a renegotiation sends them again.
gboolean src_negotiate(GstBaseSrc* bs) {
  State* s = GST_DEPTHCUE_SRC(bs)->state;
  return s->caps ? gst_base_src_set_caps(bs, s->caps) : TRUE;
}

GstCaps* src_get_caps(GstBaseSrc* bs, GstCaps* filter) {
  State* s = GST_DEPTHCUE_SRC(bs)->state;
  GstCaps* caps = nullptr;
  GstCaps* current = gst_pad_get_current_caps(GST_BASE_SRC_PAD(bs));
  if (current) {
    caps = current;
  } else {
    Settings o;
    std::shared_ptr<host::Device> dev;
    {
      std::lock_guard<std::mutex> lock(s->mu);
      o = s->settings;
      dev = s->device;
    }
    protocol::StreamKind stream;
    protocol::Codec codec;
    if (protocol::parse_stream_kind(stream_name(o.stream), &stream).is_ok() &&
        protocol::parse_codec(codec_name(o.codec), &codec).is_ok()) {
      int w = 0, h = 0;
      double fps = 0;
      if (dev) {
        const protocol::DeviceInfo info = dev->info();
        w = info.width_px;
        h = info.height_px;
        fps = info.nominal_fps;
      }
      caps = depthcue::gst::caps_for_choice(stream, codec, w, h, fps);
    } else {
      caps = gst_pad_get_pad_template_caps(GST_BASE_SRC_PAD(bs));
    }
  }
  if (filter) {
    GstCaps* both = gst_caps_intersect_full(filter, caps, GST_CAPS_INTERSECT_FIRST);
    gst_caps_unref(caps);
    caps = both;
  }
  return caps;
}

gboolean src_query(GstBaseSrc* bs, GstQuery* query) {
  State* s = GST_DEPTHCUE_SRC(bs)->state;
  if (GST_QUERY_TYPE(query) == GST_QUERY_LATENCY) {
    std::lock_guard<std::mutex> lock(s->mu);
    if (!s->started) return FALSE;
    gst_query_set_latency(query, TRUE, s->latency_min_ns, s->latency_max_ns);
    GST_DEBUG_OBJECT(bs, "latency: live, min %" GST_TIME_FORMAT " max %" GST_TIME_FORMAT,
                     GST_TIME_ARGS(s->latency_min_ns), GST_TIME_ARGS(s->latency_max_ns));
    return TRUE;
  }
  return GST_BASE_SRC_CLASS(gst_depthcue_src_parent_class)->query(bs, query);
}

bool same_format(const protocol::FrameMeta& a, const protocol::FrameMeta& b) {
  return a.width_px == b.width_px && a.height_px == b.height_px && a.codec == b.codec &&
         a.pixel_format == b.pixel_format;
}

GstFlowReturn src_create(GstPushSrc* ps, GstBuffer** out) {
  GstDepthcueSrc* src = GST_DEPTHCUE_SRC(ps);
  GstBaseSrc* bs = GST_BASE_SRC(ps);
  State* s = src->state;
  std::shared_ptr<host::Device> dev;
  std::string uri;
  {
    std::lock_guard<std::mutex> lock(s->mu);
    dev = s->device;
    uri = s->settings.uri;
  }
  if (!dev || !s->sub) return GST_FLOW_FLUSHING;
  host::Frame f;
  std::int64_t pts = 0, age = 0;
  for (;;) {
    if (s->flushing) return GST_FLOW_FLUSHING;
    if (!s->sub->next(&f, kPollInterval)) {
      if (dev->state() == host::ConnectionState::kFailed) {
        post(src, GST_MESSAGE_ERROR, GST_RESOURCE_ERROR, GST_RESOURCE_ERROR_READ,
             "The connection to the depthcue camera at " + uri + " failed and is not retried: " + dev->last_error(),
             {}, "failed", dev->last_error());
        return GST_FLOW_ERROR;
      }
      if (s->sub->ended()) return GST_FLOW_EOS;  // the device ended the subscription
      continue;  // no frame yet, or the SDK is reconnecting (it posted a WARNING)
    }
    if (f.meta.stale) {
      // The last good frame repeated while the camera is lost: not a new
      // exposure (its time is the old one). A sink keeps showing the last
      // buffer anyway; the camera-lost WARNING says why nothing new comes.
      ++s->dropped_stale;
      continue;
    }
    GstClock* clock = gst_element_get_clock(GST_ELEMENT(src));
    if (!clock) {  // a pipeline without a clock: no timestamps to map onto
      pts = -1;
      break;
    }
    const depthcue::gst::ClockPair now{static_cast<std::int64_t>(gst_clock_get_time(clock)), host_unix_now_ns()};
    gst_object_unref(clock);
    const std::int64_t exposure_host =
        depthcue::gst::exposure_host_unix_ns(f.meta.capture_time_unix_ns, f.device_clock_offset_ns);
    age = depthcue::gst::frame_age_ns(now, exposure_host);
    const std::int64_t base = static_cast<std::int64_t>(gst_element_get_base_time(GST_ELEMENT(src)));
    if (!s->stamps.pts(depthcue::gst::exposure_pipeline_ns(now, exposure_host), base, &pts)) {
      ++s->dropped_before_playing;  // queued before PLAYING: it would be late at every sink
      continue;
    }
    if (depthcue::gst::is_h264(f.meta.codec)) {
      // An access unit refers to the ones before it: after a gap (frames dropped
      // here or on the way, the start, a reconnection) a decoder can only start
      // again where an intra refresh begins, so the element waits for one.
      if ((s->have_sequence && f.meta.output_sequence != s->last_output_sequence + 1) || s->reconnected.load())
        s->need_keyframe = true;
      if (s->need_keyframe && !f.meta.keyframe) {
        ++s->dropped_before_keyframe;
        continue;
      }
      s->need_keyframe = false;
    }
    break;
  }

  if (!s->caps || !same_format(f.meta, s->caps_meta)) {
    Status st;
    GstCaps* caps = depthcue::gst::caps_for_frame(f.meta, s->fps, &st);
    if (!caps) {
      post(src, GST_MESSAGE_ERROR, GST_STREAM_ERROR, GST_STREAM_ERROR_FORMAT, st.message(), {}, "bad-frame");
      return GST_FLOW_NOT_NEGOTIATED;
    }
    s->raw = f.meta.codec == protocol::Codec::kRaw;
    if (s->raw && !gst_video_info_from_caps(&s->info, caps)) {
      gst_caps_unref(caps);
      post(src, GST_MESSAGE_ERROR, GST_STREAM_ERROR, GST_STREAM_ERROR_FORMAT, "the frame's raw caps do not parse", {},
           "bad-frame");
      return GST_FLOW_NOT_NEGOTIATED;
    }
    if (gst_debug_category_get_threshold(GST_CAT_DEFAULT) >= GST_LEVEL_INFO) {
      gchar* text = gst_caps_to_string(caps);
      GST_INFO_OBJECT(src, "caps %s", text);
      g_free(text);
    }
    if (!gst_base_src_set_caps(bs, caps)) {
      gchar* text = gst_caps_to_string(caps);
      post(src, GST_MESSAGE_ERROR, GST_CORE_ERROR, GST_CORE_ERROR_NEGOTIATION,
           std::string("downstream does not accept the camera's stream (") + text + ")", {}, "not-negotiated");
      g_free(text);
      gst_caps_unref(caps);
      return GST_FLOW_NOT_NEGOTIATED;
    }
    if (s->caps) gst_caps_unref(s->caps);
    s->caps = caps;
    s->caps_meta = f.meta;
  }

  const protocol::FrameMeta meta = f.meta;  // frame_to_buffer may take the payload
  Status st;
  GstBuffer* buf = depthcue::gst::frame_to_buffer(&f, s->raw ? &s->info : nullptr, &st);
  if (!buf) {
    post(src, GST_MESSAGE_ERROR, GST_STREAM_ERROR, GST_STREAM_ERROR_FORMAT, st.message(), {}, "bad-frame");
    return GST_FLOW_ERROR;
  }
  if (pts >= 0) {
    GST_BUFFER_PTS(buf) = static_cast<GstClockTime>(pts);
    GST_BUFFER_DTS(buf) = static_cast<GstClockTime>(pts);  // no reordering: every codec here decodes in order
  }
  if (s->fps > 0) GST_BUFFER_DURATION(buf) = static_cast<GstClockTime>(1e9 / s->fps);
  // H.264: a decoder may start only where an intra refresh begins (SPS, PPS and
  // a recovery point: FrameMeta::keyframe); every other access unit needs the ones before it.
  if (depthcue::gst::is_h264(meta.codec) && !meta.keyframe) GST_BUFFER_FLAG_SET(buf, GST_BUFFER_FLAG_DELTA_UNIT);
  GST_BUFFER_OFFSET(buf) = meta.capture_sequence;
  GST_BUFFER_OFFSET_END(buf) = meta.capture_sequence + 1;
  // A gap in the device's output sequence (frames dropped on the device or here)
  // and the first frame after a reconnection are discontinuities.
  const bool after_reconnect = s->reconnected.exchange(false);
  if (!s->have_sequence || meta.output_sequence != s->last_output_sequence + 1 || after_reconnect)
    GST_BUFFER_FLAG_SET(buf, GST_BUFFER_FLAG_DISCONT);
  s->have_sequence = true;
  s->last_output_sequence = meta.output_sequence;
  // The exposure as the device's clock stamped it (Unix ns), for applications
  // that align it with other data from the device.
  gst_buffer_add_reference_timestamp_meta(buf, unix_reference_caps(),
                                          static_cast<GstClockTime>(meta.capture_time_unix_ns), GST_CLOCK_TIME_NONE);
  if (pts >= 0 && s->latency.observe(age)) {
    {
      std::lock_guard<std::mutex> lock(s->mu);
      s->latency_min_ns = s->latency.min_ns();
      s->latency_max_ns = s->latency.max_ns();
    }
    GST_INFO_OBJECT(src, "frames arrive %.1f ms after their exposure: latency raised", s->latency.min_ns() / 1e6);
    gst_element_post_message(GST_ELEMENT(src), gst_message_new_latency(GST_OBJECT(src)));
  }
  *out = buf;
  return GST_FLOW_OK;
}

}  // namespace

static void gst_depthcue_src_class_init(GstDepthcueSrcClass* klass) {
  GObjectClass* gobject_class = G_OBJECT_CLASS(klass);
  GstElementClass* element_class = GST_ELEMENT_CLASS(klass);
  GstBaseSrcClass* basesrc_class = GST_BASE_SRC_CLASS(klass);
  GstPushSrcClass* pushsrc_class = GST_PUSH_SRC_CLASS(klass);
  GST_DEBUG_CATEGORY_INIT(depthcue_src_debug, "depthcuesrc", 0, "depthcue camera source");

  gobject_class->set_property = set_property;
  gobject_class->get_property = get_property;
  gobject_class->finalize = finalize;

  const auto ready = static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_READY);
  const auto playing =
      static_cast<GParamFlags>(G_PARAM_READWRITE | G_PARAM_STATIC_STRINGS | GST_PARAM_MUTABLE_PLAYING);
  g_object_class_install_property(
      gobject_class, PROP_URI,
      g_param_spec_string("uri", "URI",
                          "The camera: tcp://HOST:PORT, usb://VID:PID or usb://serial/SERIAL (docs/SDK.md)",
                          kDefaultUri, ready));
  g_object_class_install_property(
      gobject_class, PROP_STREAM,
      g_param_spec_enum("stream", "Stream", "Which picture of the camera", stream_enum_type(), kStreamEnhanced, ready));
  g_object_class_install_property(
      gobject_class, PROP_CODEC,
      g_param_spec_enum("codec", "Codec",
                        "How the camera sends it (the disparity stream is raw only; h264 where the SDK and the "
                        "camera offer it)",
                        codec_enum_type(), kCodecJpeg, ready));
  g_object_class_install_property(
      gobject_class, PROP_FOCUS_M,
      g_param_spec_double("focus-m", "Focus distance (m)",
                          "Sets the camera's focus distance, metres, at start and whenever it changes (the camera "
                          "checks the range and names the field when it refuses); < 0: leave the camera's",
                          -1, G_MAXDOUBLE, -1, playing));
  g_object_class_install_property(
      gobject_class, PROP_EFFECTS,
      g_param_spec_string("effects", "Effects",
                          "The depth cues to switch on, the others off: a comma-separated list of dof, contrast, "
                          "usm, desat, or none; empty: leave the camera's. Applied at start and whenever it changes",
                          "", playing));
  g_object_class_install_property(
      gobject_class, PROP_CREDENTIALS_FILE,
      g_param_spec_string("credentials-file", "Credentials file",
                          "A credentials file of depthcue-ctl credentials create (mode 0600; docs/SECURITY.md); "
                          "empty: $DEPTHCUE_CREDENTIALS, else none (enough on a loopback listener)",
                          "", ready));
  g_object_class_install_property(
      gobject_class, PROP_JPEG_QUALITY,
      g_param_spec_int("jpeg-quality", "JPEG quality", "The camera's JPEG quality, 1-100; 0: the camera's default (85)",
                       0, 100, 0, ready));
  g_object_class_install_property(
      gobject_class, PROP_MAX_RATE_FPS,
      g_param_spec_double("max-rate-fps", "Maximum frame rate",
                          "At most this many frames a second from the camera; 0: every frame it processes", 0, 1000, 0,
                          ready));

  gst_element_class_set_static_metadata(element_class, "depthcue camera source", "Source/Video/Network",
                                        "A depthcue stereo camera's live stream (the depth-cue enhanced picture, the "
                                        "left camera's or the disparity) through the depthcue host SDK",
                                        "depthcue");
  gst_element_class_add_static_pad_template(element_class, &src_template);
  gst_type_mark_as_plugin_api(stream_enum_type(), static_cast<GstPluginAPIFlags>(0));
  gst_type_mark_as_plugin_api(codec_enum_type(), static_cast<GstPluginAPIFlags>(0));

  basesrc_class->start = src_start;
  basesrc_class->stop = src_stop;
  basesrc_class->unlock = src_unlock;
  basesrc_class->unlock_stop = src_unlock_stop;
  basesrc_class->is_seekable = src_is_seekable;
  basesrc_class->negotiate = src_negotiate;
  basesrc_class->get_caps = src_get_caps;
  basesrc_class->query = src_query;
  pushsrc_class->create = src_create;
}

static void gst_depthcue_src_init(GstDepthcueSrc* src) {
  src->state = new State();
  gst_video_info_init(&src->state->info);
  gst_base_src_set_live(GST_BASE_SRC(src), TRUE);
  gst_base_src_set_format(GST_BASE_SRC(src), GST_FORMAT_TIME);
  gst_base_src_set_do_timestamp(GST_BASE_SRC(src), FALSE);
}
