#include "depthcue/capture/aravis/aravis_source.h"

#include <arv.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <thread>
#include <utility>

#include "camera_connection.h"
#include "depthcue/capture/aravis/frame_timing.h"
#include "depthcue/capture/stereo_pairer.h"
#include "pixel_convert.h"

namespace depthcue::capture {
namespace {

using Clock = std::chrono::steady_clock;

std::int64_t mono_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}
std::int64_t real_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// What the capture thread keeps about a popped buffer until it is used.
struct FrameMeta {
  std::uint64_t id = 0;
  std::uint64_t device_ns = 0;
  std::int64_t mono_ns = 0;
  std::int64_t arrival_ns = 0;
};

// Buffer -> FrameMeta for the few buffers held at a time (at most every
// camera's buffers); reserved once, so nothing allocates per frame.
class MetaTable {
 public:
  void reserve(std::size_t n) { items_.reserve(n); }
  void put(ArvBuffer* b, const FrameMeta& m) {
    for (auto& it : items_)
      if (it.first == b) {
        it.second = m;
        return;
      }
    items_.emplace_back(b, m);
  }
  FrameMeta get(ArvBuffer* b) const {
    for (const auto& it : items_)
      if (it.first == b) return it.second;
    return {};
  }
  void erase(ArvBuffer* b) {
    for (std::size_t i = 0; i < items_.size(); ++i)
      if (items_[i].first == b) {
        items_[i] = items_.back();
        items_.pop_back();
        return;
      }
  }
  void clear() { items_.clear(); }

 private:
  std::vector<std::pair<ArvBuffer*, FrameMeta>> items_;
};

}  // namespace

const char* to_string(AravisState s) {
  switch (s) {
    case AravisState::kStopped: return "stopped";
    case AravisState::kStreaming: return "streaming";
    case AravisState::kLost: return "lost";
  }
  return "?";
}

std::vector<AravisCameraInfo> list_aravis_cameras() {
  std::vector<AravisCameraInfo> out;
  for (const auto& c : detail::discover_cameras())
    out.push_back({c.id, c.serial, c.address, c.physical_id, c.vendor, c.model, c.protocol});
  return out;
}

struct AravisStereoSource::Impl {
  explicit Impl(const AravisConfig& c) : cfg(c) {}

  struct Cam {
    std::string role, selector;
    std::unique_ptr<detail::CameraConnection> conn;
    FrameIdUnwrapper ids;
    DeviceClockMapper clock;
    std::int64_t last_good_ns = 0;     ///< host time of the latest complete frame
    std::uint64_t failed_since_good = 0;
    std::uint64_t rejected_since_good = 0;
    std::string last_reject;           ///< why the latest rejected frame was
    detail::StreamCounters done;       ///< counters of the connections already released
    AravisCameraStatistics own;        ///< the backend's own counters (role, ids, ...)
  };

  const AravisConfig cfg;
  std::function<void(const AravisEvent&)> on_event;

  // --- shared with readers (mu) ---
  mutable std::mutex mu;
  std::condition_variable cv;
  AravisState state = AravisState::kStopped;
  bool has_ready = false;
  AravisStereoFrame ready;
  bool interrupted = false;
  std::string lost_reason;
  AravisStatistics stats;
  std::atomic<std::uint64_t> losses{0};
  int view_w = 0, view_h = 0;
  double fps = 0;
  std::string description;

  // --- the capture thread's own ---
  std::thread thread;
  std::atomic<bool> stop_requested{false};
  std::shared_ptr<detail::CameraWaker> waker;
  std::vector<Cam> cams;
  std::unique_ptr<StereoPairer> pairer;
  std::vector<StereoPairer::Pair> pair_out;
  std::vector<StereoPairer::Dropped> drop_out;
  MetaTable meta;
  AravisStereoFrame work;
  bool software_trigger = false;
  Clock::time_point next_trigger;
  Clock::duration trigger_period{};
  std::int64_t loss_timeout_ns = 1'000'000'000;
  std::int64_t lost_at_ns = 0;
  bool is_lost = false;
  bool seq_started = false;
  std::uint64_t seq_base = 0;       ///< sequence of the first frame of this connection
  std::uint64_t seq_first_id = 0;   ///< its left frame id
  std::uint64_t seq_last = 0;
  bool any_frame = false;
  std::string last_connect_error;

