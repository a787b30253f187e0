// DeviceImpl's connection (device_impl.h): opening the stream (TCP or USB) and the
// handshake, sending requests, and the I/O thread that reads replies, events and
// frames, reconnects with back-off and restores the subscriptions.
#include "device_impl.h"

#if defined(DEPTHCUE_WITH_USB)
#include "depthcue/usb/host_stream.h"
#endif

namespace depthcue::host {

// ---------------------------------------------------------------------------
Status DeviceImpl::open_stream(std::unique_ptr<protocol::ByteStream>* out) {
  Status s;
#if defined(DEPTHCUE_WITH_USB)
  if (target_.usb) {
    auto stream = usb::UsbHostStream::connect(target_.usb_address, opt_.connect_timeout, &s);
    if (!stream) return s;
    {
      std::lock_guard<std::mutex> lock(send_mu_);
      usb_port_ = stream->device().port_path;
    }
    *out = std::move(stream);
    return Status::ok();
  }
#endif
  auto stream = protocol::TcpStream::connect(target_.tcp, opt_.connect_timeout, &s);
  if (!stream) return s;
  *out = std::move(stream);
  return Status::ok();
}

Status DeviceImpl::open(std::unique_ptr<protocol::ByteStream>* out, v1::HelloReply* reply) {
  std::unique_ptr<protocol::ByteStream> stream;
  Status s = open_stream(&stream);
  if (!s.is_ok()) return s;
  v1::Hello hello;
  hello.set_protocol_major(opt_.protocol_major);
  hello.set_protocol_minor(opt_.protocol_minor);
  hello.set_client_name(opt_.client_name);
  hello.set_sdk_version(protocol::kSoftwareVersion);
  const protocol::Credential* cred = opt_.credentials ? &*opt_.credentials : nullptr;
  std::string client_nonce;
  if (cred) {
    s = protocol::random_bytes(protocol::kNonceBytes, &client_nonce);
    if (!s.is_ok()) return s;
    hello.mutable_auth()->set_key_id(cred->key_id);
    hello.mutable_auth()->set_client_nonce(client_nonce);
  }
  protocol::RecordWriter w(*stream, opt_.limits);
  s = w.write(MessageType::kHello, hello.SerializeAsString(), nullptr, 0, opt_.connect_timeout);
  if (!s.is_ok()) return s;
  protocol::RecordReader r(*stream, opt_.limits);
  protocol::RecordHeader h;
  std::string msg;
  auto next_record = [&]() -> Status {
    bool closed = false;
    Status rs = r.read_header(&h, opt_.connect_timeout, &closed);
    if (rs.is_ok() && closed) rs = {StatusCode::kUnavailable, uri_ + " closed the connection during the handshake"};
    if (!rs.is_ok()) return rs;
    return r.read_message(h, &msg, opt_.connect_timeout);
  };
  s = next_record();
  if (!s.is_ok()) return s;
  std::string device_nonce;
  std::uint64_t session_id = 0;
  if (cred && h.type == MessageType::kAuthChallenge) {
    // The device's challenge: prove the secret without sending it.
    v1::AuthChallenge ch;
    if (!ch.ParseFromString(msg) || ch.device_nonce().size() != protocol::kNonceBytes)
      return {StatusCode::kBadFormat, uri_ + " sent an AUTH_CHALLENGE that does not parse"};
    device_nonce = ch.device_nonce();
    session_id = ch.session_id();
    v1::AuthResponse ar;
    ar.set_client_proof(protocol::auth_proof(cred->secret, protocol::ProofSide::kClient, cred->key_id, client_nonce,
                                          device_nonce, session_id));
    s = w.write(MessageType::kAuthResponse, ar.SerializeAsString(), nullptr, 0, opt_.connect_timeout);
    if (!s.is_ok()) return s;
    s = next_record();
    if (!s.is_ok()) return s;
  }
  if (h.type == MessageType::kGoodbye) {
    v1::Goodbye g;
    g.ParseFromString(msg);
    return {StatusCode::kUnavailable, uri_ + " refused the connection: " + g.reason().message()};
  }
  if (h.type != MessageType::kHelloReply || !reply->ParseFromString(msg))
    return {StatusCode::kBadFormat, uri_ + " answered the handshake with " + protocol::to_string(h.type)};
  const protocol::Result res = protocol::from_proto(reply->result());
  if (res.code == protocol::ResultCode::kVersionMismatch)
    return {StatusCode::kFailedPrecondition, uri_ + " refused the handshake: " + res.message};
  if (!res.ok()) return {protocol::to_status(res).code(), uri_ + " refused the handshake: " + res.message};
  if (cred) {
    // The device proves it knows the secret too, and that the role is the one it granted.
    if (device_nonce.empty() || reply->session_id() != session_id ||
        !protocol::proofs_equal(reply->device_proof(),
                             protocol::auth_proof(cred->secret, protocol::ProofSide::kDevice, cred->key_id, client_nonce,
                                               device_nonce, session_id, reply->role())))
      return {StatusCode::kPermissionDenied,
              uri_ + " did not prove that it knows the secret of key " + cred->key_id +
                  " (not the device these credentials belong to, or something in between)"};
  }
  *out = std::move(stream);
  return Status::ok();
}

void DeviceImpl::adopt(std::unique_ptr<protocol::ByteStream> stream, const v1::HelloReply& reply) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stop_) {  // shut down while this connection was being made: drop it
      stream->shutdown();
      return;
    }
  }
  {
    std::lock_guard<std::mutex> lock(send_mu_);
    stream_ = std::move(stream);
    heartbeat_ = milliseconds(std::max<std::uint32_t>(reply.heartbeat_interval_ms(), 100));
    idle_ = milliseconds(std::max<std::uint32_t>(reply.idle_timeout_ms(), 500));
    last_send_ns_.store(unix_now_ns());
  }
  ConnectionCallback cb;
  {
    std::lock_guard<std::mutex> lock(mu_);
    ++epoch_;
    {
      std::lock_guard<std::mutex> l2(send_mu_);
      stream_epoch_ = epoch_;
    }
    protocol::from_proto(reply.identity(), &info_.identity);
    protocol::from_proto(reply.capabilities(), &info_.capabilities);
    info_.protocol_major = reply.protocol_major();
    info_.protocol_minor = reply.protocol_minor();
    // A device that names no role has none of the roles' checks: everything is allowed.
    role_ = protocol::Role::kInstaller;
    if (!reply.role().empty() && !protocol::parse_role(reply.role(), &role_).is_ok()) role_ = protocol::Role::kNone;
    state_ = ConnectionState::kConnected;
    cb = conn_cb_;
  }
  clock_.reset();  // a new connection: the device may have restarted, its clock stepped
  cv_.notify_all();
  if (cb) post([cb] { cb(ConnectionState::kConnected, ""); });
}

