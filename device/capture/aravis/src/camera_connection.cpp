#include "camera_connection.h"

#include <arv.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <thread>

namespace depthcue::capture::detail {
namespace {

// Takes a GError's message and frees it.
std::string take(GError*& e) {
  std::string m = e != nullptr && e->message != nullptr ? e->message : "unknown Aravis error";
  g_clear_error(&e);
  return m;
}

std::string fmt_double(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

bool is_ipv4(const std::string& s) {
  int parts = 0;
  std::size_t i = 0;
  while (i <= s.size()) {
    std::size_t j = s.find('.', i);
    if (j == std::string::npos) j = s.size();
    if (j == i || j - i > 3) return false;
    int v = 0;
    for (std::size_t k = i; k < j; ++k) {
      if (s[k] < '0' || s[k] > '9') return false;
      v = v * 10 + (s[k] - '0');
    }
    if (v > 255) return false;
    ++parts;
    i = j + 1;
  }
  return parts == 4;
}

// Aravis's threads hold one of these each (stream callback, control-lost
// handler); the GDestroyNotify frees it when Aravis is done with it.
struct LinkRef {
  std::shared_ptr<CameraConnection::Link> link;
};
void delete_link_ref(gpointer p) { delete static_cast<LinkRef*>(p); }

// The control-lost handler's LinkRef is made by the opening thread, read by the
// heartbeat thread that emits the signal and freed by the thread that disconnects
// the handler. GLib orders the three with its signal lock, a futex that
// ThreadSanitizer cannot see; this mutex orders them again where it can (the signal
// is rare: the cost is nil). Never destroyed: background releases may outlive statics.
std::mutex& control_lost_mutex() {
  static std::mutex* m = new std::mutex;
  return *m;
}
void delete_link_ref_closure(gpointer p, GClosure*) {
  std::lock_guard<std::mutex> lock(control_lost_mutex());
  delete static_cast<LinkRef*>(p);
}

void on_stream_event(void* user_data, ArvStreamCallbackType type, ArvBuffer*) {
  if (type == ARV_STREAM_CALLBACK_TYPE_BUFFER_DONE) static_cast<LinkRef*>(user_data)->link->waker->notify();
}

void on_control_lost(ArvDevice*, gpointer user_data) {
  std::shared_ptr<CameraConnection::Link> link;
  {
    std::lock_guard<std::mutex> lock(control_lost_mutex());
    link = static_cast<LinkRef*>(user_data)->link;
  }
  link->control_lost.store(true);
  link->waker->notify();
}

// Waits (up to `limit`) until `object`'s only reference is the caller's.
// GObject has no call for this; its reference count is a field of the public
// struct, changed only with atomic operations.
bool wait_for_sole_reference(gpointer object, std::chrono::milliseconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (g_atomic_int_get(&G_OBJECT(object)->ref_count) > 1) {
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

// Frees the GObjects of a connection; runs on its own thread (see release()).
//
// The device must be finalised here, never on its heartbeat thread: its finalizer
// joins that thread, and a thread that joins itself aborts the process (GLib:
// "Resource deadlock avoided"). The heartbeat thread emits control-lost holding a
// reference to the device until the emission's very end, after our handler has
// returned; if the camera dropped the last other reference meanwhile, that emission's
// unref would finalise the device on the heartbeat thread. So this thread keeps a
// reference of its own, disconnects the handler (no later emission takes one), lets
// the camera go, waits for an emission in flight to drop its reference, and drops
// the last one itself.
void teardown(ArvCamera* camera, ArvStream* stream, unsigned long handler, bool stop_acquisition) {
  if (camera != nullptr && stop_acquisition) {
    GError* e = nullptr;
    arv_camera_stop_acquisition(camera, &e);
    g_clear_error(&e);
  }
  if (stream != nullptr) g_object_unref(stream);  // joins the stream thread
  if (camera != nullptr) {
    ArvDevice* device = ARV_DEVICE(g_object_ref(arv_camera_get_device(camera)));
    if (handler != 0) g_signal_handler_disconnect(device, handler);
    g_object_unref(camera);
    // An emission's tail is microseconds; the limit only bounds an unknown holder,
    // which would then finalise the device itself (as without this wait).
    wait_for_sole_reference(device, std::chrono::seconds(5));
    g_object_unref(device);  // joins the heartbeat thread, gives the control privilege back
  }
}

}  // namespace

std::mutex& aravis_system_mutex() {
  static std::mutex* m = new std::mutex;  // never destroyed: background releases may outlive statics
  return *m;
}

std::uint32_t to_arv_pixel_format(AravisPixelFormat f) {
  switch (f) {
    case AravisPixelFormat::kMono8: return ARV_PIXEL_FORMAT_MONO_8;
    case AravisPixelFormat::kRgb8: return ARV_PIXEL_FORMAT_RGB_8_PACKED;
    case AravisPixelFormat::kBayerRg8: return ARV_PIXEL_FORMAT_BAYER_RG_8;
    case AravisPixelFormat::kBayerGr8: return ARV_PIXEL_FORMAT_BAYER_GR_8;
    case AravisPixelFormat::kBayerGb8: return ARV_PIXEL_FORMAT_BAYER_GB_8;
    case AravisPixelFormat::kBayerBg8: return ARV_PIXEL_FORMAT_BAYER_BG_8;
    case AravisPixelFormat::kCurrent: break;
  }
  return 0;
}

AravisPixelFormat from_arv_pixel_format(std::uint32_t f) {
  for (auto p : {AravisPixelFormat::kMono8, AravisPixelFormat::kRgb8, AravisPixelFormat::kBayerRg8,
                 AravisPixelFormat::kBayerGr8, AravisPixelFormat::kBayerGb8, AravisPixelFormat::kBayerBg8})
    if (to_arv_pixel_format(p) == f) return p;
  return AravisPixelFormat::kCurrent;
}

std::vector<DiscoveredCamera> discover_cameras() {
  std::lock_guard<std::mutex> lock(aravis_system_mutex());
  arv_update_device_list();
  std::vector<DiscoveredCamera> out;
  const unsigned n = arv_get_n_devices();
  auto s = [](const char* p) { return std::string(p != nullptr ? p : ""); };
  for (unsigned i = 0; i < n; ++i) {
    out.push_back({s(arv_get_device_id(i)), s(arv_get_device_serial_nbr(i)), s(arv_get_device_address(i)),
                   s(arv_get_device_physical_id(i)), s(arv_get_device_vendor(i)), s(arv_get_device_model(i)),
                   s(arv_get_device_protocol(i))});
  }
  return out;
}

Status resolve_camera(const std::string& selector, const std::vector<DiscoveredCamera>& found,
                      std::string* device_id) {
  std::vector<const DiscoveredCamera*> hits;
  for (const auto& c : found) {
    if (c.id == selector || (!c.serial.empty() && c.serial == selector) ||
        (!c.address.empty() && c.address == selector) ||
        (!c.physical_id.empty() && g_ascii_strcasecmp(c.physical_id.c_str(), selector.c_str()) == 0))
      hits.push_back(&c);
  }
  if (hits.size() == 1) {
    *device_id = hits[0]->id;
    return Status::ok();
  }
  std::string list;
  for (const auto& c : found)
    list += (list.empty() ? "" : ", ") + c.id + " (serial " + c.serial + ", " + c.address + ")";
  if (hits.size() > 1)
    return {StatusCode::kInvalidArgument,
            "camera '" + selector + "' matches " + std::to_string(hits.size()) + " cameras: " + list +
                "; select one by its id"};
  if (is_ipv4(selector)) {
    *device_id = selector;  // Aravis asks the address directly (a camera on another subnet)
    return Status::ok();
  }
  return {StatusCode::kNotFound,
          "camera '" + selector + "' not found (found: " + (list.empty() ? "no camera" : list) + ")"};
}

Status CameraConnection::fail(StatusCode code, const std::string& what) const {
  return {code, camera_label(role_) + " " + device_id_ + ": " + what};
}

std::unique_ptr<CameraConnection> CameraConnection::open(const std::string& device_id, const std::string& role,
                                                         int privilege_wait_ms, std::shared_ptr<CameraWaker> waker,
                                                         const std::atomic<bool>* cancel, Status* status) {
  std::unique_ptr<CameraConnection> out;
  *status = [&]() -> Status {
    std::unique_ptr<CameraConnection> c(new CameraConnection);
    c->device_id_ = device_id;
    c->role_ = role;
    c->link_ = std::make_shared<Link>();
    c->link_->waker = std::move(waker);
    {
      std::lock_guard<std::mutex> lock(aravis_system_mutex());
      GError* e = nullptr;
      c->camera_ = arv_camera_new(device_id.c_str(), &e);
      if (c->camera_ == nullptr) return c->fail(StatusCode::kUnavailable, "cannot be opened: " + take(e));
    }
    ArvDevice* device = arv_camera_get_device(c->camera_);
    c->is_gv_ = arv_camera_is_gv_device(c->camera_);
    if (c->is_gv_) {
      // arv_camera_new asked for control once. A client that died keeps the
      // privilege until the camera's heartbeat timeout: ask again until then.
      ArvGvDevice* gv = ARV_GV_DEVICE(device);
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(privilege_wait_ms);
      while (!arv_gv_device_is_controller(gv)) {
        if (std::chrono::steady_clock::now() >= deadline)
          return c->fail(StatusCode::kUnavailable,
                         "another client holds its control privilege (asked again for " +
                             std::to_string(privilege_wait_ms) + " ms, " +
                             std::to_string(c->privilege_retries_) + " times)");
        if (cancel != nullptr && cancel->load()) return c->fail(StatusCode::kAborted, "opening was cancelled");
        std::this_thread::sleep_for(std::chrono::milliseconds(250));
        ++c->privilege_retries_;
        GError* e = nullptr;
        arv_gv_device_take_control(gv, &e);
        g_clear_error(&e);
      }
    }
    {
      std::lock_guard<std::mutex> lock(control_lost_mutex());
      c->lost_handler_ = g_signal_connect_data(device, "control-lost", G_CALLBACK(on_control_lost),
                                               new LinkRef{c->link_}, delete_link_ref_closure, GConnectFlags(0));
    }
    out = std::move(c);
    return Status::ok();
  }();
  return out;
}

CameraConnection::~CameraConnection() {
  if (camera_ != nullptr || stream_ != nullptr) release(acquiring_);
}

bool CameraConnection::software_trigger_supported() const {
  GError* e = nullptr;
  const bool ok = arv_camera_is_software_trigger_supported(camera_, &e);
  g_clear_error(&e);
  return ok;
}

double CameraConnection::current_frame_rate() const {
  GError* e = nullptr;
  if (!arv_camera_is_frame_rate_available(camera_, &e)) {
    g_clear_error(&e);
    return 0;
  }
  const double r = arv_camera_get_frame_rate(camera_, &e);
  if (e != nullptr) {
    g_clear_error(&e);
    return 0;
  }
  return r;
}

Status CameraConnection::configure(const CameraSettings& s) {
  GError* e = nullptr;
  buffers_ = s.buffers;
  socket_buffer_bytes_ = s.socket_buffer_bytes;
  resend_mode_ = s.packet_resend;
  // A previous client may have left it acquiring.
  arv_camera_stop_acquisition(camera_, &e);
  g_clear_error(&e);

  // --- pixel format (before the region: it changes the payload) ---
  if (s.pixel_format == AravisPixelFormat::kCurrent) {
    const ArvPixelFormat cur = arv_camera_get_pixel_format(camera_, &e);
    if (e != nullptr) return fail(StatusCode::kUnavailable, "reading PixelFormat failed: " + take(e));
    format_ = from_arv_pixel_format(cur);
    if (format_ == AravisPixelFormat::kCurrent) {
      const char* name = arv_camera_get_pixel_format_as_string(camera_, nullptr);
      return fail(StatusCode::kInvalidArgument,
                  std::string("delivers PixelFormat ") + (name != nullptr ? name : "?") +
                      ", which the backend does not take: set aravis format= to mono8, rgb8 or bayer_*");
    }
  } else {
    guint n = 0;
    gint64* avail = arv_camera_dup_available_pixel_formats(camera_, &n, &e);
    g_clear_error(&e);
    const auto want = static_cast<gint64>(to_arv_pixel_format(s.pixel_format));
    bool offered = avail == nullptr;  // a camera that lists nothing: just try
    for (guint i = 0; i < n; ++i) offered = offered || avail[i] == want;
    g_free(avail);
    if (!offered) {
      std::string list;
      const char** names = arv_camera_dup_available_pixel_formats_as_strings(camera_, &n, nullptr);
      for (guint i = 0; names != nullptr && i < n; ++i) list += (i ? ", " : "") + std::string(names[i]);
      g_free(names);
      return fail(StatusCode::kInvalidArgument, std::string("aravis.pixel_format = ") + to_string(s.pixel_format) +
                                                    " is not offered (the camera has: " + list + ")");
    }
    arv_camera_set_pixel_format(camera_, static_cast<ArvPixelFormat>(want), &e);
    if (e != nullptr) return fail(StatusCode::kInvalidArgument, "setting PixelFormat failed: " + take(e));
    if (arv_camera_get_pixel_format(camera_, &e) != static_cast<ArvPixelFormat>(want))
      return fail(StatusCode::kInvalidArgument, std::string("aravis.pixel_format = ") + to_string(s.pixel_format) +
                                                    " did not stick (the camera kept another format)");
    g_clear_error(&e);
    format_ = s.pixel_format;
  }

  // --- region ---
  if (s.region_width > 0 || s.region_height > 0) {
    gint x = 0, y = 0, w = 0, h = 0;
    arv_camera_get_region(camera_, &x, &y, &w, &h, &e);
    g_clear_error(&e);
    const int want_w = s.region_width > 0 ? s.region_width : w;
    const int want_h = s.region_height > 0 ? s.region_height : h;
    // Offsets first (to 0), so that the full width and height fit.
    arv_camera_set_region(camera_, 0, 0, w, h, &e);
    g_clear_error(&e);
    gint wmin = 0, wmax = 0, hmin = 0, hmax = 0;
    arv_camera_get_width_bounds(camera_, &wmin, &wmax, &e);
    g_clear_error(&e);
    arv_camera_get_height_bounds(camera_, &hmin, &hmax, &e);
    g_clear_error(&e);
    const gint winc = std::max(1, static_cast<int>(arv_camera_get_width_increment(camera_, nullptr)));
    const gint hinc = std::max(1, static_cast<int>(arv_camera_get_height_increment(camera_, nullptr)));
    // Aravis does not range-check by default: check the camera's own bounds.
    const bool in_bounds = (wmax <= 0 || (want_w >= wmin && want_w <= wmax && (want_w - wmin) % winc == 0)) &&
                           (hmax <= 0 || (want_h >= hmin && want_h <= hmax && (want_h - hmin) % hinc == 0));
    std::string set_error = in_bounds ? "" : "outside the camera's bounds";
    if (in_bounds) {
      arv_camera_set_region(camera_, 0, 0, want_w, want_h, &e);
      if (e != nullptr) set_error = take(e);
    }
    arv_camera_get_region(camera_, &x, &y, &w, &h, &e);
    g_clear_error(&e);
    if (w != want_w || h != want_h || !set_error.empty()) {
      return fail(StatusCode::kInvalidArgument,
                  "region " + std::to_string(want_w) + "x" + std::to_string(want_h) +
                      (s.side_by_side ? " (2 x aravis.width_px by aravis.height_px)" : " (aravis.width_px x height_px)") +
                      " not accepted: the camera has " + std::to_string(w) + "x" + std::to_string(h) + ", width [" +
                      std::to_string(wmin) + ", " + std::to_string(wmax) + "] step " + std::to_string(winc) +
                      ", height [" + std::to_string(hmin) + ", " + std::to_string(hmax) + "] step " +
                      std::to_string(hinc) + (set_error.empty() ? "" : " (" + set_error + ")"));
    }
  }
  {
    gint x = 0, y = 0;
    arv_camera_get_region(camera_, &x, &y, &width_, &height_, &e);
    if (e != nullptr) return fail(StatusCode::kUnavailable, "reading the region failed: " + take(e));
  }

  // --- exposure and gain (before the frame rate, which a long exposure caps) ---
  exposure_us_ = 0;
  if (s.exposure_us > 0) {
    if (!arv_camera_is_exposure_time_available(camera_, &e)) {
      g_clear_error(&e);
      return fail(StatusCode::kInvalidArgument, "aravis.exposure_us: the camera has no ExposureTime");
    }
    if (arv_camera_is_exposure_auto_available(camera_, nullptr)) {
      arv_camera_set_exposure_time_auto(camera_, ARV_AUTO_OFF, &e);
      g_clear_error(&e);
    }
    double lo = 0, hi = 0;
    arv_camera_get_exposure_time_bounds(camera_, &lo, &hi, &e);
    g_clear_error(&e);
    if (hi > lo && (s.exposure_us < lo || s.exposure_us > hi))
      return fail(StatusCode::kInvalidArgument, "aravis.exposure_us = " + fmt_double(s.exposure_us) +
                                                    " is out of the camera's range [" + fmt_double(lo) + ", " +
                                                    fmt_double(hi) + "]");
    arv_camera_set_exposure_time(camera_, s.exposure_us, &e);
    if (e != nullptr) return fail(StatusCode::kInvalidArgument, "setting ExposureTime failed: " + take(e));
  }
  if (arv_camera_is_exposure_time_available(camera_, nullptr)) {
    exposure_us_ = arv_camera_get_exposure_time(camera_, &e);
    g_clear_error(&e);
  }
  gain_ = -1;
  if (s.gain >= 0) {
    if (!arv_camera_is_gain_available(camera_, &e)) {
      g_clear_error(&e);
      return fail(StatusCode::kInvalidArgument, "aravis.gain: the camera has no Gain");
    }
    if (arv_camera_is_gain_auto_available(camera_, nullptr)) {
      arv_camera_set_gain_auto(camera_, ARV_AUTO_OFF, &e);
      g_clear_error(&e);
    }
    double lo = 0, hi = 0;
    arv_camera_get_gain_bounds(camera_, &lo, &hi, &e);
    g_clear_error(&e);
    if (hi > lo && (s.gain < lo || s.gain > hi))
      return fail(StatusCode::kInvalidArgument, "aravis.gain = " + fmt_double(s.gain) +
                                                    " is out of the camera's range [" + fmt_double(lo) + ", " +
                                                    fmt_double(hi) + "]");
    arv_camera_set_gain(camera_, s.gain, &e);
    if (e != nullptr) return fail(StatusCode::kInvalidArgument, "setting Gain failed: " + take(e));
  }
  if (arv_camera_is_gain_available(camera_, nullptr)) {
    gain_ = arv_camera_get_gain(camera_, &e);
    g_clear_error(&e);
  }

  // --- trigger and frame rate ---
  const bool has_rate = arv_camera_is_frame_rate_available(camera_, nullptr);
  if (s.software_trigger) {
    if (!software_trigger_supported())
      return fail(StatusCode::kInvalidArgument, "aravis.trigger = software: the camera has no software trigger");
    // The camera's own rate only caps the triggers: raise it to its maximum.
    if (has_rate) {
      double lo = 0, hi = 0;
      arv_camera_get_frame_rate_bounds(camera_, &lo, &hi, &e);
      g_clear_error(&e);
      if (hi > 0) {
        arv_camera_set_frame_rate(camera_, hi, &e);
        g_clear_error(&e);
      }
    }
    arv_camera_set_trigger(camera_, "Software", &e);
    if (e != nullptr) return fail(StatusCode::kInvalidArgument, "setting the software trigger failed: " + take(e));
    frame_rate_ = 0;  // the source paces the triggers
  } else {
    // Free run: triggers off (a camera without triggers has nothing to clear).
    arv_camera_clear_triggers(camera_, &e);
    g_clear_error(&e);
    if (s.frame_rate_hz > 0) {
      if (!has_rate) return fail(StatusCode::kInvalidArgument, "aravis.frame_rate_hz: the camera has no AcquisitionFrameRate");
      double lo = 0, hi = 0;
      arv_camera_get_frame_rate_bounds(camera_, &lo, &hi, &e);
      g_clear_error(&e);
      if (hi > lo && (s.frame_rate_hz < lo || s.frame_rate_hz > hi))
        return fail(StatusCode::kInvalidArgument, "aravis.frame_rate_hz = " + fmt_double(s.frame_rate_hz) +
                                                      " is out of the camera's range [" + fmt_double(lo) + ", " +
                                                      fmt_double(hi) + "] (at this exposure)");
      arv_camera_set_frame_rate(camera_, s.frame_rate_hz, &e);
      if (e != nullptr) return fail(StatusCode::kInvalidArgument, "setting AcquisitionFrameRate failed: " + take(e));
      const double got = current_frame_rate();
      if (std::fabs(got - s.frame_rate_hz) > 0.01 * s.frame_rate_hz)
        return fail(StatusCode::kInvalidArgument, "aravis.frame_rate_hz = " + fmt_double(s.frame_rate_hz) +
                                                      ": the camera runs at " + fmt_double(got) + " fps");
    }
    frame_rate_ = current_frame_rate();
  }
  arv_camera_set_acquisition_mode(camera_, ARV_ACQUISITION_MODE_CONTINUOUS, &e);
  g_clear_error(&e);

  // --- GigE Vision transport ---
  if (is_gv_) {
    ArvGvDevice* gv = ARV_GV_DEVICE(arv_camera_get_device(camera_));
    // The packet size is always written (it persists in the camera), and Aravis
    // must not replace it by its own probe when the stream is created.
    arv_camera_gv_set_packet_size_adjustment(camera_, ARV_GV_PACKET_SIZE_ADJUSTMENT_NEVER);
    arv_camera_gv_set_packet_size(camera_, s.packet_size_bytes, &e);
    if (e != nullptr)
      return fail(StatusCode::kInvalidArgument, "aravis.packet_size_bytes = " + std::to_string(s.packet_size_bytes) +
                                                    " refused: " + take(e));
    packet_size_ = static_cast<int>(arv_camera_gv_get_packet_size(camera_, &e));
    g_clear_error(&e);
    if (packet_size_ != s.packet_size_bytes)
      return fail(StatusCode::kInvalidArgument, "aravis.packet_size_bytes = " + std::to_string(s.packet_size_bytes) +
                                                    ": the camera set " + std::to_string(packet_size_));
    bool loopback = false;
    GSocketAddress* local = arv_gv_device_get_interface_address(gv);
    if (local != nullptr && G_IS_INET_SOCKET_ADDRESS(local))
      loopback = g_inet_address_get_is_loopback(g_inet_socket_address_get_address(G_INET_SOCKET_ADDRESS(local)));
    packet_socket_disabled_ = s.packet_socket == AravisPacketSocket::kDisabled ||
                              (s.packet_socket == AravisPacketSocket::kAuto && loopback);
    arv_camera_gv_set_stream_options(camera_, packet_socket_disabled_ ? ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED
                                                                      : ARV_GV_STREAM_OPTION_NONE);
  }
  return Status::ok();
}

Status CameraConnection::start() {
  GError* e = nullptr;
  stream_ = arv_camera_create_stream_full(camera_, on_stream_event, new LinkRef{link_}, delete_link_ref, &e);
  if (stream_ == nullptr) return fail(StatusCode::kUnavailable, "cannot create its stream: " + take(e));
  const guint payload = arv_camera_get_payload(camera_, &e);
  if (e != nullptr || payload == 0)
    return fail(StatusCode::kUnavailable, "reading PayloadSize failed: " + (e != nullptr ? take(e) : std::string("0")));
  if (ARV_IS_GV_STREAM(stream_)) {
    // The camera sends a frame's packets in one burst, and the kernel charges
    // each packet more than its bytes: Aravis's own "auto" (one payload) loses
    // most of a tiny frame, the system default most of a large one. Automatic
    // here: two payloads, at least 256 KiB (the kernel doubles the request and
    // caps it at net.core.rmem_max).
    socket_buffer_set_ = socket_buffer_bytes_ > 0
                             ? socket_buffer_bytes_
                             : static_cast<int>(std::min<std::uint64_t>(std::max<std::uint64_t>(2ull * payload, 256u << 10),
                                                                        1u << 30));
    g_object_set(stream_, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_FIXED, "socket-buffer-size", socket_buffer_set_,
                 nullptr);
    // kAuto: Aravis has already chosen by the camera's GVCP capability register.
    if (resend_mode_ == AravisPacketResend::kAlways)
      g_object_set(stream_, "packet-resend", ARV_GV_STREAM_PACKET_RESEND_ALWAYS, nullptr);
    else if (resend_mode_ == AravisPacketResend::kNever)
      g_object_set(stream_, "packet-resend", ARV_GV_STREAM_PACKET_RESEND_NEVER, nullptr);
    gint resend = ARV_GV_STREAM_PACKET_RESEND_NEVER;
    g_object_get(stream_, "packet-resend", &resend, nullptr);
    packet_resend_ = resend == ARV_GV_STREAM_PACKET_RESEND_ALWAYS;
  }
  for (int i = 0; i < buffers_; ++i) arv_stream_push_buffer(stream_, arv_buffer_new_allocate(payload));

  // Index the counters this stream type offers.
  const guint n = arv_stream_get_n_infos(stream_);
  for (guint i = 0; i < n; ++i) {
    if (arv_stream_get_info_type(stream_, i) != G_TYPE_UINT64) continue;
    const char* name = arv_stream_get_info_name(stream_, i);
    if (name == nullptr) continue;
    const std::string s = name;
    const int idx = static_cast<int>(i);
    if (s == "n_completed_buffers") info_completed_ = idx;
    else if (s == "n_failures") info_failures_ = idx;
    else if (s == "n_underruns") info_underruns_ = idx;
    else if (s == "n_missing_packets") info_missing_ = idx;
    else if (s == "n_resent_packets") info_resent_ = idx;
    else if (s == "n_resend_requests") info_requests_ = idx;
  }

  arv_camera_start_acquisition(camera_, &e);
  if (e != nullptr) return fail(StatusCode::kUnavailable, "AcquisitionStart failed: " + take(e));
  acquiring_ = true;
  return Status::ok();
}

ArvBuffer* CameraConnection::try_pop() { return stream_ != nullptr ? arv_stream_try_pop_buffer(stream_) : nullptr; }

void CameraConnection::give_back(ArvBuffer* buffer) {
  if (stream_ != nullptr)
    arv_stream_push_buffer(stream_, buffer);
  else
    g_object_unref(buffer);
}

Status CameraConnection::software_trigger() {
  GError* e = nullptr;
  arv_camera_software_trigger(camera_, &e);
  if (e != nullptr) return fail(StatusCode::kUnavailable, "software trigger failed: " + take(e));
  return Status::ok();
}

StreamCounters CameraConnection::counters() const {
  StreamCounters c;
  if (stream_ == nullptr) return c;
  auto get = [&](int idx) -> std::uint64_t {
    return idx >= 0 ? arv_stream_get_info_uint64(stream_, static_cast<guint>(idx)) : 0;
  };
  c.completed = get(info_completed_);
  c.failures = get(info_failures_);
  c.underruns = get(info_underruns_);
  c.missing_packets = get(info_missing_);
  c.resent_packets = get(info_resent_);
  c.resend_requests = get(info_requests_);
  return c;
}

std::shared_future<void> CameraConnection::release(bool stop_acquisition) {
  ArvCamera* camera = camera_;
  ArvStream* stream = stream_;
  const unsigned long handler = lost_handler_;
  camera_ = nullptr;
  stream_ = nullptr;
  lost_handler_ = 0;
  acquiring_ = false;
  std::packaged_task<void()> task([camera, stream, handler, stop_acquisition] {
    teardown(camera, stream, handler, stop_acquisition);
  });
  std::shared_future<void> done = task.get_future().share();
  std::thread(std::move(task)).detach();
  return done;
}

}  // namespace depthcue::capture::detail
