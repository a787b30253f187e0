// The C ABI over depthcue::host::Device. Errors become codes in one place, fail().
#include "depthcue/host/depthcue_c.h"

#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>

#include "depthcue/host/device.h"
#include "depthcue/protocol/adapter.h"
#include "depthcue/stereo/calibration_file.h"

struct depthcue_device {
  std::unique_ptr<depthcue::host::Device> dev;
};

static_assert(DEPTHCUE_EVENT_FROZEN == static_cast<int>(depthcue::protocol::Event::Kind::kFrozen) + 1 &&
                  DEPTHCUE_EVENT_STALLED == static_cast<int>(depthcue::protocol::Event::Kind::kStalled) + 1,
              "depthcue_event_kind is Event::Kind + 1");
static_assert(DEPTHCUE_PLAIN_DEADLINE == static_cast<int>(depthcue::protocol::PlainReason::kDeadline),
              "depthcue_plain_reason is PlainReason");

struct depthcue_subscription {
  std::unique_ptr<depthcue::host::Subscription> sub;
  depthcue::host::Frame current;  // what the last depthcue_next_frame() handed out
  depthcue_frame_callback callback = nullptr;
  void* user = nullptr;
};

namespace {

using depthcue::Status;
using depthcue::StatusCode;

thread_local std::string g_last_error;

depthcue_status fail(const Status& s) {
  g_last_error = s.is_ok() ? std::string() : s.to_string();
  return static_cast<depthcue_status>(static_cast<int>(s.code()));
}

depthcue_status null_arg(const char* what) {
  return fail(Status(StatusCode::kInvalidArgument, std::string(what) + " is NULL"));
}

depthcue_status put_text(const std::string& text, char* buf, size_t cap, size_t* len) {
  if (len) *len = text.size();
  if (cap > 0 && buf) {
    const size_t n = text.size() < cap ? text.size() : cap - 1;
    std::memcpy(buf, text.data(), n);
    buf[n] = '\0';
  }
  if (!buf || text.size() >= cap)
    return fail(Status(StatusCode::kInvalidArgument,
                       "buffer of " + std::to_string(cap) + " bytes is too small: " + std::to_string(text.size() + 1) +
                           " needed"));
  return fail(Status::ok());
}

void fill(const depthcue::host::Frame& f, depthcue_frame* out) {
  out->subscription_id = f.meta.subscription_id;
  out->stream = static_cast<int>(f.meta.stream);
  out->capture_sequence = f.meta.capture_sequence;
  out->output_sequence = f.meta.output_sequence;
  out->capture_time_unix_ns = f.meta.capture_time_unix_ns;
  out->receive_time_unix_ns = f.receive_time_unix_ns;
  out->width = f.meta.width_px;
  out->height = f.meta.height_px;
  out->pixel_format = static_cast<int>(f.meta.pixel_format);
  out->codec = static_cast<int>(f.meta.codec);
  out->row_stride_bytes = f.meta.row_stride_bytes;
  out->config_generation = f.meta.config_generation;
  out->dropped_on_device = f.meta.subscription_dropped_frames;
  out->data = f.payload.data();
  out->size = f.payload.size();
  out->stale = f.meta.stale ? 1 : 0;
  out->plain = f.meta.plain ? 1 : 0;
  out->plain_reason = static_cast<int>(f.meta.plain_reason);
  out->content_hash = f.meta.content_hash;
  out->age_ms = f.age_ms();
}

Status subscribe_options(int stream, int codec, float rate, depthcue::protocol::SubscribeOptions* o) {
  if (stream < 1 || stream > 3)
    return {StatusCode::kInvalidArgument, "stream = " + std::to_string(stream) + " is not a depthcue_stream"};
  if (codec < 1 || codec > 3)
    return {StatusCode::kInvalidArgument, "codec = " + std::to_string(codec) + " is not a depthcue_codec"};
  o->stream = static_cast<depthcue::protocol::StreamKind>(stream);
  o->codec = static_cast<depthcue::protocol::Codec>(codec);
  o->max_rate_fps = rate;
  return Status::ok();
}

}  // namespace