Status DeviceImpl::connect_first() {
  std::unique_ptr<protocol::ByteStream> stream;
  v1::HelloReply reply;
  Status s = open(&stream, &reply);
  if (!s.is_ok()) return s;
  callback_thread_ = std::thread([this] {
    std::function<void()> fn;
    for (;;) {
      if (!callbacks_.pop(&fn, std::chrono::seconds(1))) {
        if (callbacks_.closed()) return;
        continue;
      }
      fn();
    }
  });
  adopt(std::move(stream), reply);
  io_thread_ = std::thread([this] { io_main(); });
  watchdog_thread_ = std::thread([this] { watchdog_main(); });
  if (target_.usb && opt_.reconnect) start_usb_monitor();
  // The rest of the device description (not told to a connection without a role).
  if (role() == protocol::Role::kNone) return Status::ok();
  v1::Request req;
  req.mutable_get_info();
  v1::Response resp;
  s = call(req, &resp);
  if (!s.is_ok()) return s;
  std::lock_guard<std::mutex> lock(mu_);
  protocol::from_proto(resp.get_info(), &info_);
  return Status::ok();
}

void DeviceImpl::shutdown() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stop_) return;
    stop_ = true;
    state_ = ConnectionState::kClosed;
  }
  cv_.notify_all();
  {
    std::lock_guard<std::mutex> lock(send_mu_);
    if (stream_) {
      // A polite goodbye, then close (wakes the reader).
      v1::Goodbye g;
      g.mutable_reason()->set_code(v1::RESULT_CODE_OK);
      g.mutable_reason()->set_message("client closing");
      protocol::RecordWriter w(*stream_, opt_.limits);
      (void)w.write(MessageType::kGoodbye, g.SerializeAsString(), nullptr, 0, milliseconds(200));
      stream_->shutdown();
    }
  }