  // ------------------------------------------------------------------
  Status connect_all();
  void release_all(bool wait);
  void run();
  void handle(std::size_t ci, ArvBuffer* buf);
  /// Why a complete frame cannot be used ("" if it can): a stale id, not an image,
  /// not the configured format or size.
  std::string unusable(const Cam& cam, ArvBuffer* buf, bool stale, std::uint64_t raw_id,
                       std::uint64_t raw_before) const;
  void reject(Cam& cam, std::string why);
  void form_side_by_side(ArvBuffer* buf);
  void form_pair(ArvBuffer* l, ArvBuffer* r);
  void publish(AravisStereoFrame& frame);
  void lose(const std::string& reason);
  void check_loss();
  void update_stats();
  void emit(AravisEvent::Kind kind, const std::string& message);
  Status convert_view(ArvBuffer* buf, int x0, int width, ImageU8* out);
};

Status AravisStereoSource::Impl::connect_all() {
  const bool pair = cfg.layout == AravisLayout::kPair;
  // Find the cameras (one discovery for both).
  const auto found = detail::discover_cameras();
  std::vector<std::string> ids(cams.size());
  for (std::size_t i = 0; i < cams.size(); ++i) {
    Status st = detail::resolve_camera(cams[i].selector, found, &ids[i]);
    if (!st) return {st.code(), detail::camera_label(cams[i].role) + ": " + st.message()};
  }
  if (pair && ids[0] == ids[1])
    return {StatusCode::kInvalidArgument, "aravis.left and aravis.right are the same camera (" + ids[0] + ")"};
  for (std::size_t i = 0; i < cams.size(); ++i) {
    Status st;
    cams[i].conn = detail::CameraConnection::open(ids[i], cams[i].role, cfg.privilege_wait_ms, waker, &stop_requested,
                                                  &st);
    if (!cams[i].conn) return st;
    cams[i].own.device_id = ids[i];
    cams[i].own.privilege_retries += cams[i].conn->privilege_retries();
  }

  // Trigger mode and pace.
  software_trigger = cfg.trigger == AravisTrigger::kSoftware;
  if (cfg.trigger == AravisTrigger::kAuto && pair) {
    software_trigger = true;
    for (auto& c : cams) software_trigger = software_trigger && c.conn->software_trigger_supported();
  }
  double rate = cfg.frame_rate_hz;
  if (software_trigger && rate <= 0) {
    rate = cams[0].conn->current_frame_rate();  // before configure() raises it
    if (rate <= 0)
      return {StatusCode::kInvalidArgument,
              "aravis.frame_rate_hz must be set for the software trigger (the camera reports no frame rate)"};
  }

  detail::CameraSettings s;
  s.pixel_format = cfg.pixel_format;
  s.side_by_side = !pair;
  s.region_width = cfg.width_px > 0 ? (pair ? cfg.width_px : 2 * cfg.width_px) : 0;
  s.region_height = cfg.height_px;
  s.software_trigger = software_trigger;
  s.frame_rate_hz = software_trigger ? 0 : cfg.frame_rate_hz;
  s.exposure_us = cfg.exposure_us;
  s.gain = cfg.gain;
  s.packet_size_bytes = cfg.packet_size_bytes;
  s.packet_socket = cfg.packet_socket;
  s.socket_buffer_bytes = cfg.socket_buffer_bytes;
  s.packet_resend = cfg.packet_resend;
  s.buffers = cfg.buffers;
  for (auto& c : cams) {
    Status st = c.conn->configure(s);
    if (!st) return st;
  }

  // Sizes, formats and rates must agree.
  const auto& c0 = *cams[0].conn;
  if (pair) {
    const auto& c1 = *cams[1].conn;
    if (c0.region_width() != c1.region_width() || c0.region_height() != c1.region_height())
      return {StatusCode::kInvalidArgument,
              "left camera is " + std::to_string(c0.region_width()) + "x" + std::to_string(c0.region_height()) +
                  ", right camera " + std::to_string(c1.region_width()) + "x" + std::to_string(c1.region_height()) +
                  ": set aravis.width_px and height_px"};
    if (c0.pixel_format() != c1.pixel_format())
      return {StatusCode::kInvalidArgument, std::string("left camera delivers ") + to_string(c0.pixel_format()) +
                                                ", right camera " + to_string(c1.pixel_format()) +
                                                ": set aravis.pixel_format"};
  }
  const bool bayer = c0.pixel_format() != AravisPixelFormat::kMono8 && c0.pixel_format() != AravisPixelFormat::kRgb8;
  if (bayer && !detail::bayer_supported())
    return {StatusCode::kUnavailable, std::string("aravis.pixel_format = ") + to_string(c0.pixel_format()) +
                                          ": this build has no OpenCV to demosaic Bayer frames"};
  int vw = c0.region_width(), vh = c0.region_height();
  if (!pair) {
    if (vw % 2 != 0)
      return {StatusCode::kInvalidArgument,
              "side-by-side camera is " + std::to_string(vw) + " px wide: an odd width does not split into two views"};
    vw /= 2;
    if (bayer && vw % 2 != 0)
      return {StatusCode::kInvalidArgument, "aravis.width_px = " + std::to_string(vw) +
                                                ": a Bayer view must be an even number of pixels wide"};
  }
  if (!software_trigger) {
    rate = c0.frame_rate_hz();
    if (pair && cams[1].conn->frame_rate_hz() > 0 && rate > 0 &&
        std::fabs(cams[1].conn->frame_rate_hz() - rate) > 0.01 * rate)
      return {StatusCode::kInvalidArgument, "left camera runs at " + fmt("%.4g", rate) + " fps, right camera at " +
                                                fmt("%.4g", cams[1].conn->frame_rate_hz()) +
                                                " fps: set aravis.frame_rate_hz"};
  }
  if (pair && rate > 0 && 2.0 * cfg.pair_tolerance_us >= 1e6 / rate)
    return {StatusCode::kInvalidArgument, "aravis.pair_tolerance_us = " + std::to_string(cfg.pair_tolerance_us) +
                                              " is not below half the frame period (" + fmt("%.0f", 1e6 / rate) +
                                              " us at " + fmt("%.4g", rate) + " fps)"};
  const std::int64_t period_ns = rate > 0 ? static_cast<std::int64_t>(1e9 / rate) : 0;
  loss_timeout_ns = cfg.loss_timeout_ms > 0 ? std::int64_t{cfg.loss_timeout_ms} * 1'000'000
                                            : std::max<std::int64_t>(1'000'000'000, 5 * period_ns);
  if (software_trigger) trigger_period = std::chrono::nanoseconds(period_ns);

  for (auto& c : cams) {
    Status st = c.conn->start();
    if (!st) return st;
  }
  const std::int64_t now = mono_now_ns();
  for (auto& c : cams) {
    c.ids.reset();
    c.clock.reset();
    c.last_good_ns = now;
    c.failed_since_good = 0;
    c.rejected_since_good = 0;
    c.own.packet_socket_disabled = c.conn->packet_socket_disabled();
    c.own.packet_resend = c.conn->packet_resend();
    c.own.packet_size_bytes = c.conn->packet_size();
    c.own.socket_buffer_bytes = c.conn->socket_buffer_bytes();
  }
  if (pair) {
    StereoPairer::Options po;
    po.tolerance_ns = std::int64_t{cfg.pair_tolerance_us} * 1000;
    po.max_pending = static_cast<std::size_t>(std::max(1, cfg.buffers / 2));
    pairer = std::make_unique<StereoPairer>(po);  // validate(cfg) checked both
  } else {
    pairer = nullptr;
  }
  next_trigger = Clock::now();
  seq_started = false;

  std::string d = std::string("aravis ") + (pair ? "pair " + ids[0] + " + " + ids[1] : "side-by-side " + ids[0]) +
                  ", " + std::to_string(vw) + "x" + std::to_string(vh) + " per view, " +
                  to_string(c0.pixel_format()) + ", " +
                  (rate > 0 ? fmt("%.4g", rate) + " fps" : std::string("camera's frame rate")) +
                  (software_trigger ? ", software trigger" : ", free run");
  if (pair) d += ", tolerance " + std::to_string(cfg.pair_tolerance_us) + " us";
  std::lock_guard<std::mutex> lock(mu);
  view_w = vw;
  view_h = vh;
  fps = rate;
  description = d;
  for (std::size_t i = 0; i < cams.size(); ++i) {
    stats.cameras[i].device_id = ids[i];
    stats.cameras[i].connected = true;
  }
  return Status::ok();
}

void AravisStereoSource::Impl::release_all(bool wait) {
  // Buffers waiting for a partner go back to their streams first.
  // (They are unpaired frames: counted as such.)
  if (pairer) {
    drop_out.clear();
    pairer->clear(&drop_out);
    for (const auto& f : drop_out) {
      const int s = static_cast<int>(f.side);
      auto* b = reinterpret_cast<ArvBuffer*>(f.id);
      ++cams[s].own.frames_unpaired;
      if (cams[s].conn)
        cams[s].conn->give_back(b);
      else
        g_object_unref(b);
    }
    drop_out.clear();
  }
  meta.clear();
  std::vector<std::shared_future<void>> done;
  for (auto& c : cams) {
    if (!c.conn) continue;
    const auto k = c.conn->counters();
    c.done.completed += k.completed;
    c.done.failures += k.failures;
    c.done.underruns += k.underruns;
    c.done.missing_packets += k.missing_packets;
    c.done.resent_packets += k.resent_packets;
    c.done.resend_requests += k.resend_requests;
    c.own.clock_restarts += c.clock.restarts();
    c.clock = DeviceClockMapper();
    done.push_back(c.conn->release(!c.conn->control_lost()));
    c.conn.reset();
  }
  if (wait) {
    const auto deadline = Clock::now() + std::chrono::seconds(2);
    for (auto& f : done) f.wait_until(deadline);
  }
  std::lock_guard<std::mutex> lock(mu);
  for (auto& c : stats.cameras) c.connected = false;
}

namespace {

detail::RawFrame raw_frame_of(ArvBuffer* buf) {
  size_t size = 0;
  const void* data = arv_buffer_get_image_data(buf, &size);
  gint xpad = 0, ypad = 0;
  arv_buffer_get_image_padding(buf, &xpad, &ypad);
  detail::RawFrame raw;
  raw.data = static_cast<const std::uint8_t*>(data);
  raw.size = size;
  raw.width = arv_buffer_get_image_width(buf);
  raw.height = arv_buffer_get_image_height(buf);
  raw.format = detail::from_arv_pixel_format(arv_buffer_get_image_pixel_format(buf));
  raw.stride = static_cast<std::ptrdiff_t>(raw.width) * detail::bytes_per_pixel(raw.format) + xpad;
  return raw;
}

}  // namespace

Status AravisStereoSource::Impl::convert_view(ArvBuffer* buf, int x0, int width, ImageU8* out) {
  return detail::convert_to_rgb(raw_frame_of(buf), x0, width, out);
}

void AravisStereoSource::Impl::publish(AravisStereoFrame& frame) {
  {
    std::lock_guard<std::mutex> lock(mu);
    if (has_ready) ++stats.frames_overwritten;
    std::swap(ready, frame);
    has_ready = true;
    ++stats.frames_formed;
  }
  cv.notify_all();
}

void AravisStereoSource::Impl::form_side_by_side(ArvBuffer* buf) {
  const FrameMeta m = meta.get(buf);
  const auto t0 = Clock::now();
  const int w = arv_buffer_get_image_width(buf) / 2;
  Status st = convert_view(buf, 0, w, &work.left);
  if (st) st = convert_view(buf, w, w, &work.right);
  if (!st) {
    reject(cams[0], "not converted: " + st.message());
    return;
  }
  if (!seq_started) {
    seq_started = true;
    seq_first_id = m.id;
  }
  work.sequence = seq_base + (m.id - seq_first_id);
  seq_last = work.sequence;
  any_frame = true;
  work.capture_mono_ns = work.left_mono_ns = work.right_mono_ns = m.mono_ns;
  work.left_device_ns = work.right_device_ns = m.device_ns;
  work.left_frame_id = work.right_frame_id = m.id;
  work.arrival_mono_ns = m.arrival_ns;
  work.convert_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  publish(work);
}

void AravisStereoSource::Impl::form_pair(ArvBuffer* l, ArvBuffer* r) {
  const FrameMeta ml = meta.get(l), mr = meta.get(r);
  const auto t0 = Clock::now();
  Status st = convert_view(l, 0, arv_buffer_get_image_width(l), &work.left);
  if (!st) {
    reject(cams[0], "not converted: " + st.message());
    return;
  }
  st = convert_view(r, 0, arv_buffer_get_image_width(r), &work.right);
  if (!st) {
    reject(cams[1], "not converted: " + st.message());
    return;
  }
  if (!seq_started) {
    seq_started = true;
    seq_first_id = ml.id;
  }
  work.sequence = seq_base + (ml.id - seq_first_id);
  seq_last = work.sequence;
  any_frame = true;
  work.left_mono_ns = ml.mono_ns;
  work.right_mono_ns = mr.mono_ns;
  work.capture_mono_ns = ml.mono_ns + (mr.mono_ns - ml.mono_ns) / 2;
  work.left_device_ns = ml.device_ns;
  work.right_device_ns = mr.device_ns;
  work.left_frame_id = ml.id;
  work.right_frame_id = mr.id;
  work.arrival_mono_ns = std::max(ml.arrival_ns, mr.arrival_ns);
  work.convert_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  const double skew_us = std::fabs(static_cast<double>(ml.mono_ns - mr.mono_ns)) / 1000.0;
  {
    std::lock_guard<std::mutex> lock(mu);
    stats.last_pair_skew_us = skew_us;
    stats.max_pair_skew_us = std::max(stats.max_pair_skew_us, skew_us);
  }
  publish(work);
}

void AravisStereoSource::Impl::reject(Cam& cam, std::string why) {
  ++cam.own.frames_rejected;
  ++cam.rejected_since_good;
  cam.last_reject = std::move(why);
}

std::string AravisStereoSource::Impl::unusable(const Cam& cam, ArvBuffer* buf, bool stale, std::uint64_t raw_id,
                                               std::uint64_t raw_before) const {
  if (stale)
    return "frame id " + std::to_string(raw_id) + " after " + std::to_string(raw_before) + " (repeated or older)";
  const ArvBufferPayloadType payload = arv_buffer_get_payload_type(buf);
  if (payload != ARV_BUFFER_PAYLOAD_TYPE_IMAGE) return "payload type " + std::to_string(payload) + ", not an image";
  const auto& conn = *cam.conn;
  const std::uint32_t arv_format = arv_buffer_get_image_pixel_format(buf);
  const AravisPixelFormat format = detail::from_arv_pixel_format(arv_format);
  const int w = arv_buffer_get_image_width(buf), h = arv_buffer_get_image_height(buf);
  if (format != conn.pixel_format() || w != conn.region_width() || h != conn.region_height()) {
    char hex[32];
    std::snprintf(hex, sizeof hex, "pixel format 0x%08x", static_cast<unsigned>(arv_format));
    const std::string got = format != AravisPixelFormat::kCurrent ? to_string(format) : hex;
    return got + " " + std::to_string(w) + "x" + std::to_string(h) + ", configured " +
           to_string(conn.pixel_format()) + " " + std::to_string(conn.region_width()) + "x" +
           std::to_string(conn.region_height());
  }
  // Checked here, before the frame counts as usable, so that a camera whose
  // frames cannot be converted is lost like one that sends none.
  if (Status st = detail::check_frame(raw_frame_of(buf)); !st) return st.message();
  return "";
}

void AravisStereoSource::Impl::handle(std::size_t ci, ArvBuffer* buf) {
  Cam& cam = cams[ci];
  if (arv_buffer_get_status(buf) != ARV_BUFFER_STATUS_SUCCESS) {
    // Its frame id is not to be trusted: Aravis sets it from the leader packet,
    // and one whose leader was lost carries the buffer's earlier id (0 if the
    // buffer was never used), which near the 16-bit wrap looks like the next id.
    ++cam.failed_since_good;  // counted by Aravis (n_failures)
    cam.ids.note_incomplete();
    cam.conn->give_back(buf);
    return;
  }
  const std::uint64_t raw_id = arv_buffer_get_frame_id(buf);
  const std::uint64_t raw_before = cam.ids.last_raw();
  const auto result = cam.ids.next(raw_id);
  if (!result.stale) cam.own.frame_ids_missing += result.missing;
  const std::string why = unusable(cam, buf, result.stale, raw_id, raw_before);
  if (!why.empty()) {
    reject(cam, why);
    cam.conn->give_back(buf);
    return;
  }
  // Host arrival (Aravis stamps the first packet with the real-time clock) on the monotonic clock.
  const std::int64_t now = mono_now_ns();
  std::int64_t arrival = now;
  const std::uint64_t sys = arv_buffer_get_system_timestamp(buf);
  if (sys != 0) {
    const std::int64_t age = real_now_ns() - static_cast<std::int64_t>(sys);
    if (age >= 0 && age < 10'000'000'000) arrival = now - age;
  }
  FrameMeta m;
  m.id = result.id;
  m.device_ns = arv_buffer_get_timestamp(buf);
  m.mono_ns = cam.clock.map(m.device_ns, arrival);
  m.arrival_ns = arrival;
  cam.last_good_ns = now;
  cam.failed_since_good = 0;
  cam.rejected_since_good = 0;
  meta.put(buf, m);

  if (!pairer) {
    form_side_by_side(buf);
    meta.erase(buf);
    cam.conn->give_back(buf);
    return;
  }
  pair_out.clear();
  drop_out.clear();
  pairer->push(ci == 0 ? StereoSide::kLeft : StereoSide::kRight, reinterpret_cast<std::uint64_t>(buf), m.mono_ns,
               &pair_out, &drop_out);
  for (const auto& f : drop_out) {
    const int s = static_cast<int>(f.side);
    auto* b = reinterpret_cast<ArvBuffer*>(f.id);
    ++cams[s].own.frames_unpaired;
    meta.erase(b);
    cams[s].conn->give_back(b);
  }
  drop_out.clear();
  for (const auto& p : pair_out) {
    auto* l = reinterpret_cast<ArvBuffer*>(p.left_id);
    auto* r = reinterpret_cast<ArvBuffer*>(p.right_id);
    form_pair(l, r);
    meta.erase(l);
    meta.erase(r);
    cams[0].conn->give_back(l);
    cams[1].conn->give_back(r);
  }
  pair_out.clear();
}

void AravisStereoSource::Impl::emit(AravisEvent::Kind kind, const std::string& message) {
  if (!on_event) return;
  AravisEvent e;
  e.kind = kind;
  e.message = message;
  e.time_mono_ns = mono_now_ns();
  on_event(e);
}

void AravisStereoSource::Impl::lose(const std::string& reason) {
  is_lost = true;
  lost_at_ns = mono_now_ns();
  release_all(false);
  update_stats();  // with the frames that waited for a partner (unpaired) and the final stream counters
  if (any_frame) seq_base = seq_last + 1;
  seq_started = false;
  {
    std::lock_guard<std::mutex> lock(mu);
    state = AravisState::kLost;
    lost_reason = reason;
    ++stats.losses;
    losses.store(stats.losses);
    stats.last_loss_reason = reason;
    stats.state = state;
  }
  cv.notify_all();
  emit(AravisEvent::Kind::kLost, reason);
}

void AravisStereoSource::Impl::check_loss() {
  const std::int64_t now = mono_now_ns();
  for (auto& c : cams) {
    if (c.conn->control_lost()) {
      lose(detail::camera_label(c.role) + " " + c.own.device_id + " lost its control channel (heartbeat failed)");
      return;
    }
    if (now - c.last_good_ns > loss_timeout_ns) {
      // Complete frames that were rejected are said apart from incomplete ones:
      // they name a camera that streams but not what it was asked for.
      std::string counts;
      if (c.failed_since_good > 0) counts = std::to_string(c.failed_since_good) + " incomplete";
      if (c.rejected_since_good > 0)
        counts += (counts.empty() ? "" : ", ") + std::to_string(c.rejected_since_good) +
                  " complete but rejected, the latest: " + c.last_reject;
      lose(detail::camera_label(c.role) + " " + c.own.device_id + ": " +
           (c.rejected_since_good > 0 ? "no usable frame for " : "no complete frame for ") +
           std::to_string((now - c.last_good_ns) / 1'000'000) + " ms" + (counts.empty() ? "" : " (" + counts + ")"));
      return;
    }
  }
}

void AravisStereoSource::Impl::update_stats() {
  std::lock_guard<std::mutex> lock(mu);
  for (std::size_t i = 0; i < cams.size(); ++i) {
    const Cam& c = cams[i];
    detail::StreamCounters k = c.done;
    if (c.conn) {
      const auto now = c.conn->counters();
      k.completed += now.completed;
      k.failures += now.failures;
      k.underruns += now.underruns;
      k.missing_packets += now.missing_packets;
      k.resent_packets += now.resent_packets;
      k.resend_requests += now.resend_requests;
    }
    AravisCameraStatistics& s = stats.cameras[i];
    s.frames_completed = k.completed;
    s.frames_failed = k.failures;
    s.frames_underrun = k.underruns;
    s.packets_missing = k.missing_packets;
    s.packets_resent = k.resent_packets;
    s.resend_requests = k.resend_requests;
    s.frame_ids_missing = c.own.frame_ids_missing;
    s.frames_rejected = c.own.frames_rejected;
    s.last_reject_reason = c.last_reject;
    s.frame_id_restarts = c.ids.restarts();  // reset() keeps the count: it spans reconnections
    s.frames_unpaired = c.own.frames_unpaired;
    s.triggers = c.own.triggers;
    s.privilege_retries = c.own.privilege_retries;
    s.clock_restarts = c.own.clock_restarts + c.clock.restarts();
    s.packet_socket_disabled = c.own.packet_socket_disabled;
    s.packet_resend = c.own.packet_resend;
    s.packet_size_bytes = c.own.packet_size_bytes;
    s.socket_buffer_bytes = c.own.socket_buffer_bytes;
  }
}

void AravisStereoSource::Impl::run() {
  std::uint64_t seen = 0;
  while (!stop_requested.load()) {
    if (is_lost) {
      // Wait, then look for the camera(s) again with the same settings.
      {
        std::unique_lock<std::mutex> lock(waker->mu);
        waker->cv.wait_for(lock, std::chrono::milliseconds(cfg.reconnect_interval_ms),
                           [&] { return stop_requested.load(); });
      }
      if (stop_requested.load() || !cfg.reconnect) continue;
      Status st = connect_all();
      if (!st) {
        release_all(false);
        last_connect_error = st.message();
        continue;
      }
      is_lost = false;
      update_stats();
      const double ms = static_cast<double>(mono_now_ns() - lost_at_ns) / 1e6;
      std::string who;
      for (const auto& c : cams) who += (who.empty() ? "" : ", ") + detail::camera_label(c.role) + " " + c.own.device_id;
      {
        std::lock_guard<std::mutex> lock(mu);
        state = AravisState::kStreaming;
        stats.state = state;
        ++stats.recoveries;
        stats.last_recovery_ms = ms;
        lost_reason.clear();
      }
      cv.notify_all();
      emit(AravisEvent::Kind::kBack, who + " back after " + fmt("%.0f", ms) + " ms");
      continue;
    }

    // Streaming: sleep until a buffer is done, a trigger is due or 100 ms pass.
    auto wake = Clock::now() + std::chrono::milliseconds(100);
    if (software_trigger) wake = std::min(wake, next_trigger);
    {
      std::unique_lock<std::mutex> lock(waker->mu);
      waker->cv.wait_until(lock, wake, [&] { return waker->events != seen || stop_requested.load(); });
      seen = waker->events;
    }
    if (stop_requested.load()) break;
    if (software_trigger && Clock::now() >= next_trigger) {
      for (auto& c : cams) {
        Status st = c.conn->software_trigger();
        if (!st) {
          lose(st.message());
          break;
        }
        ++c.own.triggers;
      }
      if (is_lost) continue;
      next_trigger += trigger_period;
      if (next_trigger < Clock::now()) next_trigger = Clock::now() + trigger_period;  // fell behind: do not burst
    }
    // At most one round of each camera's buffers a pass: a camera that fills them
    // faster than they are converted (a slow build, a loaded machine) must neither
    // keep this loop from seeing stop() and a loss nor starve the other camera.
    for (std::size_t i = 0; i < cams.size(); ++i)
      for (int k = 0; k < cfg.buffers; ++k) {
        ArvBuffer* b = cams[i].conn->try_pop();
        if (b == nullptr) break;
        handle(i, b);
      }
    update_stats();
    check_loss();
  }
}

}  // namespace depthcue::capture

namespace depthcue::capture {

AravisStereoSource::AravisStereoSource(const AravisConfig& config) : impl_(std::make_unique<Impl>(config)) {}

AravisStereoSource::~AravisStereoSource() { stop(); }

std::unique_ptr<AravisStereoSource> AravisStereoSource::create(const AravisConfig& config, Status* status) {
  *status = validate(config);
  if (!status->is_ok()) return nullptr;
  return std::unique_ptr<AravisStereoSource>(new AravisStereoSource(config));
}

void AravisStereoSource::set_event_handler(std::function<void(const AravisEvent&)> handler) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  if (impl_->state == AravisState::kStopped) impl_->on_event = std::move(handler);
}

Status AravisStereoSource::start() {
  Impl& m = *impl_;
  {
    std::lock_guard<std::mutex> lock(m.mu);
    if (m.state != AravisState::kStopped)
      return {StatusCode::kFailedPrecondition, "aravis source is already started"};
  }
  if (m.thread.joinable()) m.thread.join();
  m.stop_requested = false;
  m.waker = std::make_shared<detail::CameraWaker>();
  m.cams.clear();
  const bool pair = m.cfg.layout == AravisLayout::kPair;
  if (pair) {
    m.cams.resize(2);
    m.cams[0].role = "left";
    m.cams[0].selector = m.cfg.left;
    m.cams[1].role = "right";
    m.cams[1].selector = m.cfg.right;
  } else {
    m.cams.resize(1);
    m.cams[0].role = "camera";
    m.cams[0].selector = m.cfg.camera;
  }
  {
    std::lock_guard<std::mutex> lock(m.mu);
    m.stats = AravisStatistics();
    for (auto& c : m.cams) {
      AravisCameraStatistics s;
      s.role = c.role;
      s.selector = c.selector;
      c.own = s;
      m.stats.cameras.push_back(s);
    }
    m.has_ready = false;
    m.interrupted = false;
    m.lost_reason.clear();
    m.losses = 0;
  }
  m.is_lost = false;
  m.meta.reserve(2 * 64 + 2);  // every buffer of two cameras at most
  m.pair_out.reserve(64);
  m.drop_out.reserve(2 * 64 + 2);
  m.seq_base = 0;
  m.seq_last = 0;
  m.any_frame = false;
  Status st = m.connect_all();
  if (!st) {
    m.release_all(true);
    return st;
  }
  m.update_stats();
  {
    std::lock_guard<std::mutex> lock(m.mu);
    m.state = AravisState::kStreaming;
    m.stats.state = m.state;
  }
  m.thread = std::thread([this] { impl_->run(); });
  return Status::ok();
}

Status AravisStereoSource::next_frame(AravisStereoFrame* out, std::chrono::milliseconds timeout) {
  Impl& m = *impl_;
  std::unique_lock<std::mutex> lock(m.mu);
  if (m.state == AravisState::kStopped) return {StatusCode::kFailedPrecondition, "aravis source is not started"};
  m.cv.wait_for(lock, timeout, [&] { return m.has_ready || m.interrupted || m.state != AravisState::kStreaming; });
  if (m.has_ready) {
    std::swap(*out, m.ready);
    m.has_ready = false;
    ++m.stats.frames_delivered;
    return Status::ok();
  }
  if (m.interrupted) {
    m.interrupted = false;
    return {StatusCode::kAborted, "interrupted"};
  }
  if (m.state == AravisState::kLost) return {StatusCode::kUnavailable, "camera lost: " + m.lost_reason};
  if (m.state == AravisState::kStopped) return {StatusCode::kFailedPrecondition, "aravis source was stopped"};
  return {StatusCode::kTimeout, "no stereo frame within " + std::to_string(timeout.count()) + " ms"};
}

void AravisStereoSource::interrupt() {
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->interrupted = true;
  }
  impl_->cv.notify_all();
}

void AravisStereoSource::stop() {
  Impl& m = *impl_;
  {
    std::lock_guard<std::mutex> lock(m.mu);
    if (m.state == AravisState::kStopped && !m.thread.joinable()) return;
  }
  m.stop_requested = true;
  if (m.waker) m.waker->notify();
  if (m.thread.joinable()) m.thread.join();
  m.release_all(true);
  m.update_stats();  // after the release: it counts the frames that waited for a partner
  {
    std::lock_guard<std::mutex> lock(m.mu);
    m.state = AravisState::kStopped;
    m.stats.state = m.state;
    m.has_ready = false;
  }
  m.cv.notify_all();
}

AravisState AravisStereoSource::state() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->state;
}

AravisStatistics AravisStereoSource::statistics() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->stats;
}

std::uint64_t AravisStereoSource::losses() const { return impl_->losses.load(); }

const AravisConfig& AravisStereoSource::config() const { return impl_->cfg; }

int AravisStereoSource::width() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->view_w;
}

int AravisStereoSource::height() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->view_h;
}

double AravisStereoSource::frame_rate_hz() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->fps;
}

std::string AravisStereoSource::description() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->description;
}

}  // namespace depthcue::capture