extern "C" {

const char* depthcue_last_error(void) { return g_last_error.c_str(); }
const char* depthcue_version(void) { return depthcue::protocol::kSoftwareVersion; }

depthcue_status depthcue_connect(const char* uri, depthcue_device** out) {
  if (!uri) return null_arg("uri");
  if (!out) return null_arg("out");
  *out = nullptr;
  Status s;
  depthcue::host::ConnectOptions o;
  o.client_name = "depthcue C ABI";
  auto dev = depthcue::host::Device::connect(uri, o, &s);
  if (!dev) return fail(s);
  *out = new depthcue_device{std::move(dev)};
  return fail(Status::ok());
}

depthcue_status depthcue_connect_with_credentials(const char* uri, const char* credentials_file,
                                                  depthcue_device** out) {
  if (!uri) return null_arg("uri");
  if (!out) return null_arg("out");
  *out = nullptr;
  Status s;
  depthcue::host::ConnectOptions o;
  o.client_name = "depthcue C ABI";
  if (credentials_file) {
    o.credentials_file = credentials_file;
  } else if (const char* env = std::getenv("DEPTHCUE_CREDENTIALS"); env && *env) {
    o.credentials_file = env;
  }
  auto dev = depthcue::host::Device::connect(uri, o, &s);
  if (!dev) return fail(s);
  *out = new depthcue_device{std::move(dev)};
  return fail(Status::ok());
}

const char* depthcue_role(depthcue_device* device) {
  if (!device) return "none";
  return depthcue::protocol::to_string(device->dev->role());
}

void depthcue_disconnect(depthcue_device* device) { delete device; }

int depthcue_is_connected(depthcue_device* device) {
  return device && device->dev->state() == depthcue::host::ConnectionState::kConnected ? 1 : 0;
}

depthcue_status depthcue_get_info_json(depthcue_device* device, char* buf, size_t cap, size_t* len) {
  if (!device) return null_arg("device");
  return put_text(depthcue::protocol::to_json(device->dev->info()), buf, cap, len);
}

depthcue_status depthcue_get_statistics_json(depthcue_device* device, char* buf, size_t cap, size_t* len) {
  if (!device) return null_arg("device");
  depthcue::protocol::Statistics st;
  Status s = device->dev->get_statistics(&st);
  if (!s.is_ok()) return fail(s);
  return put_text(depthcue::protocol::to_json(st), buf, cap, len);
}

depthcue_status depthcue_get(depthcue_device* device, const char* path, char* buf, size_t cap, size_t* len) {
  if (!device) return null_arg("device");
  if (!path) return null_arg("path");
  depthcue::protocol::DeviceConfig c;
  Status s = device->dev->get_config(&c);
  if (!s.is_ok()) return fail(s);
  std::string text;
  s = depthcue::protocol::get_value_text(c, path, &text);
  if (!s.is_ok()) return fail(s);
  return put_text(text, buf, cap, len);
}

depthcue_status depthcue_set(depthcue_device* device, const char* assignment) {
  if (!device) return null_arg("device");
  if (!assignment) return null_arg("assignment");
  return fail(device->dev->set({assignment}));
}

depthcue_status depthcue_set_focus_distance_m(depthcue_device* device, float metres) {
  if (!device) return null_arg("device");
  return fail(device->dev->set_focus_distance_m(metres));
}

depthcue_status depthcue_set_focus_nearest(depthcue_device* device, const float* roi) {
  if (!device) return null_arg("device");
  std::optional<depthcue::FocusRoi> r;
  if (roi) r = depthcue::FocusRoi{roi[0], roi[1], roi[2], roi[3]};
  return fail(device->dev->set_focus_nearest(r));
}

depthcue_status depthcue_set_effect(depthcue_device* device, const char* effect, int on) {
  if (!device) return null_arg("device");
  if (!effect) return null_arg("effect");
  return fail(device->dev->set_effect(effect, on != 0));
}

depthcue_status depthcue_save(depthcue_device* device) {
  if (!device) return null_arg("device");
  return fail(device->dev->save());
}

depthcue_status depthcue_reset(depthcue_device* device) {
  if (!device) return null_arg("device");
  return fail(device->dev->reset());
}

depthcue_status depthcue_load_calibration(depthcue_device* device, const char* path, int save) {
  if (!device) return null_arg("device");
  if (!path) return null_arg("path");
  depthcue::stereo::StereoCalibration c;
  Status s = depthcue::stereo::read_calibration_file(path, &c);
  if (!s.is_ok()) return fail(s);
  s = device->dev->set_calibration(c);
  if (s.is_ok() && save) s = device->dev->save();
  return fail(s);
}

depthcue_status depthcue_clear_calibration(depthcue_device* device) {
  if (!device) return null_arg("device");
  return fail(device->dev->clear_calibration());
}

depthcue_status depthcue_subscribe(depthcue_device* device, int stream, int codec, float max_rate_fps,
                                   int host_queue_depth, depthcue_subscription** out) {
  if (!device) return null_arg("device");
  if (!out) return null_arg("out");
  *out = nullptr;
  depthcue::protocol::SubscribeOptions o;
  Status s = subscribe_options(stream, codec, max_rate_fps, &o);
  if (!s.is_ok()) return fail(s);
  auto sub = device->dev->subscribe(o, &s, host_queue_depth);
  if (!sub) return fail(s);
  auto* h = new depthcue_subscription;
  h->sub = std::move(sub);
  *out = h;
  return fail(Status::ok());
}

depthcue_status depthcue_subscribe_callback(depthcue_device* device, int stream, int codec, float max_rate_fps,
                                            depthcue_frame_callback callback, void* user,
                                            depthcue_subscription** out) {
  if (!device) return null_arg("device");
  if (!out) return null_arg("out");
  if (!callback) return null_arg("callback");
  *out = nullptr;
  depthcue::protocol::SubscribeOptions o;
  Status s = subscribe_options(stream, codec, max_rate_fps, &o);
  if (!s.is_ok()) return fail(s);
  auto sub = device->dev->subscribe(
      o,
      [callback, user](const depthcue::host::Frame& f) {
        depthcue_frame cf;
        fill(f, &cf);
        callback(&cf, user);
      },
      &s);
  if (!sub) return fail(s);
  auto* h = new depthcue_subscription;
  h->sub = std::move(sub);
  h->callback = callback;
  h->user = user;
  *out = h;
  return fail(Status::ok());
}

depthcue_status depthcue_next_frame(depthcue_subscription* sub, int timeout_ms, depthcue_frame* out) {
  if (!sub) return null_arg("subscription");
  if (!out) return null_arg("out");
  if (sub->callback) return fail(Status(StatusCode::kFailedPrecondition, "a callback subscription has no queue"));
  if (timeout_ms < 0) timeout_ms = 0;
  if (!sub->sub->next(&sub->current, std::chrono::milliseconds(timeout_ms))) {
    if (sub->sub->ended()) return fail(Status(StatusCode::kNotFound, "the stream ended"));
    return fail(Status(StatusCode::kTimeout, "no frame within " + std::to_string(timeout_ms) + " ms"));
  }
  fill(sub->current, out);
  return fail(Status::ok());
}

uint64_t depthcue_dropped_on_host(depthcue_subscription* sub) { return sub ? sub->sub->dropped_on_host() : 0; }

uint32_t depthcue_subscription_id(depthcue_subscription* sub) { return sub ? sub->sub->id() : 0; }

depthcue_status depthcue_set_event_callback(depthcue_device* device, depthcue_event_callback callback, void* user) {
  if (!device) return null_arg("device");
  if (!callback) {
    device->dev->set_event_callback(nullptr);
    return fail(Status::ok());
  }
  device->dev->set_event_callback([callback, user](const depthcue::protocol::Event& e) {
    const std::string description = e.describe();
    depthcue_event ce;
    ce.kind = static_cast<int>(e.kind) + 1;
    ce.raised = e.raised ? 1 : 0;
    ce.subscription_id = e.subscription_id;
    ce.stream = static_cast<int>(e.stream);
    ce.event_sequence = e.event_sequence;
    ce.time_unix_ns = e.time_unix_ns;
    ce.duration_ms = e.duration_ms;
    ce.text = e.text.c_str();
    ce.description = description.c_str();
    callback(&ce, user);
  });
  return fail(Status::ok());
}

depthcue_status depthcue_set_picture_watch(depthcue_device* device, int frozen_frames, int frozen_after_ms,
                                           int late_after_ms, int stalled_after_ms) {
  if (!device) return null_arg("device");
  depthcue::host::PictureWatchOptions o = device->dev->picture_watch();
  if (frozen_frames >= 0) o.frozen_frames = frozen_frames;
  if (frozen_after_ms >= 0) o.frozen_after = std::chrono::milliseconds(frozen_after_ms);
  if (late_after_ms >= 0) o.late_after = std::chrono::milliseconds(late_after_ms);
  if (stalled_after_ms >= 0) o.stalled_after = std::chrono::milliseconds(stalled_after_ms);
  return fail(device->dev->set_picture_watch(o));
}

void depthcue_unsubscribe(depthcue_subscription* sub) { delete sub; }

}  // extern "C"