#if defined(DEPTHCUE_WITH_USB)
  {
    std::unique_ptr<usb::UsbDeviceMonitor> m;
    {
      std::lock_guard<std::mutex> lock(mu_);
      m = std::move(usb_monitor_);
    }
    m.reset();  // waits for a callback that is running
  }
#endif
  if (io_thread_.joinable()) io_thread_.join();
  if (watchdog_thread_.joinable()) watchdog_thread_.join();
  disconnected("the Device was closed", true);  // fails what is pending, ends the subscriptions
  std::vector<std::shared_ptr<SubscriptionState>> subs;
  {
    std::lock_guard<std::mutex> lock(mu_);
    subs = subs_;
  }
  for (auto& s : subs) {
    s->queue.close();
    if (s->delivery.joinable() && s->delivery.get_id() != std::this_thread::get_id()) s->delivery.join();
  }
  callbacks_.close();
  if (callback_thread_.joinable() && callback_thread_.get_id() != std::this_thread::get_id()) callback_thread_.join();
}

void DeviceImpl::post(std::function<void()> fn) { callbacks_.push(std::move(fn)); }

void DeviceImpl::start_usb_monitor() {
#if defined(DEPTHCUE_WITH_USB)
  // Hotplug: a departure of the device in use ends its stream at once (its
  // transfers usually fail by themselves first); an arrival of a matching device
  // ends the reconnect backoff. The monitor is destroyed in shutdown(), before
  // this object, so the callback may use `this`.
  Status s;
  auto m = usb::UsbDeviceMonitor::start(
      [this](const usb::UsbDeviceEvent& e) {
        if (!e.device.matches(target_.usb_address)) return;
        if (e.kind == usb::UsbDeviceEventKind::kArrived) {
          {
            std::lock_guard<std::mutex> lock(mu_);
            if (state_ != ConnectionState::kReconnecting) return;  // the one in use, reported present
            usb_arrived_ = true;
          }
          cv_.notify_all();
          return;
        }
        std::lock_guard<std::mutex> lock(send_mu_);
        if (stream_ && usb_port_ == e.device.port_path) stream_->shutdown();  // the reader reconnects
      },
      true, &s);  // present ones too: a device leaves only after the monitor saw it arrive
  // Without hotplug (no udev, an old libusb) reconnects still come, by the backoff's retries.
  if (!m) return;
  std::lock_guard<std::mutex> lock(mu_);
  if (!stop_) usb_monitor_ = std::move(m);
#endif
}

Status DeviceImpl::send(MessageType t, const std::string& msg, std::uint64_t epoch) {
  std::lock_guard<std::mutex> lock(send_mu_);
  if (!stream_ || (epoch != 0 && epoch != stream_epoch_))
    return {StatusCode::kUnavailable, "not connected to " + uri_};
  protocol::RecordWriter w(*stream_, opt_.limits);
  Status s = w.write(t, msg, nullptr, 0, opt_.request_timeout);
  if (s.is_ok()) {
    last_send_ns_.store(unix_now_ns());
  } else if (s.code() == StatusCode::kTimeout || !stream_->reader_sees_write_errors()) {
    stream_->shutdown();  // the reader notices and reconnects
  }
  // Otherwise (TCP: the device reset or closed the connection) the reader reads what
  // arrived before the error, a GOODBYE with the device's reason included, then
  // meets the error itself and reconnects; a shutdown() here would throw that away.
  return s;
}

