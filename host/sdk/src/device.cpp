// The facade of the host SDK (depthcue/host/device.h): Device forwards to its
// DeviceImpl (device_impl.h); Frame's conversions.
#include "device_impl.h"

#if defined(DEPTHCUE_WITH_CODEC)
#include "depthcue/codec/jpeg.h"
#endif

namespace depthcue::host {

const char* to_string(ConnectionState s) {
  switch (s) {
    case ConnectionState::kConnected: return "connected";
    case ConnectionState::kReconnecting: return "reconnecting";
    case ConnectionState::kFailed: return "failed";
    case ConnectionState::kClosed: return "closed";
  }
  return "?";
}

// ===========================================================================
// Frame

Status Frame::to_rgb(ImageU8* out) const {
  if (meta.pixel_format != protocol::PixelFormat::kRgb8)
    return {StatusCode::kInvalidArgument, std::string("frame is ") + protocol::to_string(meta.pixel_format) + ", not rgb8"};
  if (meta.codec == protocol::Codec::kRaw) {
    out->resize(meta.width_px, meta.height_px, 3);
    const std::size_t row = static_cast<std::size_t>(meta.width_px) * 3;
    if (payload.size() < row * static_cast<std::size_t>(meta.height_px))
      return {StatusCode::kBadFormat, "raw frame payload is shorter than its header says"};
    for (int y = 0; y < meta.height_px; ++y) std::memcpy(out->row(y), payload.data() + row * y, row);
    return Status::ok();
  }
  if (meta.codec == protocol::Codec::kH264)
    return {StatusCode::kFailedPrecondition,
            "an H.264 frame is no picture alone (it refers to the frames before it): decode the subscription's "
            "frames in order with host::FrameDecoder"};
#if defined(DEPTHCUE_WITH_CODEC)
  thread_local codec::JpegDecoder decoder;
  return decoder.decode(payload.data(), payload.size(), 3, *out);
#else
  return {StatusCode::kUnavailable, "this SDK was built without libjpeg-turbo: cannot decode JPEG frames"};
#endif
}

Status Frame::to_disparity(ImageF* out) const {
  if (meta.pixel_format != protocol::PixelFormat::kDisparityF32 || meta.codec != protocol::Codec::kRaw)
    return {StatusCode::kInvalidArgument, "frame is not a raw disparity frame"};
  out->resize(meta.width_px, meta.height_px, 1);
  const std::size_t row = static_cast<std::size_t>(meta.width_px) * 4;
  if (payload.size() < row * static_cast<std::size_t>(meta.height_px))
    return {StatusCode::kBadFormat, "disparity payload is shorter than its header says"};
  for (int y = 0; y < meta.height_px; ++y) std::memcpy(out->row(y), payload.data() + row * y, row);
  return Status::ok();
}

double Frame::transport_ms() const { return (receive_time_unix_ns - meta.send_time_unix_ns) / 1e6; }
double Frame::end_to_end_ms() const { return (receive_time_unix_ns - meta.capture_time_unix_ns) / 1e6; }
double Frame::age_ms() const {
  return (receive_time_unix_ns - meta.capture_time_unix_ns - device_clock_offset_ns) / 1e6;
}
double Frame::stage_ms(const std::string& name) const {
  for (const auto& s : meta.stages)
    if (s.name == name) return s.duration_us / 1000.0;
  return -1;
}


// ===========================================================================
// Device

std::unique_ptr<Device> Device::connect(const std::string& uri, const ConnectOptions& options, Status* status) {
  Status local;
  Status& st = status ? *status : local;
  Target target;
  if (uri.rfind("usb://", 0) == 0) {
#if defined(DEPTHCUE_WITH_USB)
    st = usb::parse_usb_uri(uri, &target.usb_address);
    if (!st.is_ok()) return nullptr;
    target.usb = true;
#else
    st = {StatusCode::kUnavailable, uri + ": this SDK was built without USB support (libusb-1.0)"};
    return nullptr;
#endif
  } else {
    st = protocol::parse_tcp_uri(uri, &target.tcp);
    if (!st.is_ok()) {
      st = {st.code(), st.message() + " (a device address is tcp://HOST:PORT, usb://VID:PID or usb://serial/SERIAL)"};
      return nullptr;
    }
  }
  st = validate(options.picture_watch);
  if (!st.is_ok()) return nullptr;
  ConnectOptions o = options;
  if (!o.credentials && !o.credentials_file.empty()) {
    protocol::Credential c;
    st = protocol::read_credential_file(o.credentials_file, &c);
    if (!st.is_ok()) {
      st = {st.code(), "credentials: " + st.message()};
      return nullptr;
    }
    o.credentials = std::move(c);
  }
  auto impl = std::make_shared<DeviceImpl>(uri, target, std::move(o));
  st = impl->connect_first();
  if (!st.is_ok()) {
    impl->shutdown();
    return nullptr;
  }
  return std::unique_ptr<Device>(new Device(std::move(impl)));
}

Device::~Device() { impl_->shutdown(); }

protocol::DeviceInfo Device::info() const { return impl_->info(); }
protocol::Role Device::role() const { return impl_->role(); }

Status Device::get_info(protocol::DeviceInfo* out) {
  v1::Request req;
  req.mutable_get_info();
  v1::Response resp;
  Status s = impl_->call(req, &resp);
  if (!s.is_ok()) return s;
  protocol::from_proto(resp.get_info(), out);
  return Status::ok();
}
ConnectionState Device::state() const { return impl_->state(); }
std::string Device::last_error() const { return impl_->last_error(); }
std::uint64_t Device::reconnects() const { return impl_->reconnects(); }

Status Device::get_config(protocol::DeviceConfig* out, std::uint64_t* generation) {
  v1::Request req;
  req.mutable_get_config();
  v1::Response resp;
  Status s = impl_->call(req, &resp);
  if (!s.is_ok()) return s;
  s = protocol::from_proto(resp.get_config().config(), out);
  if (s.is_ok() && generation) *generation = resp.get_config().generation();
  return s;
}

Status Device::set_config(const protocol::ConfigUpdate& update, protocol::DeviceConfig* after, std::uint64_t* generation,
                          std::vector<std::string>* changed) {
  v1::Request req;
  protocol::to_proto(update, req.mutable_set_config());
  v1::Response resp;
  Status s = impl_->call(req, &resp);
  if (!s.is_ok()) return s;
  if (after) s = protocol::from_proto(resp.set_config().config(), after);
  if (generation) *generation = resp.set_config().generation();
  if (changed) changed->assign(resp.set_config().changed_paths().begin(), resp.set_config().changed_paths().end());
  return s;
}

Status Device::set(const std::vector<std::string>& assignments, std::uint64_t* generation) {
  protocol::ConfigUpdate u;
  for (const auto& a : assignments) {
    Status s = protocol::parse_assignment(a, &u);
    if (!s.is_ok()) return s;
  }
  return set_config(u, nullptr, generation);
}

Status Device::set_focus_distance_m(float m) { return set_config(protocol::ConfigUpdate().focus_distance_m(m)); }
Status Device::set_focus_disparity_px(float px) { return set_config(protocol::ConfigUpdate().focus_disparity_px(px)); }
Status Device::set_focus_nearest(const std::optional<FocusRoi>& roi) {
  return set_config(protocol::ConfigUpdate().focus_nearest(roi));
}
Status Device::set_focus_roi(const FocusRoi& roi) { return set_config(protocol::ConfigUpdate().focus_roi(roi)); }
Status Device::set_nearest_focus(const NearestFocus& s) { return set_config(protocol::ConfigUpdate().nearest_focus(s)); }
Status Device::get_focus(protocol::FocusStatus* where, Params* settings) {
  if (settings) {
    protocol::DeviceConfig c;
    if (Status s = get_config(&c); !s.is_ok()) return s;
    *settings = c.params;
  }
  protocol::Statistics st;
  if (Status s = get_statistics(&st); !s.is_ok()) return s;
  *where = st.focus;
  return Status::ok();
}
Status Device::set_effect(const std::string& effect, bool on) { return set_config(protocol::ConfigUpdate().effect(effect, on)); }
Status Device::set_aperture_mm(float mm) { return set_config(protocol::ConfigUpdate().aperture_mm(mm)); }
Status Device::set_contrast_gains(const std::vector<float>& g) { return set_config(protocol::ConfigUpdate().contrast_gains(g)); }
Status Device::set_usm_strength(float rho) { return set_config(protocol::ConfigUpdate().usm_strength(rho)); }
Status Device::set_desaturation_xi(float xi) { return set_config(protocol::ConfigUpdate().desaturation_xi(xi)); }
Status Device::set_levels(int n) { return set_config(protocol::ConfigUpdate().levels(n)); }
Status Device::set_refinement(Refinement mode, const std::optional<FillMedianParams>& fill_median) {
  return set_config(protocol::ConfigUpdate().refinement(mode, fill_median));
}
Status Device::set_temporal_filter(bool on, const std::optional<TemporalFilterParams>& filter) {
  return set_config(protocol::ConfigUpdate().temporal(on, filter));
}

Status Device::get_calibration(std::optional<stereo::StereoCalibration>* out, std::uint64_t* generation) {
  protocol::DeviceConfig c;
  Status s = get_config(&c, generation);
  if (s.is_ok()) *out = c.calibration;
  return s;
}

Status Device::set_calibration(const stereo::StereoCalibration& calibration, std::uint64_t* generation) {
  return set_config(protocol::ConfigUpdate().calibration(calibration), nullptr, generation);
}

Status Device::clear_calibration(std::uint64_t* generation) {
  return set_config(protocol::ConfigUpdate().calibration(std::nullopt), nullptr, generation);
}

Status Device::rollback_calibration(std::optional<stereo::StereoCalibration>* rolled_back,
                                    std::uint64_t* generation) {
  protocol::DeviceConfig c;
  std::uint64_t gen = 0;
  if (Status s = get_config(&c, &gen); !s.is_ok()) return s;
  if (!c.previous_calibration)
    return {StatusCode::kFailedPrecondition,
            "previous_calibration: none on the device (it keeps the calibration that the last installation "
            "replaced; nothing was installed over another one)"};
  protocol::ConfigUpdate u;
  u.calibration(c.previous_calibration);
  u.if_generation = gen;
  if (Status s = set_config(u, nullptr, generation); !s.is_ok()) return s;
  if (rolled_back) *rolled_back = c.previous_calibration;
  return Status::ok();
}

Status Device::save(std::string* path) {
  v1::Request req;
  req.mutable_save_config();
  v1::Response resp;
  Status s = impl_->call(req, &resp);
  if (s.is_ok() && path) *path = resp.save_config().path();
  return s;
}

Status Device::reset(std::uint64_t* generation) {
  v1::Request req;
  req.mutable_reset_config();
  v1::Response resp;
  Status s = impl_->call(req, &resp);
  if (s.is_ok() && generation) *generation = resp.reset_config().generation();
  return s;
}

Status Device::get_statistics(protocol::Statistics* out) {
  v1::Request req;
  req.mutable_get_statistics();
  v1::Response resp;
  Status s = impl_->call(req, &resp);
  if (s.is_ok()) protocol::from_proto(resp.get_statistics().statistics(), out);
  return s;
}

std::unique_ptr<Subscription> Device::subscribe(const protocol::SubscribeOptions& options, Status* status,
                                                int host_queue_depth) {
  Status local;
  Status& st = status ? *status : local;
  if (host_queue_depth < 1 || host_queue_depth > 1024) {
    st = {StatusCode::kInvalidArgument, "host_queue_depth = " + std::to_string(host_queue_depth) +
                                            " is out of range [1, 1024]"};
    return nullptr;
  }
  auto s = impl_->add_subscription(options, host_queue_depth, nullptr, &st);
  if (!s) return nullptr;
  return std::unique_ptr<Subscription>(new Subscription(impl_, s));
}

std::unique_ptr<Subscription> Device::subscribe(const protocol::SubscribeOptions& options, FrameCallback callback,
                                                Status* status) {
  Status local;
  Status& st = status ? *status : local;
  if (!callback) {
    st = {StatusCode::kInvalidArgument, "subscribe: the callback is empty"};
    return nullptr;
  }
  auto s = impl_->add_subscription(options, 2, std::move(callback), &st);
  if (!s) return nullptr;
  return std::unique_ptr<Subscription>(new Subscription(impl_, s));
}

Status Device::snapshot(protocol::StreamKind stream, protocol::Codec codec, Frame* out, milliseconds timeout,
                        int jpeg_quality) {
  protocol::SubscribeOptions o;
  o.stream = stream;
  o.codec = codec;
  o.jpeg_quality = jpeg_quality;
  o.queue_depth = 1;
  o.max_frames = 1;
  Status s;
  auto state = impl_->add_subscription(o, 1, nullptr, &s, true);
  if (!state) return s;
  auto sub = std::unique_ptr<Subscription>(new Subscription(impl_, state));
  if (!sub->next(out, timeout))
    return {StatusCode::kTimeout, std::string("no ") + protocol::to_string(stream) + " frame within " +
                                      std::to_string(timeout.count()) + " ms"};
  return Status::ok();
}

void Device::set_event_callback(EventCallback cb) { impl_->set_event_callback(std::move(cb)); }
Status Device::set_picture_watch(const PictureWatchOptions& o) { return impl_->set_picture_watch(o); }
PictureWatchOptions Device::picture_watch() const { return impl_->picture_watch(); }
void Device::set_connection_callback(ConnectionCallback cb) { impl_->set_connection_callback(std::move(cb)); }

}  // namespace depthcue::host
