#include "depthcue/device/service.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <functional>
#include <future>

#include "depthcue/backends.h"
#include "depthcue/device/calibration_fit.h"
#include "depthcue/device/peer_log.h"
#include "depthcue/protocol/adapter.h"
#include "depthcue/protocol/version.h"
#include "depthcue/stereo/calibration_file.h"

#if defined(DEPTHCUE_WITH_USB)
#include "depthcue/usb/gadget_listener.h"
#endif

namespace depthcue::device {


namespace {

#if defined(DEPTHCUE_WITH_USB)
// A USB gadget function's sessions as the control server's connections.
class UsbAcceptor final : public StreamAcceptor {
 public:
  explicit UsbAcceptor(std::unique_ptr<usb::GadgetListener> l) : listener_(std::move(l)) {}
  std::unique_ptr<protocol::ByteStream> accept(std::chrono::milliseconds timeout, Status* status) override {
    return listener_->accept(timeout, status);
  }
  void shutdown() override { listener_->shutdown(); }
  std::string describe() const override { return listener_->describe(); }

 private:
  std::unique_ptr<usb::GadgetListener> listener_;
};
#endif

// usb://serial/SERIAL, escaped as host/usb's UsbAddress::uri() does (bytes
// outside [A-Za-z0-9._~-] as %XX).
std::string usb_serial_uri(const std::string& serial) {
  std::string out = "usb://serial/";
  for (unsigned char c : serial) {
    if (std::isalnum(c) || c == '.' || c == '_' || c == '~' || c == '-') {
      out += static_cast<char>(c);
    } else {
      char b[4];
      std::snprintf(b, sizeof b, "%%%02X", c);
      out += b;
    }
  }
  return out;
}

std::string access_note(const std::string& listener, bool required) {
  return required ? "access " + listener + ": credentials required (viewer or installer; without them a connection "
                                           "may do nothing)"
                  : "access " + listener + ": open, every connection is installer without credentials";
}

}  // namespace

bool built_with_usb() {
#if defined(DEPTHCUE_WITH_USB)
  return true;
#else
  return false;
#endif
}

bool is_usb_listen_address(const std::string& spec) {
  return spec == "usb" || (spec.rfind("usb:", 0) == 0 && spec.rfind("usb://", 0) != 0);
}

Status check_listen_address(const std::string& spec) {
  if (spec.rfind("usb://", 0) == 0)
    return {StatusCode::kInvalidArgument, "listen address '" + spec + "': usb://... is the host's form; the device "
                                          "listens on usb or usb:FFS_DIR[?udc=NAME] (docs/USB.md)"};
  if (is_usb_listen_address(spec)) {
#if defined(DEPTHCUE_WITH_USB)
    usb::GadgetOptions o;
    return usb::parse_gadget_listen(spec, &o);
#else
    return {StatusCode::kUnavailable, "listen address '" + spec + "': this depthcued was built without USB support "
                                      "(device/usb needs linux/usb/functionfs.h and linux/aio_abi.h)"};
#endif
  }
  protocol::TcpEndpoint ep;
  Status s = protocol::parse_tcp_uri(spec, &ep, true);
  if (!s.is_ok())
    return {s.code(), s.message() + (built_with_usb() ? " (a listen address is tcp://HOST:PORT, usb or usb:FFS_DIR)"
                                                      : " (a listen address is tcp://HOST:PORT)")};
  return Status::ok();
}

protocol::DeviceIdentity default_identity(const capture::SourceInfo& source) {
  char host[256] = "depthcue";
  ::gethostname(host, sizeof host - 1);
  std::uint32_t h = 2166136261u;
  for (const char* p = host; *p; ++p) h = (h ^ static_cast<unsigned char>(*p)) * 16777619u;
  char serial[32];
  std::snprintf(serial, sizeof serial, "SIM-%08X", h);
  protocol::DeviceIdentity id;
  const bool simulated = source.is_test || source.kind == "synthetic" || source.kind == "replay";
  id.model = simulated ? "depthcue-sim" : "depthcue-" + source.kind;
  id.serial = serial;
  id.firmware_version = protocol::kSoftwareVersion;
  id.name = host;
  return id;
}

Service::Service(const ServiceOptions& options) : options_(options), config_(options.config_dir) {}

Service::~Service() { stop(); }

std::unique_ptr<Service> Service::create(const ServiceOptions& options, std::unique_ptr<capture::FrameSource> source,
                                         Status* status) {
  std::unique_ptr<Service> svc(new Service(options));
  // The processor (CUDA context, pipeline, matcher) is made by the frame loop off
  // the frame path; here only the choice is checked. That check asks the CUDA
  // driver (its start takes a while) and runs beside the source's creation (a
  // simulated scene's set-up): both delay the first picture.
  ProcessorChoice choice;
  choice.backend = options.backend;
  choice.max_disparity_px = protocol::StereoSettings{}.max_disparity_px;
  struct Checked {
    ProcessorChoice choice;
    ProcessorFactory factory;
    Status status;
  };
  auto checking = std::async(std::launch::async, [choice, stereo = options.stereo]() mutable {
    Checked c;
    choice.stereo = resolve_stereo_backend(stereo);
    c.factory = make_processor_factory(choice, &c.status);
    c.choice = choice;
    return c;
  });
  if (!source) {
    source = capture::FrameSourceRegistry::instance().create(options.source, options.source_options, status);
    if (!source) return nullptr;  // (the future's destructor waits for the check)
  }
  svc->source_info_ = source->info();
  Checked checked = checking.get();
  choice = checked.choice;
  ProcessorFactory factory = std::move(checked.factory);
  *status = checked.status;
  if (!status->is_ok()) return nullptr;
  if (options.wrap_processors) factory = options.wrap_processors(std::move(factory));
  svc->notes_.push_back("processing: " + factory.describe);
  svc->backend_name_ = factory.describe.rfind("gpu", 0) == 0 || factory.describe.find("cuda depth cues") !=
                                                                     std::string::npos
                           ? "cuda"
                           : "cpu";
  if (options.stereo == "auto") svc->notes_.push_back("stereo: auto chose " + choice.stereo);
  if (choice.stereo == "none")
    svc->notes_.push_back(svc->source_info_.ground_truth
                              ? "stereo: no matcher (--stereo none): disparity from the source's ground truth"
                              : "stereo: no matcher (--stereo none) and no ground truth: frames render in focus");
  const bool has_stereo = choice.stereo != "none";
  const bool has_gt = svc->source_info_.ground_truth;

  // The device's own check of every candidate configuration.
  auto fit = std::make_shared<CalibrationFitCheck>(svc->source_info_.width, svc->source_info_.height);
  svc->config_.set_validator([has_stereo, has_gt, fit](const protocol::DeviceConfig& c, std::string* field) {
    if (c.calibration) {
      if (Status s = fit->check(*c.calibration, field); !s.is_ok()) return s;
    }
    if (c.stereo.source == protocol::DisparitySource::kMatcher && !has_stereo) {
      *field = "stereo.source";
      return Status(StatusCode::kUnavailable,
                    "stereo.source = matcher: no stereo matcher is running (start depthcued with --stereo auto, "
                    "opencv, reference or cuda)");
    }
    if (c.stereo.source == protocol::DisparitySource::kGroundTruth && !has_gt) {
      *field = "stereo.source";
      return Status(StatusCode::kUnavailable, "stereo.source = ground_truth: this source has no ground truth");
    }
    return Status::ok();
  });
  svc->config_.load();
  svc->notes_.push_back("configuration: " + svc->config_.origin());
  for (const auto& w : svc->config_.load_warnings()) spdlog::warn("configuration: {}", w);
  // The calibration of the command line, else an unrectified source's own,
  // installed over the saved one (and not saved by itself).
  std::string calibration_file = options.calibration_file, calibration_why = "--calibration";
  if (calibration_file.empty() && !svc->source_info_.rectified && !svc->source_info_.calibration_file.empty()) {
    calibration_file = svc->source_info_.calibration_file;
    calibration_why = "the unrectified source's calibration";
  }
  if (!calibration_file.empty()) {
    stereo::StereoCalibration cal;
    Status s = stereo::read_calibration_file(calibration_file, &cal);
    std::string field;
    if (s.is_ok())
      s = svc->config_.update(
          [&cal](const protocol::DeviceConfig& cur, protocol::DeviceConfig* next, std::string*) {
            *next = cur;
            next->calibration = cal;
            return Status::ok();
          },
          nullptr, "device (" + calibration_why + ")", nullptr, nullptr, &field);
    if (!s.is_ok()) {
      *status = {s.code(), calibration_why + " " + calibration_file + ": " + s.message() +
                               (field.empty() ? "" : " (field " + field + ")")};
      return nullptr;
    }
    svc->notes_.push_back("calibration: " + calibration_file + " installed (" + calibration_why + "; " +
                          (cal.rectified ? "rectified" : "unrectified: frames are rectified") + ")");
  } else if (!svc->source_info_.rectified && !svc->config_.current()->config.calibration) {
    svc->notes_.push_back("calibration: none for an unrectified source (install one: depthcue-ctl calibration load)");
  }

  auto& h = svc->handshake_;
  h.identity = default_identity(svc->source_info_);
  if (!options.identity.model.empty()) h.identity.model = options.identity.model;
  if (!options.identity.serial.empty()) h.identity.serial = options.identity.serial;
  if (!options.identity.name.empty()) h.identity.name = options.identity.name;
  h.capabilities.streams = {protocol::StreamKind::kEnhanced, protocol::StreamKind::kDisparity, protocol::StreamKind::kRawLeft};
  // The unrectified pair (field calibration's views) where the source has a right view.
  if (svc->source_info_.stereo) h.capabilities.streams.push_back(protocol::StreamKind::kRawPair);
  h.capabilities.codecs = {protocol::Codec::kRaw};
#if defined(DEPTHCUE_WITH_CODEC)
  h.capabilities.codecs.push_back(protocol::Codec::kJpeg);
#endif
#if defined(DEPTHCUE_WITH_H264)
  h.capabilities.codecs.push_back(protocol::Codec::kH264);
#endif
  h.capabilities.backends = {"cpu"};
  if (built_with_cuda()) h.capabilities.backends.push_back("cuda");
  h.capabilities.disparity_sources = {protocol::DisparitySource::kAuto};
  if (has_gt) h.capabilities.disparity_sources.push_back(protocol::DisparitySource::kGroundTruth);
  if (has_stereo) h.capabilities.disparity_sources.push_back(protocol::DisparitySource::kMatcher);
  h.capabilities.max_message_bytes = options.server.limits.max_message_bytes;
  h.capabilities.max_chunk_bytes = options.server.limits.max_chunk_bytes;
  h.capabilities.max_frame_bytes = options.server.limits.max_frame_bytes;
  h.capabilities.max_subscriptions = static_cast<std::uint32_t>(options.server.max_subscriptions);

  ServerOptions server = options.server;
  if (!options.credentials_file.empty()) {
    auto store = std::make_shared<CredentialStore>(options.credentials_file);
    Status c = store->load();
    if (!c.is_ok() && c.code() != StatusCode::kNotFound) {
      *status = {c.code(), "credentials: " + c.message()};
      return nullptr;
    }
    svc->notes_.push_back(c.is_ok() ? "credentials: " + std::to_string(store->size()) + " in " +
                                          options.credentials_file
                                    : "credentials: none provisioned yet (" + c.message() +
                                          "; depthcue-ctl credentials create writes it)");
    server.credentials = std::move(store);
  } else {
    svc->notes_.push_back("credentials: no credentials file: nobody can authenticate");
  }
  svc->server_ = std::make_unique<ControlServer>(server, svc->hub_, *svc, svc->handshake_);
  Service* raw = svc.get();
  svc->loop_ = std::make_unique<FrameLoop>(
      std::move(source), std::move(factory), svc->config_, svc->hub_, svc->stats_,
      [raw](protocol::Event e) { raw->server_->broadcast(e); }, options.frame_loop);
  svc->hub_.set_sent_listener([raw](const protocol::FrameMeta& m) {
    if (m.capture_time_unix_ns > 0 && !m.stale) raw->stats_.frame_sent((capture::unix_now_ns() - m.capture_time_unix_ns) / 1e6);
  });
  svc->config_.set_listener([raw](const ConfigSnapshot& snap, const std::vector<std::string>& paths,
                                  const std::string& who) {
    peer_log(spdlog::level::info, "configuration generation {} by {}: {} changed", snap.generation, who, paths.size());
    protocol::Event e;
    e.kind = protocol::Event::Kind::kConfigChanged;
    e.generation = snap.generation;
    e.paths = paths;
    e.text = who;
    e.time_unix_ns = capture::unix_now_ns();
    raw->server_->broadcast(e);
  });
  *status = Status::ok();
  return svc;
}

Status Service::start() {
  if (started_) return {StatusCode::kFailedPrecondition, "service already started"};
  std::vector<std::string> specs = {options_.listen};
  specs.insert(specs.end(), options_.also_listen.begin(), options_.also_listen.end());
  for (const auto& spec : specs) {
    if (Status s = check_listen_address(spec); !s.is_ok()) return s;
  }
  bool have_tcp = false;
  protocol::TcpEndpoint ep;  // the first TCP listener's, for discovery
  std::vector<std::string> uris;
  for (const auto& spec : specs) {
    Status s;
    if (is_usb_listen_address(spec)) {
#if defined(DEPTHCUE_WITH_USB)
      usb::GadgetOptions go;
      s = usb::parse_gadget_listen(spec, &go);
      go.serial = handshake_.identity.serial;
      std::unique_ptr<usb::GadgetListener> l;
      if (s.is_ok()) l = usb::GadgetListener::open(go, &s);
      if (l) {
        auto a = std::make_unique<UsbAcceptor>(std::move(l));
        notes_.push_back(access_note(spec, server_->requires_credentials(*a)));
        s = server_->start(std::move(a));
      }
      if (!s.is_ok()) s = {s.code(), "listen " + spec + ": " + s.message()};
      uris.push_back(usb_serial_uri(handshake_.identity.serial));
#endif
    } else {
      protocol::TcpEndpoint at, bound;
      s = protocol::parse_tcp_uri(spec, &at, true);
      std::unique_ptr<StreamAcceptor> a;
      if (s.is_ok()) a = make_tcp_acceptor(at, &s, &bound);
      if (a) {
        notes_.push_back(access_note(bound.uri(), server_->requires_credentials(*a)));
        s = server_->start(std::move(a));
      }
      if (s.is_ok()) {
        if (!have_tcp) ep = bound;
        have_tcp = true;
        uris.push_back(bound.uri());
      }
    }
    if (!s.is_ok()) {
      server_->stop();  // closes the listeners already open
      return s;
    }
  }
  control_uris_ = uris;
  tcp_endpoint_ = ep;
  started_ = true;
  if (options_.discovery_port >= 0 && !have_tcp) {
    notes_.push_back("discovery off: it advertises a TCP address, and this device listens on USB only");
    spdlog::info("{}", notes_.back());
  } else if (options_.discovery_port >= 0) {
    Status d;
    discovery_ = protocol::DiscoveryResponder::start(ep.host, static_cast<std::uint16_t>(options_.discovery_port),
                                                  handshake_.identity, ep.host, ep.port, &d);
    if (!discovery_) {
      spdlog::warn("discovery off: {}", d.message());
      notes_.push_back("discovery off: " + d.message());
    }
  }
  Status src = loop_->start();
  if (!src.is_ok()) notes_.push_back("source did not start (retrying): " + src.message());
  return Status::ok();
}

void Service::inject_processing_fault() {
  if (loop_) loop_->inject_fault();
}

void Service::inject_delays(std::chrono::milliseconds enhancement, std::chrono::milliseconds encode) {
  if (loop_) loop_->inject_delays(enhancement, encode);
}

void Service::stop() {
  if (!started_ || stopped_) return;
  stopped_ = true;
  discovery_.reset();
  server_->stop();
  loop_->stop();  // waits for the frame being processed, if any
}

protocol::TcpEndpoint Service::endpoint() const { return tcp_endpoint_; }

std::vector<std::string> Service::listeners() const { return server_->listeners(); }

std::uint16_t Service::discovery_port() const { return discovery_ ? discovery_->port() : 0; }

protocol::DeviceInfo Service::info() const {
  protocol::DeviceInfo d;
  d.identity = handshake_.identity;
  d.capabilities = handshake_.capabilities;
  d.source = source_info_.description;
  d.source_is_test = source_info_.is_test;
  d.backend = backend_name_;
  if (source_info_.calibration) {
    d.camera = *source_info_.calibration;
    d.camera_from_source = true;
  } else {
    d.camera = config_.current()->config.params.camera;
  }
  d.width_px = source_info_.width;
  d.height_px = source_info_.height;
  d.nominal_fps = source_info_.nominal_fps;
  d.config_origin = config_.origin();
  d.protocol_major = protocol::kProtocolMajor;
  d.protocol_minor = protocol::kProtocolMinor;
  return d;
}

FrameLoopProgress Service::frame_loop_progress() const {
  return loop_ ? loop_->progress() : FrameLoopProgress{};
}

protocol::Statistics Service::statistics() const {
  protocol::Statistics s;
  stats_.snapshot(&s);
  s.config_generation = config_.current()->generation;
  s.connections = server_->statistics();
  std::uint64_t dropped = hub_.accounting()->dropped.load();
  s.frames_dropped_subscribers = dropped;
  s.frame_queue_bytes = hub_.accounting()->bytes.load();
  s.frame_queue_bytes_max = hub_.accounting()->max_bytes.load();
  return s;
}

namespace {
void set_result(v1::Response* resp, const Status& s, const std::string& field = {}) {
  protocol::to_proto(protocol::to_result(s, field), resp->mutable_result());
}
}  // namespace

void Service::handle(const v1::Request& req, Connection& conn, v1::Response* resp) {
  const std::string who = conn.peer() + (conn.client_name().empty() ? "" : " (" + conn.client_name() + ")");
  switch (req.command_case()) {
    case v1::Request::kGetInfo: {
      protocol::to_proto(info(), resp->mutable_get_info());
      set_result(resp, Status::ok());
      return;
    }
    case v1::Request::kGetConfig: {
      const auto snap = config_.current();
      protocol::to_proto(snap->config, resp->mutable_get_config()->mutable_config());
      resp->mutable_get_config()->set_generation(snap->generation);
      set_result(resp, Status::ok());
      return;
    }
    case v1::Request::kSetConfig: {
      const auto& set = req.set_config();
      std::uint64_t gen = set.has_if_generation() ? set.if_generation() : 0;
      std::shared_ptr<const ConfigSnapshot> after;
      std::vector<std::string> changed;
      std::string field;
      Status s = config_.update(
          [&set](const protocol::DeviceConfig& cur, protocol::DeviceConfig* next, std::string* f) {
            std::vector<std::string> ch;
            return protocol::apply_update(cur, set, next, &ch, f);
          },
          set.has_if_generation() ? &gen : nullptr, who, &after, &changed, &field);
      if (!s.is_ok()) {
        peer_log(spdlog::level::info, "[{}] set_config refused: {}", conn.peer(), s.message());
        set_result(resp, s, field);
        return;
      }
      auto* r = resp->mutable_set_config();
      protocol::to_proto(after->config, r->mutable_config());
      r->set_generation(after->generation);
      for (const auto& p : changed) r->add_changed_paths(p);
      set_result(resp, Status::ok());
      return;
    }
    case v1::Request::kSaveConfig: {
      std::string path;
      std::uint64_t gen = 0;
      Status s = config_.save(&path, &gen);
      if (!s.is_ok()) {
        spdlog::error("save configuration: {}", s.message());
        set_result(resp, s);
        return;
      }
      peer_log(spdlog::level::info, "[{}] configuration generation {} saved to {}", conn.peer(), gen, path);
      resp->mutable_save_config()->set_path(path);
      resp->mutable_save_config()->set_generation(gen);
      set_result(resp, Status::ok());
      return;
    }
    case v1::Request::kResetConfig: {
      std::shared_ptr<const ConfigSnapshot> after;
      Status s = config_.reset(who, &after);
      if (!s.is_ok()) {
        set_result(resp, s);
        return;
      }
      protocol::to_proto(after->config, resp->mutable_reset_config()->mutable_config());
      resp->mutable_reset_config()->set_generation(after->generation);
      set_result(resp, Status::ok());
      return;
    }
    case v1::Request::kGetStatistics: {
      protocol::to_proto(statistics(), resp->mutable_get_statistics()->mutable_statistics());
      set_result(resp, Status::ok());
      return;
    }
    case v1::Request::kSubscribe:
    case v1::Request::kSnapshot: {
      protocol::SubscribeOptions o;
      std::string field;
      Status s;
      if (req.command_case() == v1::Request::kSubscribe) {
        s = protocol::from_proto(req.subscribe(), &o, &field);
      } else {
        v1::SubscribeRequest sr;
        sr.set_stream(req.snapshot().stream());
        sr.set_codec(req.snapshot().codec());
        sr.set_jpeg_quality(req.snapshot().jpeg_quality());
        sr.set_queue_depth(1);
        sr.set_max_frames(1);
        s = protocol::from_proto(sr, &o, &field);
        if (!field.empty()) field = "snapshot" + field.substr(field.find('.'));
        if (s.is_ok() && o.codec == protocol::Codec::kH264) {
          field = "snapshot.codec";
          s = {StatusCode::kInvalidArgument,
               "snapshot.codec = h264 is not offered: one frame of an H.264 stream is no picture (use jpeg or raw)"};
        }
      }
      if (s.is_ok() && !handshake_.capabilities.has_codec(o.codec)) {
        field = req.command_case() == v1::Request::kSubscribe ? "subscribe.codec" : "snapshot.codec";
        s = {StatusCode::kUnavailable,
             field + " = " + protocol::to_string(o.codec) + ": this build has no " +
                 (o.codec == protocol::Codec::kH264 ? "H.264 codec (x264, libavcodec)" : "JPEG codec (libjpeg-turbo)")};
      }
      if (s.is_ok() && o.stream == protocol::StreamKind::kRawPair && !source_info_.stereo) {
        field = req.command_case() == v1::Request::kSubscribe ? "subscribe.stream" : "snapshot.stream";
        s = {StatusCode::kUnavailable, field + " = raw_pair: this source (" + source_info_.description +
                                           ") delivers no right view"};
      }
      std::uint32_t id = 0;
      if (s.is_ok()) s = conn.subscribe(o, &id, &field);
      if (!s.is_ok()) {
        if (req.command_case() == v1::Request::kSnapshot) {
          // A snapshot's refusal names snapshot.*, in the field and in the text.
          if (field.rfind("subscribe.", 0) == 0) field = "snapshot" + field.substr(field.find('.'));
          std::string text = s.message();
          for (auto at = text.find("subscribe."); at != std::string::npos; at = text.find("subscribe.", at))
            text.replace(at, 10, "snapshot.");
          s = Status(s.code(), text);
        }
        set_result(resp, s, field);
        return;
      }
      peer_log(spdlog::level::info, "[{}] subscription {}: {} {}{}", conn.peer(), id, protocol::to_string(o.stream),
                   protocol::to_string(o.codec), o.max_frames == 1 ? " (snapshot)" : "");
      if (req.command_case() == v1::Request::kSubscribe) resp->mutable_subscribe()->set_subscription_id(id);
      else resp->mutable_snapshot()->set_subscription_id(id);
      set_result(resp, Status::ok());
      return;
    }
    case v1::Request::kUnsubscribe: {
      Status s = conn.unsubscribe(req.unsubscribe().subscription_id());
      if (!s.is_ok()) {
        set_result(resp, s, "unsubscribe.subscription_id");
        return;
      }
      resp->mutable_unsubscribe();
      set_result(resp, Status::ok());
      return;
    }
    case v1::Request::COMMAND_NOT_SET:
      break;
  }
  set_result(resp, Status(StatusCode::kInvalidArgument, "unknown request"), "request.command");
}

}  // namespace depthcue::device