Status DeviceImpl::send_request(v1::Request& req, Done done, std::uint64_t* id_out) {
  std::uint64_t id, epoch;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (state_ != ConnectionState::kConnected) return {StatusCode::kUnavailable, "not connected to " + uri_};
    id = next_request_id_++;
    epoch = epoch_;
    pending_[id] = {epoch, std::move(done)};
  }
  req.set_request_id(id);
  Status s = send(MessageType::kRequest, req.SerializeAsString(), epoch);
  if (!s.is_ok()) {
    std::lock_guard<std::mutex> lock(mu_);
    pending_.erase(id);
    return s;
  }
  if (id_out) *id_out = id;
  return Status::ok();
}

Status DeviceImpl::call(v1::Request& req, v1::Response* resp, milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_until(lock, deadline, [&] {
      return stop_ || state_ == ConnectionState::kConnected || state_ == ConnectionState::kFailed;
    });
    if (stop_) return {StatusCode::kFailedPrecondition, "the device connection is closed"};
    if (state_ != ConnectionState::kConnected)
      return {state_ == ConnectionState::kFailed ? StatusCode::kFailedPrecondition : StatusCode::kUnavailable,
              "not connected to " + uri_ + (last_error_.empty() ? "" : ": " + last_error_)};
  }
  auto promise = std::make_shared<std::promise<v1::Response>>();
  auto future = promise->get_future();
  std::uint64_t id = 0;
  Status s = send_request(req, [promise](const v1::Response& r) { promise->set_value(r); }, &id);
  if (!s.is_ok()) return s;
  if (future.wait_until(deadline) != std::future_status::ready) {
    std::lock_guard<std::mutex> lock(mu_);
    pending_.erase(id);
    return {StatusCode::kTimeout, "no response from " + uri_ + " within " + std::to_string(timeout.count()) + " ms"};
  }
  *resp = future.get();
  return protocol::to_status(protocol::from_proto(resp->result()));
}

// ---------------------------------------------------------------------------
void DeviceImpl::io_main() {
  milliseconds backoff = opt_.backoff_initial;
  for (;;) {
    const std::string why = read_loop();
    bool give_up = !opt_.reconnect;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (stop_) return;
      give_up = give_up || state_ == ConnectionState::kFailed;
    }
    disconnected(why, give_up);
    if (give_up) return;
    // Reconnect with backoff.
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mu_);
        // A matching USB device plugged in (hotplug) ends the wait at once.
        cv_.wait_for(lock, backoff, [&] { return stop_ || usb_arrived_; });
        if (stop_) return;
        usb_arrived_ = false;
      }
      backoff = std::min(backoff * 2, opt_.backoff_max);
      std::unique_ptr<protocol::ByteStream> stream;
      v1::HelloReply reply;
      Status s = open(&stream, &reply);
      if (s.is_ok()) {
        backoff = opt_.backoff_initial;
        reconnects_.fetch_add(1);
        adopt(std::move(stream), reply);
        refresh_info_async();
        restore_subscriptions();
        break;
      }
      {
        std::lock_guard<std::mutex> lock(mu_);
        last_error_ = s.message();
        // Another major, or refused credentials: trying again cannot help (and
        // the device holds back a peer whose attempts keep failing).
        if (s.code() == StatusCode::kFailedPrecondition || s.code() == StatusCode::kPermissionDenied)
          state_ = ConnectionState::kFailed;
      }
      if (s.code() == StatusCode::kFailedPrecondition || s.code() == StatusCode::kPermissionDenied) {
        disconnected(s.message(), true);
        return;
      }
    }
  }
}

std::string DeviceImpl::read_loop() {
  protocol::ByteStream* stream = nullptr;
  milliseconds idle{10000}, heartbeat{1000};
  {
    std::lock_guard<std::mutex> lock(send_mu_);
    stream = stream_.get();
    idle = idle_;
    heartbeat = heartbeat_;
  }
  if (!stream) return "no connection";
  protocol::RecordReader reader(*stream, opt_.limits);
  protocol::FrameAssembler assembler;
  Frame pending_frame;
  auto last_rx = Clock::now();
  const milliseconds tick = std::min(heartbeat / 2, milliseconds(250));
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (stop_) return "closed";
    }
    // Heartbeat when we have sent nothing for a while.
    if (unix_now_ns() - last_send_ns_.load() >= heartbeat.count() * 1000000LL) {
      v1::Heartbeat hb;
      hb.set_time_unix_ns(unix_now_ns());
      (void)send(MessageType::kHeartbeat, hb.SerializeAsString(), 0);
    }
    protocol::RecordHeader h;
    bool closed = false;
    const std::uint64_t before = reader.bytes_read();
    Status s = reader.read_header(&h, tick, &closed, idle);
    if (closed) return uri_ + " closed the connection";
    if (!s.is_ok()) {
      if (s.code() == StatusCode::kTimeout && reader.bytes_read() == before) {
        if (Clock::now() - last_rx > idle) return uri_ + " sent nothing for " + std::to_string(idle.count()) + " ms";
        continue;
      }
      return s.message();
    }
    last_rx = Clock::now();
    // When the record's header arrived, before its message and payload: the
    // device clock's samples (DeviceClockEstimator).
    const std::int64_t header_unix_ns = unix_now_ns(), header_steady_ns = steady_now_ns();
    std::string msg;
    s = reader.read_message(h, &msg, idle);
    if (!s.is_ok()) return s.message();
    switch (h.type) {
      case MessageType::kResponse: {
        v1::Response resp;
        if (!resp.ParseFromString(msg)) return "RESPONSE from " + uri_ + " does not parse";
        Done done;
        {
          std::lock_guard<std::mutex> lock(mu_);
          auto it = pending_.find(resp.request_id());
          if (it != pending_.end()) {
            done = std::move(it->second.second);
            pending_.erase(it);
          }
        }
        if (done) done(resp);
        break;
      }
      case MessageType::kEvent: {
        v1::Event e;
        if (!e.ParseFromString(msg)) return "EVENT from " + uri_ + " does not parse";
        on_event(e);
        break;
      }
      case MessageType::kFrame:
      case MessageType::kFrameData: {
        if (h.type == MessageType::kFrame) {
          v1::FrameHeader fh;
          if (!fh.ParseFromString(msg)) return "FRAME header from " + uri_ + " does not parse";
          clock_.sample(fh.send_time_unix_ns(), header_unix_ns, header_steady_ns);
          Frame f;
          s = protocol::from_proto(fh, &f.meta, opt_.limits.max_frame_bytes);
          if (s.is_ok()) s = assembler.begin(f.meta.payload_bytes, opt_.limits.max_frame_bytes);
          if (!s.is_ok()) return "bad frame from " + uri_ + ": " + s.message();
          pending_frame = std::move(f);
        }
        if (h.payload_bytes > 0 || h.type == MessageType::kFrameData) {
          std::uint8_t* dst = nullptr;
          s = assembler.reserve(h.payload_bytes, &dst);
          if (!s.is_ok()) return "bad frame data from " + uri_ + ": " + s.message();
          s = reader.read_payload(h, dst, idle);
          if (!s.is_ok()) return s.message();
          assembler.commit(h.payload_bytes);
        }
        if (assembler.complete()) {
          pending_frame.payload = assembler.take();
          pending_frame.receive_time_unix_ns = unix_now_ns();
          pending_frame.device_clock_offset_ns = estimate_clock_.load() ? clock_.offset_ns() : 0;
          deliver(std::move(pending_frame));
          pending_frame = Frame{};
        }
        break;
      }
      case MessageType::kHeartbeat: {
        v1::Heartbeat hb;
        if (hb.ParseFromString(msg)) clock_.sample(hb.time_unix_ns(), header_unix_ns, header_steady_ns);
        break;
      }
      case MessageType::kGoodbye: {
        v1::Goodbye g;
        g.ParseFromString(msg);
        const protocol::Result r = protocol::from_proto(g.reason());
        if (r.code == protocol::ResultCode::kVersionMismatch) {
          std::lock_guard<std::mutex> lock(mu_);
          state_ = ConnectionState::kFailed;
        }
        return uri_ + " said goodbye: " + r.message;
      }
      default:
        return std::string("unexpected ") + protocol::to_string(h.type) + " record from " + uri_;
    }
  }
}

void DeviceImpl::disconnected(const std::string& why, bool give_up) {
  std::map<std::uint64_t, std::pair<std::uint64_t, Done>> failed;
  ConnectionCallback cb;
  ConnectionState st;
  {
    std::lock_guard<std::mutex> l2(send_mu_);
    if (stream_) stream_->shutdown();
    stream_.reset();
    stream_epoch_ = 0;
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    failed.swap(pending_);
    last_error_ = why;
    if (state_ != ConnectionState::kClosed)
      state_ = give_up ? ConnectionState::kFailed : ConnectionState::kReconnecting;
    st = state_;
    for (auto& s : subs_) s->server_id.store(0);
    cb = conn_cb_;
  }
  cv_.notify_all();
  v1::Response lost;
  lost.mutable_result()->set_code(v1::RESULT_CODE_UNAVAILABLE);
  lost.mutable_result()->set_message("connection to " + uri_ + " lost: " + why);
  for (auto& p : failed) {
    lost.set_request_id(p.first);
    p.second.second(lost);
  }
  if (give_up) {
    std::vector<std::shared_ptr<SubscriptionState>> subs;
    {
      std::lock_guard<std::mutex> lock(mu_);
      subs = subs_;
    }
    for (auto& s : subs) {
      s->ended.store(true);
      s->queue.close();
    }
  }
  if (cb) post([cb, st, why] { cb(st, why); });
}

void DeviceImpl::refresh_info_async() {
  v1::Request req;
  req.mutable_get_info();
  std::weak_ptr<DeviceImpl> weak = weak_from_this();
  (void)send_request(req, [weak](const v1::Response& r) {
    auto self = weak.lock();
    if (!self || !r.has_get_info()) return;
    std::lock_guard<std::mutex> lock(self->mu_);
    protocol::from_proto(r.get_info(), &self->info_);
  }, nullptr);
}

void DeviceImpl::restore_subscriptions() {
  std::vector<std::shared_ptr<SubscriptionState>> subs;
  {
    std::lock_guard<std::mutex> lock(mu_);
    subs = subs_;
  }
  for (auto& s : subs) {
    if (!s->active.load() || s->ended.load()) continue;
    v1::Request req;
    protocol::to_proto(s->options, req.mutable_subscribe());
    std::weak_ptr<SubscriptionState> ws = s;
    (void)send_request(req, [ws](const v1::Response& r) {
      auto st = ws.lock();
      if (!st) return;
      if (r.result().code() == v1::RESULT_CODE_OK) st->server_id.store(r.subscribe().subscription_id());
    }, nullptr);
  }
}

void DeviceImpl::deliver(Frame&& f) {
  std::shared_ptr<SubscriptionState> target;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& s : subs_)
      if (s->server_id.load() == f.meta.subscription_id) target = s;
  }
  if (!target) return;  // a subscription just cancelled
  target->received.fetch_add(1);
  std::vector<protocol::Event> events;
  {
    std::lock_guard<std::mutex> lock(target->watch_mu);
    if (target->watch) {
      const std::int64_t age_ns = f.receive_time_unix_ns - f.meta.capture_time_unix_ns - f.device_clock_offset_ns;
      target->watch->on_frame(f.meta, age_ns, f.receive_time_unix_ns, steady_now_ns(), &events);
    }
  }
  target->queue.push(std::move(f));
  raise(events);
}

void DeviceImpl::raise(std::vector<protocol::Event>& events) {
  if (events.empty()) return;
  EventCallback cb;
  {
    std::lock_guard<std::mutex> lock(mu_);
    cb = event_cb_;
  }
  if (!cb) return;
  for (auto& e : events) post([cb, e = std::move(e)] { cb(e); });
  events.clear();
}

void DeviceImpl::watchdog_main() {
  // Stalled is the one condition no frame can report: checked here, on time.
  for (;;) {
    std::vector<std::shared_ptr<SubscriptionState>> subs;
    std::string why;
    milliseconds tick{50};
    {
      std::unique_lock<std::mutex> lock(mu_);
      if (watch_opts_.stalled_after.count() > 0)
        tick = std::clamp(milliseconds(watch_opts_.stalled_after.count() / 5), milliseconds(5), milliseconds(100));
      cv_.wait_for(lock, tick, [this] { return stop_; });
      if (stop_) return;
      subs = subs_;
      if (state_ != ConnectionState::kConnected)
        why = std::string("the connection is ") + to_string(state_) + (last_error_.empty() ? "" : ": " + last_error_);
    }
    std::vector<protocol::Event> events;
    const std::int64_t unix_ns = unix_now_ns(), steady_ns = steady_now_ns();
    for (auto& s : subs) {
      if (s->ended.load()) continue;
      std::lock_guard<std::mutex> lock(s->watch_mu);
      if (!s->watch) continue;
      s->watch->check(unix_ns, steady_ns,
                      why.empty() && !s->device_stalled.empty() ? "the device says: " + s->device_stalled : why,
                      &events);
    }
    raise(events);
  }
}

Status DeviceImpl::set_picture_watch(const PictureWatchOptions& o) {
  if (Status s = validate(o); !s.is_ok()) return s;
  std::vector<std::shared_ptr<SubscriptionState>> subs;
  {
    std::lock_guard<std::mutex> lock(mu_);
    watch_opts_ = o;
    estimate_clock_.store(o.clock == DeviceClock::kEstimated);
    subs = subs_;
  }
  cv_.notify_all();  // the watchdog's tick follows the new limit
  for (auto& s : subs) {
    std::lock_guard<std::mutex> lock(s->watch_mu);
    if (s->watch)
      s->watch = std::make_unique<PictureWatch>(o, s->client_id, s->options.stream, s->options.max_rate_fps,
                                                steady_now_ns());
  }
  return Status::ok();
}

void DeviceImpl::on_event(const v1::Event& pe) {
  protocol::Event e;
  if (!protocol::from_proto(pe, &e).is_ok()) return;  // a kind from a newer minor: ignored
  EventCallback cb;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (e.kind == protocol::Event::Kind::kStreamState &&
        (e.state == protocol::StreamStateKind::kStalled || e.state == protocol::StreamStateKind::kResumed)) {
      for (auto& s : subs_) {
        if (s->server_id.load() != e.subscription_id) continue;
        std::lock_guard<std::mutex> l2(s->watch_mu);
        s->device_stalled = e.state == protocol::StreamStateKind::kStalled ? (e.text.empty() ? "stalled" : e.text) : "";
      }
    }
    if (e.kind == protocol::Event::Kind::kStreamState && e.state == protocol::StreamStateKind::kEnded) {
      for (auto& s : subs_) {
        if (s->server_id.load() == e.subscription_id) {
          s->ended.store(true);
          s->server_id.store(0);
          s->queue.close();  // next() drains what arrived, then reports the end
        }
      }
    }
    cb = event_cb_;
  }
  if (cb) post([cb, e] { cb(e); });
}

}  // namespace depthcue::host
