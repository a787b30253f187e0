#include "depthcue/device/control_server.h"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "depthcue/device/peer_log.h"
#include "depthcue/protocol/adapter.h"
#include "depthcue/protocol/utf8.h"
#include "depthcue/protocol/version.h"

namespace depthcue::device {

using protocol::MessageType;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

namespace {

// How long a connection the device ends keeps reading what its peer still sends,
// so that the close does not reset it (Connection::writer_main's end).
constexpr milliseconds kCloseLinger{2000};

std::string goodbye_message(protocol::ResultCode code, const std::string& text) {
  v1::Goodbye g;
  protocol::Result r;
  r.code = code;
  r.message = text;
  protocol::to_proto(r, g.mutable_reason());
  return protocol::serialize_for_peer(&g);
}

class TcpAcceptor final : public StreamAcceptor {
 public:
  explicit TcpAcceptor(std::unique_ptr<protocol::TcpListener> l) : listener_(std::move(l)) {}
  std::unique_ptr<protocol::ByteStream> accept(milliseconds timeout, Status* status) override {
    return listener_->accept(timeout, status);
  }
  void shutdown() override { listener_->shutdown(); }
  std::string describe() const override { return listener_->local_endpoint().uri(); }
  bool loopback() const override { return is_loopback_host(listener_->local_endpoint().host); }

 private:
  std::unique_ptr<protocol::TcpListener> listener_;
};

// Nothing began within the wait (the idle timeout), not a record cut short.
bool is_idle_timeout(const Status& s) {
  return s.code() == StatusCode::kTimeout && s.message().rfind("truncated", 0) != 0;
}

}  // namespace

std::unique_ptr<StreamAcceptor> make_tcp_acceptor(const protocol::TcpEndpoint& at, Status* status,
                                                  protocol::TcpEndpoint* bound) {
  auto l = protocol::TcpListener::listen(at, status);
  if (!l) return nullptr;
  if (bound) *bound = l->local_endpoint();
  return std::make_unique<TcpAcceptor>(std::move(l));
}

// ===========================================================================
// ControlServer

ControlServer::ControlServer(ServerOptions options, StreamHub& hub, RequestHandler& handler,
                             HandshakeInfo handshake)
    : options_(options),
      hub_(hub),
      handler_(handler),
      handshake_(std::move(handshake)),
      slots_(SlotLimits{options_.max_connections, options_.max_connections_per_peer, options_.max_handshaking,
                        options_.reserved_slots}),
      throttle_(options_.auth) {}

ControlServer::~ControlServer() { stop(); }

Status ControlServer::start(const protocol::TcpEndpoint& listen) {
  Status s;
  protocol::TcpEndpoint bound;
  auto a = make_tcp_acceptor(listen, &s, &bound);
  if (!a) return s;
  s = start(std::move(a));
  if (s.is_ok() && endpoint_.port == 0) endpoint_ = bound;
  return s;
}

Status ControlServer::start(std::unique_ptr<StreamAcceptor> acceptor) {
  if (!acceptor) return {StatusCode::kInvalidArgument, "ControlServer::start: no acceptor"};
  if (stop_.load()) return {StatusCode::kFailedPrecondition, "ControlServer::start: the server was stopped"};
  StreamAcceptor* a = acceptor.get();
  {
    std::lock_guard<std::mutex> lock(mu_);
    listener_names_.push_back(a->describe());
  }
  const bool required = requires_credentials(*a);
  acceptors_.push_back(std::move(acceptor));
  accept_threads_.emplace_back([this, a, required] { accept_main(*a, required); });
  return Status::ok();
}

bool ControlServer::requires_credentials(const StreamAcceptor& acceptor) const {
  switch (options_.access) {
    case AccessPolicy::kOpen: return false;
    case AccessPolicy::kRequired: return true;
    case AccessPolicy::kOpenOnLoopback: break;
  }
  return !acceptor.loopback();
}

std::vector<std::string> ControlServer::listeners() const {
  std::lock_guard<std::mutex> lock(mu_);
  return listener_names_;
}

void ControlServer::stop() {
  if (stop_.exchange(true)) return;
  for (auto& a : acceptors_) a->shutdown();
  for (auto& t : accept_threads_)
    if (t.joinable()) t.join();
  std::vector<std::shared_ptr<Connection>> all;
  {
    std::lock_guard<std::mutex> lock(mu_);
    all = connections_;
  }
  protocol::Result bye;
  bye.code = protocol::ResultCode::kUnavailable;
  bye.message = "device shutting down";
  for (auto& c : all) c->close(bye);
  constexpr milliseconds kStopWait{1500};
  const auto deadline = Clock::now() + kStopWait;
  for (auto& c : all)
    while (!c->finished() && Clock::now() < deadline) std::this_thread::sleep_for(milliseconds(10));
  for (auto& c : all)
    if (!c->finished()) {
      peer_log(spdlog::level::warn, "[{}] had not ended {} ms after the GOODBYE; cut", c->peer(), kStopWait.count());
      c->abort();
    }
  reap(true);
  acceptors_.clear();  // closes the listeners (a USB function detaches: the host sees an unplug)
}

void ControlServer::accept_main(StreamAcceptor& acceptor, bool credentials_required) {
  while (!stop_.load()) {
    Status s;
    auto stream = acceptor.accept(milliseconds(200), &s);
    reap(false);
    if (!stream) {
      if (s.code() != StatusCode::kTimeout && !stop_.load()) {
        spdlog::warn("accept: {}", s.message());
        std::this_thread::sleep_for(milliseconds(50));
      }
      continue;
    }
    ConnectionSlots::Ticket ticket;
    if (Status admit = slots_.admit(peer_address(stream->peer()), &ticket); !admit.is_ok()) {
      peer_log(spdlog::level::warn, "refusing {}: {}", stream->peer(), admit.message());
      protocol::RecordWriter w(*stream, options_.limits);
      (void)w.write(MessageType::kGoodbye, goodbye_message(protocol::ResultCode::kResourceExhausted, admit.message()),
                    nullptr, 0, milliseconds(200));
      stream->shutdown();
      continue;
    }
    auto c = std::make_shared<Connection>(std::move(stream), options_, hub_, handler_, handshake_,
                                          next_session_.fetch_add(1), event_sequence_, slots_, std::move(ticket),
                                          throttle_, credentials_required);
    {
      std::lock_guard<std::mutex> lock(mu_);
      connections_.push_back(c);
    }
    c->start();
  }
}

void ControlServer::reap(bool all) {
  std::vector<std::shared_ptr<Connection>> done;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = std::partition(connections_.begin(), connections_.end(),
                             [&](const auto& c) { return !(all || c->finished()); });
    done.assign(it, connections_.end());
    connections_.erase(it, connections_.end());
  }
  for (auto& c : done) c->join();
}

void ControlServer::broadcast(const protocol::Event& event) {
  protocol::Event e = event;
  e.event_sequence = event_sequence_.fetch_add(1) + 1;
  std::vector<std::shared_ptr<Connection>> all;
  {
    std::lock_guard<std::mutex> lock(mu_);
    all = connections_;
  }
  // A connection without a role learns nothing, events included.
  for (auto& c : all)
    if (c->ready() && c->role() != protocol::Role::kNone) c->send_event(e);
}

std::vector<protocol::ConnectionStatistics> ControlServer::statistics() const {
  std::vector<std::shared_ptr<Connection>> all;
  {
    std::lock_guard<std::mutex> lock(mu_);
    all = connections_;
  }
  std::vector<protocol::ConnectionStatistics> out;
  for (auto& c : all)
    if (!c->finished()) out.push_back(c->statistics());
  return out;
}

std::size_t ControlServer::connection_count() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::size_t n = 0;
  for (const auto& c : connections_) n += c->finished() ? 0 : 1;
  return n;
}

// ===========================================================================
// Connection

Connection::Connection(std::unique_ptr<protocol::ByteStream> stream, const ServerOptions& options, StreamHub& hub,
                       RequestHandler& handler, const HandshakeInfo& handshake, std::uint64_t session_id,
                       std::atomic<std::uint64_t>& event_sequence, ConnectionSlots& slots,
                       ConnectionSlots::Ticket ticket, AuthThrottle& throttle, bool credentials_required)
    : stream_(std::move(stream)),
      options_(options),
      hub_(hub),
      handler_(handler),
      handshake_(handshake),
      session_id_(session_id),
      event_sequence_(event_sequence),
      slots_(slots),
      ticket_(std::move(ticket)),
      throttle_(throttle),
      credentials_required_(credentials_required),
      peer_(stream_->peer()) {}

Connection::~Connection() {
  protocol::Result r;
  r.code = protocol::ResultCode::kUnavailable;
  r.message = "connection destroyed";
  close(r);
  join();
}

void Connection::start() {
  peer_log(spdlog::level::info, "[{}] connected (session {})", peer_, session_id_);
  reader_ = std::thread([this] { reader_main(); });
  writer_ = std::thread([this] { writer_main(); });
}

void Connection::join() {
  if (reader_.joinable()) reader_.join();
  if (writer_.joinable()) writer_.join();
}

std::string Connection::client_name() const {
  std::lock_guard<std::mutex> lock(mu_);
  return client_name_;
}

void Connection::close(const protocol::Result& reason) {
  std::vector<std::shared_ptr<Subscription>> subs;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (closing_) return;
    mark_closing_locked(reason);
    subs = subs_;
  }
  cv_.notify_all();
  // Stop offers at once; the hub forgets them when the threads end. (close() may
  // run inside a hub callback, so it must not call the hub.)
  for (auto& s : subs) s->cancel();
}

void Connection::mark_closing_locked(const protocol::Result& reason) {
  closing_ = true;
  // The device ends the connection, so the peer may still be sending: the reader
  // drains what comes (it leaves its loop at the next record or the peer's end) and
  // the writer half-closes after the GOODBYE and waits for it (writer_main's end).
  // Set here, not when the reader has left its loop: a writer that sends the
  // GOODBYE first would otherwise close the socket on unread input, and the reset
  // would throw away the last responses and the GOODBYE.
  draining_ = true;
  // The goodbye goes out even when the control queue is full.
  control_.push_back({MessageType::kGoodbye, goodbye_message(reason.code, reason.message)});
  control_bytes_ += control_.back().message.size();
}

void Connection::abort() { stream_->shutdown(); }

void Connection::fail(protocol::ResultCode code, const std::string& message) {
  peer_log(spdlog::level::warn, "[{}] closing: {}", peer_, message);
  protocol::Result r;
  r.code = code;
  r.message = message;
  close(r);
}

void Connection::drop_subscriptions() {
  std::vector<std::shared_ptr<Subscription>> subs;
  {
    std::lock_guard<std::mutex> lock(mu_);
    subs.swap(subs_);
    pending_.clear();
  }
  for (auto& s : subs) {
    s->cancel();
    hub_.remove(s.get());
  }
}

bool Connection::enqueue_control(MessageType type, std::string message, bool mark_ready) {
  // May run inside a hub callback (stream-state events): takes only this lock.
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (closing_) return false;
    if (control_.size() < options_.control_queue_records &&
        control_bytes_ + message.size() <= options_.control_queue_bytes) {
      control_bytes_ += message.size();
      control_.push_back({type, std::move(message)});
      if (mark_ready) ready_.store(true);
      cv_.notify_all();
      return true;
    }
    protocol::Result r;
    r.code = protocol::ResultCode::kResourceExhausted;
    r.message = control_.size() >= options_.control_queue_records
                    ? "the client does not read: " + std::to_string(options_.control_queue_records) +
                          " control records are waiting"
                    : "the client does not read: " + std::to_string(control_bytes_) +
                          " bytes of control records are waiting (at most " +
                          std::to_string(options_.control_queue_bytes) + ")";
    peer_log(spdlog::level::warn, "[{}] closing: {}", peer_, r.message);
    mark_closing_locked(r);
  }
  cv_.notify_all();
  return false;
}

void Connection::send_event(const protocol::Event& event) {
  v1::Event e;
  protocol::to_proto(event, &e);
  enqueue_control(MessageType::kEvent, protocol::serialize_for_peer(&e));
}

void Connection::stream_state_event(std::uint32_t id, protocol::StreamKind stream, protocol::StreamStateKind state,
                                    const std::string& reason) {
  protocol::Event e;
  e.kind = protocol::Event::Kind::kStreamState;
  e.subscription_id = id;
  e.stream = stream;
  e.state = state;
  e.text = reason;
  e.event_sequence = event_sequence_.fetch_add(1) + 1;
  e.time_unix_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                       std::chrono::system_clock::now().time_since_epoch())
                       .count();
  send_event(e);
}

Status Connection::subscribe(const protocol::SubscribeOptions& options, std::uint32_t* id, std::string* field) {
  std::shared_ptr<Subscription> s;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (closing_) return {StatusCode::kFailedPrecondition, "connection is closing"};
    if (subs_.size() >= static_cast<std::size_t>(options_.max_subscriptions))
      return {StatusCode::kUnavailable, "too many subscriptions on this connection (at most " +
                                            std::to_string(options_.max_subscriptions) + ")"};
    const std::uint32_t sid = next_sub_id_++;
    std::weak_ptr<Connection> weak = weak_from_this();
    auto wake = [weak] {
      if (auto c = weak.lock()) {
        {
          std::lock_guard<std::mutex> l(c->mu_);
          c->frames_waiting_ = true;
        }
        c->cv_.notify_all();
      }
    };
    const protocol::StreamKind kind = options.stream;
    auto on_state = [weak, sid, kind](protocol::StreamStateKind st, const std::string& why) {
      if (auto c = weak.lock()) c->stream_state_event(sid, kind, st, why);
    };
    s = std::make_shared<Subscription>(sid, options, wake, on_state, hub_.accounting());
  }
  // The hub's cap on distinct encodings (outside this connection's lock: the hub's lock comes first).
  if (Status r = hub_.reserve(s, options_.max_jpeg_outputs, options_.max_h264_outputs); !r.is_ok()) {
    if (field)
      *field = options.codec == protocol::Codec::kH264 ? "subscribe.h264_bitrate_kbps" : "subscribe.jpeg_quality";
    return r;
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!closing_) {
      subs_.push_back(s);
      pending_.push_back(s);
      *id = s->id();
      return Status::ok();
    }
  }
  hub_.remove(s.get());
  return {StatusCode::kFailedPrecondition, "connection is closing"};
}

void Connection::activate_pending() {
  std::vector<std::shared_ptr<Subscription>> pending;
  {
    std::lock_guard<std::mutex> lock(mu_);
    pending.swap(pending_);
    if (closing_) return;
  }
  for (auto& s : pending) {
    // STARTED first: while the camera is lost, add() tells STALLED and offers the
    // last frame marked stale.
    stream_state_event(s->id(), s->options().stream, protocol::StreamStateKind::kStarted, "");
    hub_.add(s);
  }
}

Status Connection::unsubscribe(std::uint32_t id) {
  std::shared_ptr<Subscription> s;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = std::find_if(subs_.begin(), subs_.end(), [&](const auto& p) { return p->id() == id; });
    if (it == subs_.end())
      return {StatusCode::kNotFound, "no subscription " + std::to_string(id) + " on this connection"};
    s = *it;
    subs_.erase(it);
    pending_.erase(std::remove(pending_.begin(), pending_.end(), s), pending_.end());
  }
  s->cancel();
  hub_.remove(s.get());
  stream_state_event(id, s->options().stream, protocol::StreamStateKind::kStopped, "unsubscribed");
  return Status::ok();
}

protocol::ConnectionStatistics Connection::statistics() const {
  protocol::ConnectionStatistics c;
  c.peer = peer_;
  c.connected_s = std::chrono::duration<double>(Clock::now() - connected_at_).count();
  std::lock_guard<std::mutex> lock(mu_);
  c.client_name = client_name_;
  c.sdk_version = sdk_version_;
  for (const auto& s : subs_) {
    c.subscriptions.push_back(s->statistics());
    c.queued_bytes += s->queued_bytes();
  }
  return c;
}

bool Connection::read_handshake(protocol::RecordReader& reader) {
  // The whole handshake (HELLO, and with credentials AUTH_RESPONSE) within the
  // handshake timeout of the accept (or the idle timeout, if shorter), however
  // its bytes come.
  const milliseconds hs = std::min(options_.handshake_timeout, options_.idle_timeout);
  reader.set_deadline(connected_at_ + hs);
  const std::string no_hello = "no complete HELLO within " + std::to_string(hs.count()) + " ms (handshake timeout)";
  protocol::RecordHeader h;
  bool closed = false;
  Status s = reader.read_header(&h, hs, &closed);
  if (closed) return false;
  if (!s.is_ok()) {
    fail(s.code() == StatusCode::kTimeout ? protocol::ResultCode::kTimeout : protocol::ResultCode::kBadFormat,
         s.code() == StatusCode::kTimeout ? no_hello : s.message());
    return false;
  }
  if (h.type != MessageType::kHello) {
    fail(protocol::ResultCode::kFailedPrecondition,
         std::string("the first record must be HELLO, got ") + protocol::to_string(h.type));
    return false;
  }
  std::string msg;
  s = reader.read_message(h, &msg, hs);
  if (!s.is_ok()) {
    fail(s.code() == StatusCode::kTimeout ? protocol::ResultCode::kTimeout : protocol::ResultCode::kBadFormat,
         s.code() == StatusCode::kTimeout ? no_hello : s.message());
    return false;
  }
  v1::Hello hello;
  if (!hello.ParseFromString(msg)) {
    fail(protocol::ResultCode::kBadFormat, "HELLO message does not parse");
    return false;
  }
  v1::HelloReply reply;
  reply.set_protocol_major(protocol::kProtocolMajor);
  reply.set_protocol_minor(protocol::kProtocolMinor);
  protocol::to_proto(handshake_.capabilities, reply.mutable_capabilities());
  reply.set_heartbeat_interval_ms(static_cast<std::uint32_t>(options_.heartbeat_interval.count()));
  reply.set_idle_timeout_ms(static_cast<std::uint32_t>(options_.idle_timeout.count()));
  reply.set_session_id(session_id_);
  reply.set_credentials_required(credentials_required_);
  Status v = protocol::check_peer_version(hello.protocol_major(), hello.protocol_minor());
  protocol::Result r;
  if (!v.is_ok()) {
    r.code = protocol::ResultCode::kVersionMismatch;
    r.message = v.message();
    r.field = "hello.protocol_major";
  }
  // The role: by the credentials, or the listener's for a connection without them.
  protocol::Role role = credentials_required_ ? protocol::Role::kNone : protocol::Role::kInstaller;
  std::string device_proof;
  if (v.is_ok() && hello.has_auth() &&
      !authenticate(reader, hello.auth(), hs - std::chrono::duration_cast<milliseconds>(Clock::now() - connected_at_),
                    &role, &device_proof, &r)) {
    if (r.code == protocol::ResultCode::kTimeout) {  // no AUTH_RESPONSE: like no HELLO
      fail(r.code, r.message);
      return false;
    }
    protocol::to_proto(r, reply.mutable_result());
    reply.set_role(protocol::to_string(protocol::Role::kNone));
    protocol::DeviceIdentity anonymous;
    anonymous.model = handshake_.identity.model;
    protocol::to_proto(anonymous, reply.mutable_identity());
    enqueue_control(MessageType::kHelloReply, protocol::serialize_for_peer(&reply));
    fail(r.code, r.message);
    return false;
  }
  reader.set_deadline({});
  // The handshake place becomes an established slot of the connection's role.
  Status slot;
  if (v.is_ok()) {
    std::lock_guard<std::mutex> lock(mu_);
    slot = slots_.establish(&ticket_, protocol::to_string(role));
  }
  if (!slot.is_ok()) {
    r.code = protocol::ResultCode::kResourceExhausted;
    r.message = slot.message();
  }
  // A connection without a role learns the model and the name only (as discovery does).
  protocol::DeviceIdentity identity = handshake_.identity;
  if (role == protocol::Role::kNone) identity.serial.clear(), identity.firmware_version.clear();
  protocol::to_proto(identity, reply.mutable_identity());
  reply.set_role(protocol::to_string(role));
  if (!device_proof.empty()) reply.set_device_proof(device_proof);
  protocol::to_proto(r, reply.mutable_result());
  if (!v.is_ok() || !slot.is_ok()) {
    enqueue_control(MessageType::kHelloReply, protocol::serialize_for_peer(&reply));
    if (!v.is_ok()) fail(protocol::ResultCode::kVersionMismatch, v.message());
    else fail(protocol::ResultCode::kResourceExhausted, slot.message());
    return false;
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    // Cut on a character boundary: statistics() sends it to every client.
    client_name_ = protocol::valid_utf8(hello.client_name(), kMaxClientNameBytes);
    sdk_version_ = protocol::valid_utf8(hello.sdk_version(), kMaxSdkVersionBytes);
  }
  role_.store(static_cast<int>(role));
  // Ready as the reply enters the queue, in one step: an event broadcast once the
  // client can have its reply reaches it (a configuration change another client
  // makes right after this handshake), and none is queued before the reply.
  if (!enqueue_control(MessageType::kHelloReply, protocol::serialize_for_peer(&reply), true)) return false;
  peer_log(spdlog::level::info, "[{}] handshake: {} (SDK {}) speaks protocol {}, role {}{}", peer_, client_name(),
           sdk_version_.empty() ? "unknown" : sdk_version_,
           protocol::version_string(hello.protocol_major(), hello.protocol_minor()), protocol::to_string(role),
           hello.has_auth() ? " (key " + hello.auth().key_id() + ")" : "");
  return true;
}

bool Connection::authenticate(protocol::RecordReader& reader, const v1::HelloAuth& auth, milliseconds timeout,
                              protocol::Role* role, std::string* device_proof, protocol::Result* refused) {
  const std::string addr = peer_address(peer_);
  auto refuse = [&](protocol::ResultCode code, const std::string& text, const std::string& field = {}) {
    refused->code = code;
    refused->message = text;
    refused->field = field;
    return false;
  };
  if (Status t = throttle_.check(addr); !t.is_ok()) return refuse(protocol::ResultCode::kPermissionDenied, t.message());
  if (Status k = protocol::check_key_id(auth.key_id()); !k.is_ok()) {
    throttle_.failed(addr);
    return refuse(protocol::ResultCode::kPermissionDenied, "credentials refused: " + k.message(), "hello.auth.key_id");
  }
  if (auth.client_nonce().size() != protocol::kNonceBytes) {
    throttle_.failed(addr);
    return refuse(protocol::ResultCode::kPermissionDenied,
                  "credentials refused: hello.auth.client_nonce is " + std::to_string(auth.client_nonce().size()) +
                      " bytes, not " + std::to_string(protocol::kNonceBytes),
                  "hello.auth.client_nonce");
  }
  // A fresh nonce of the device's: a proof recorded on another connection is worthless here.
  std::string device_nonce;
  if (Status rb = protocol::random_bytes(protocol::kNonceBytes, &device_nonce); !rb.is_ok())
    return refuse(protocol::ResultCode::kInternal, rb.message());
  v1::AuthChallenge challenge;
  challenge.set_device_nonce(device_nonce);
  challenge.set_session_id(session_id_);
  enqueue_control(MessageType::kAuthChallenge, challenge.SerializeAsString());
  const std::string late = "no AUTH_RESPONSE within the handshake timeout";
  if (timeout <= milliseconds(0)) return refuse(protocol::ResultCode::kTimeout, late);
  protocol::RecordHeader h;
  bool closed = false;
  Status s = reader.read_header(&h, timeout, &closed);
  if (closed || (!s.is_ok() && s.code() == StatusCode::kIoError))
    return refuse(protocol::ResultCode::kTimeout, "closed during the handshake");
  if (!s.is_ok()) return refuse(protocol::ResultCode::kTimeout, s.code() == StatusCode::kTimeout ? late : s.message());
  std::string msg;
  if (h.type == MessageType::kAuthResponse) s = reader.read_message(h, &msg, timeout);
  if (!s.is_ok()) return refuse(protocol::ResultCode::kTimeout, s.code() == StatusCode::kTimeout ? late : s.message());
  v1::AuthResponse response;
  if (h.type != MessageType::kAuthResponse || !response.ParseFromString(msg)) {
    throttle_.failed(addr);
    return refuse(protocol::ResultCode::kPermissionDenied,
                  std::string("credentials refused: the answer to AUTH_CHALLENGE must be AUTH_RESPONSE, got ") +
                      protocol::to_string(h.type));
  }
  // The proof is computed and compared whether the key exists or not (a random
  // secret stands in), in constant time: the answer's timing says nothing of
  // which keys exist or how close a guess came.
  protocol::Credential cred;
  std::string why;
  const bool known = options_.credentials && options_.credentials->find(auth.key_id(), &cred, &why);
  if (!options_.credentials) why = "no credentials are provisioned on this device";
  std::string secret = cred.secret;
  if (!known && !protocol::random_bytes(protocol::kSecretBytes, &secret).is_ok())
    secret.assign(protocol::kSecretBytes, '\0');
  const std::string expected = protocol::auth_proof(secret, protocol::ProofSide::kClient, auth.key_id(),
                                                    auth.client_nonce(), device_nonce, session_id_);
  const bool good = protocol::proofs_equal(expected, response.client_proof()) && known;
  if (!good) {
    throttle_.failed(addr);
    peer_log(spdlog::level::warn, "[{}] credentials refused for key {}: {} ({} failed attempts from {})", peer_,
             auth.key_id(), known ? "the proof does not match the key's secret" : why, throttle_.failures(addr), addr);
    return refuse(protocol::ResultCode::kPermissionDenied,
                  "credentials refused: key " + auth.key_id() +
                      " is unknown to this device or the proof does not match its secret (a rotated or revoked "
                      "credential?)");
  }
  throttle_.succeeded(addr);
  *role = cred.role;
  *device_proof = protocol::auth_proof(cred.secret, protocol::ProofSide::kDevice, auth.key_id(), auth.client_nonce(),
                                       device_nonce, session_id_, protocol::to_string(cred.role));
  return true;
}

void Connection::release_slot_if_done(std::atomic<bool>& mine) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    mine.store(true);
    if (reader_done_.load() && writer_done_.load()) ticket_.release();
  }
  cv_.notify_all();  // the writer may wait for the reader (writer_main's end)
}

void Connection::read_failed(const Status& s) {
  if (is_idle_timeout(s)) {
    fail(protocol::ResultCode::kTimeout,
         "nothing received for " + std::to_string(options_.idle_timeout.count()) + " ms (idle timeout)");
  } else if (s.code() == StatusCode::kTimeout) {
    fail(protocol::ResultCode::kTimeout, s.message());  // a record that stopped half-way
  } else if (s.code() == StatusCode::kIoError) {
    // The peer is gone: nobody to say goodbye to. A record cut short is logged as such.
    if (s.message().find("closed after") != std::string::npos) peer_log(spdlog::level::warn, "[{}] {}", peer_, s.message());
    else peer_log(spdlog::level::info, "[{}] {}", peer_, s.message());
  } else {
    fail(protocol::ResultCode::kBadFormat, s.message());
  }
}

void Connection::reader_main() {
  protocol::RecordReader reader(*stream_, options_.limits);
  reader.set_record_timeout(options_.record_timeout);
  const auto idle_now = [this] { return options_.idle_clock ? options_.idle_clock() : Clock::now(); };
  // The next record's header, or the idle timeout counted on idle_now() from the
  // start of the wait (ServerOptions::idle_clock).
  const auto next_header = [&](protocol::RecordHeader* h, bool* closed) {
    const auto since = idle_now();
    for (;;) {
      const auto left = options_.idle_timeout - std::chrono::duration_cast<milliseconds>(idle_now() - since);
      Status s = reader.read_header(h, std::max(left, milliseconds(1)), closed);
      if (*closed || !is_idle_timeout(s) || idle_now() - since >= options_.idle_timeout) return s;
      std::lock_guard<std::mutex> lock(mu_);
      if (closing_) return s;
    }
  };
  if (read_handshake(reader)) {
    for (;;) {
      protocol::RecordHeader h;
      bool closed = false;
      Status s = next_header(&h, &closed);
      {
        std::lock_guard<std::mutex> lock(mu_);
        if (closing_) break;
      }
      if (closed) {
        peer_log(spdlog::level::info, "[{}] closed by the client", peer_);
        break;
      }
      if (!s.is_ok()) {
        read_failed(s);
        break;
      }
      std::string msg;
      s = reader.read_message(h, &msg, options_.idle_timeout);
      if (!s.is_ok()) {
        read_failed(s);
        break;
      }
      if (h.type == MessageType::kHeartbeat) continue;
      if (h.type == MessageType::kGoodbye) {
        peer_log(spdlog::level::info, "[{}] said goodbye", peer_);
        break;
      }
      if (h.type != MessageType::kRequest) {
        fail(protocol::ResultCode::kFailedPrecondition,
             std::string("a client does not send ") + protocol::to_string(h.type) + " records");
        break;
      }
      v1::Request req;
      if (!req.ParseFromString(msg)) {
        fail(protocol::ResultCode::kBadFormat,
             "REQUEST message does not parse (" + std::to_string(msg.size()) + " bytes)");
        break;
      }
      v1::Response resp;
      resp.set_request_id(req.request_id());
      if (req.command_case() == v1::Request::COMMAND_NOT_SET) {
        protocol::Result r;
        r.code = protocol::ResultCode::kInvalidArgument;
        r.message = "request has no command (unknown to this device, protocol " +
                    protocol::version_string(protocol::kProtocolMajor, protocol::kProtocolMinor) + ")";
        r.field = "request.command";
        protocol::to_proto(r, resp.mutable_result());
      } else if (!protocol::role_allows(role(), required_role(req))) {
        // Refused before the handler sees it: nothing changes.
        const Status no = role_refusal(req, role());
        peer_log(spdlog::level::info, "[{}] {} refused: {}", peer_, command_name(req), no.message());
        protocol::to_proto(protocol::to_result(no, "request.command"), resp.mutable_result());
      } else {
        handler_.handle(req, *this, &resp);
      }
      if (!enqueue_control(MessageType::kResponse, protocol::serialize_for_peer(&resp))) break;
      activate_pending();
    }
  }
  bool device_ends = false;  // the device ends the connection while the peer may still send
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (closing_) {
      device_ends = true;
      draining_ = true;
    } else {
      closing_ = true;
      control_.clear();  // the peer is gone or said goodbye: nothing more to say
      control_bytes_ = 0;
    }
  }
  cv_.notify_all();
  drop_subscriptions();
  if (device_ends) {
    // Read and discard until the peer ends its side (a client closes on the GOODBYE),
    // the writer ends the stream, or the linger time passes (writer_main's end says why).
    char sink[4096];
    const auto until = Clock::now() + kCloseLinger;
    for (auto now = Clock::now(); now < until; now = Clock::now()) {
      const auto left = std::chrono::duration_cast<milliseconds>(until - now) + milliseconds(1);
      std::size_t got = 0;
      const Status s = stream_->read_some(sink, sizeof sink, left, &got);
      if (!s.is_ok() || got == 0) break;
    }
  }
  release_slot_if_done(reader_done_);
}

void Connection::writer_main() {
  protocol::RecordWriter writer(*stream_, options_.limits);
  const std::uint32_t chunk = std::min(options_.frame_chunk_bytes, options_.limits.max_chunk_bytes);
  OutputFramePtr frame;                  // being sent
  std::shared_ptr<Subscription> frame_sub;
  std::size_t frame_offset = 0;
  std::size_t rr = 0;                    // round-robin position over subscriptions
  auto last_write = Clock::now();
  bool ok = true;

  auto closing_now = [&] {
    std::lock_guard<std::mutex> lock(mu_);
    return closing_;
  };
  // Set when a wait for the socket ended because the connection started closing
  // (the records left and the GOODBYE are then still sent, below), not because the
  // transport failed or the peer took nothing for the send-stall timeout.
  bool interrupted_by_closing = false;
  auto write_record = [&](MessageType t, const std::string& msg, const std::uint8_t* p, std::size_t n,
                          bool lingering = false) {
    // Wait until the socket takes data (it holds at most ~128 KiB unsent).
    // While closing (lingering), each record gets one second at most.
    const bool goodbye = lingering || t == MessageType::kGoodbye;
    const auto stall_deadline = Clock::now() + (goodbye ? milliseconds(1000) : options_.send_stall_timeout);
    while (!stream_->wait_writable(milliseconds(50))) {
      if (!goodbye && closing_now()) {
        interrupted_by_closing = true;
        return false;
      }
      if (Clock::now() > stall_deadline) {
        if (goodbye) return false;
        fail(protocol::ResultCode::kTimeout,
             "the client accepted no data for " + std::to_string(options_.send_stall_timeout.count()) + " ms");
        return false;
      }
    }
    Status s = writer.write(t, msg, p, n, goodbye ? milliseconds(1000) : options_.send_stall_timeout);
    if (!s.is_ok()) {
      if (s.code() == StatusCode::kTimeout) fail(protocol::ResultCode::kTimeout, s.message());
      else peer_log(spdlog::level::info, "[{}] send: {}", peer_, s.message());
      return false;
    }
    last_write = Clock::now();
    return true;
  };

  while (ok) {
    ControlRecord rec;
    bool have_control = false;
    bool closing = false;
    {
      std::unique_lock<std::mutex> lock(mu_);
      const auto hb_due = last_write + options_.heartbeat_interval;
      cv_.wait_until(lock, std::min(hb_due, Clock::now() + milliseconds(100)), [&] {
        return closing_ || !control_.empty() || frames_waiting_ || frame != nullptr;
      });
      closing = closing_;
      if (closing) break;  // the goodbye is sent below
      if (!control_.empty()) {
        rec = std::move(control_.front());
        control_.pop_front();
        control_bytes_ -= std::min(control_bytes_, rec.message.size());
        have_control = true;
      }
      if (!have_control && !frame && !closing && frames_waiting_) {
        frames_waiting_ = false;
        // Round-robin: the next subscription after the last one served.
        const std::size_t n = subs_.size();
        for (std::size_t i = 0; i < n && !frame; ++i) {
          auto& s = subs_[(rr + i) % n];
          if (s->take(&frame)) {
            frame_sub = s;
            frame_offset = 0;
            rr = (rr + i + 1) % n;
          }
        }
        if (frame) frames_waiting_ = true;  // others may wait too: look again after this one
      }
    }
    if (have_control) {
      ok = write_record(rec.type, rec.message, nullptr, 0);
      if (!ok && interrupted_by_closing) {
        // Not sent: it goes first in what the closing says where the device ends the
        // connection (its GOODBYE is queued); a peer that ended it hears nothing more.
        std::lock_guard<std::mutex> lock(mu_);
        if (!control_.empty()) {
          control_bytes_ += rec.message.size();
          control_.push_front(std::move(rec));
        }
      }
      continue;
    }
    if (frame) {
      const std::size_t total = frame->payload.size();
      const std::size_t n = std::min<std::size_t>(chunk, total - frame_offset);
      if (frame_offset == 0) {
        protocol::FrameMeta m = frame->meta;
        m.subscription_id = frame_sub->id();
        m.subscription_dropped_frames = frame_sub->dropped();
        m.send_time_unix_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                  std::chrono::system_clock::now().time_since_epoch())
                                  .count();
        v1::FrameHeader hdr;
        protocol::to_proto(m, &hdr);
        ok = write_record(MessageType::kFrame, protocol::serialize_for_peer(&hdr), frame->payload.data(), n);
      } else {
        ok = write_record(MessageType::kFrameData, std::string(), frame->payload.data() + frame_offset, n);
      }
      frame_offset += n;
      if (ok && frame_offset >= total) {
        frame_sub->sent(total);
        hub_.frame_sent(frame->meta);
        if (frame_sub->finished()) {
          // A snapshot or a recording with max_frames: the stream ends here.
          const auto id = frame_sub->id();
          const auto kind = frame_sub->options().stream;
          {
            std::lock_guard<std::mutex> lock(mu_);
            subs_.erase(std::remove(subs_.begin(), subs_.end(), frame_sub), subs_.end());
          }
          frame_sub->cancel();
          hub_.remove(frame_sub.get());
          stream_state_event(id, kind, protocol::StreamStateKind::kEnded, "max_frames delivered");
        }
        frame.reset();
        frame_sub.reset();
      }
      continue;
    }
    if (Clock::now() - last_write >= options_.heartbeat_interval && ready_.load()) {
      v1::Heartbeat hb;
      hb.set_time_unix_ns(std::chrono::duration_cast<std::chrono::nanoseconds>(
                              std::chrono::system_clock::now().time_since_epoch())
                              .count());
      ok = write_record(MessageType::kHeartbeat, hb.SerializeAsString(), nullptr, 0);
    }
  }
  // Closing: say what is left, up to the goodbye (briefly: a peer that does not
  // read gets one second a record), then end the stream, which also wakes the reader.
  // A record whose wait the closing cut short does not stop this: the device cuts a
  // client that does not read while its socket is full, that is while the writer
  // waits, and that client must still learn why.
  bool said_goodbye = false;
  if (ok || interrupted_by_closing) {
    for (;;) {
      ControlRecord rec;
      {
        std::lock_guard<std::mutex> lock(mu_);
        if (control_.empty()) break;
        rec = std::move(control_.front());
        control_.pop_front();
        control_bytes_ -= std::min(control_bytes_, rec.message.size());
      }
      if (!write_record(rec.type, rec.message, nullptr, 0, true)) break;
      if (rec.type == MessageType::kGoodbye) {
        said_goodbye = true;
        break;
      }
    }
  }
  // A TCP socket closed (or shut for reading) with input still coming ends in a
  // reset, and the reset throws away what the peer has not yet received: the last
  // responses and the GOODBYE that says why. That is the peer the device cuts for
  // sending faster than it reads, or for a bad record. While the reader drains that
  // input (it stopped reading requests), the device only half-closes after the
  // GOODBYE and waits for the reader to see the peer's end, at most the linger time.
  // The wait ends early once the peer's kernel has acknowledged everything, the
  // GOODBYE and the half close included: what it acknowledged is in its receive
  // buffer, and a reset (a later write of the peer's meeting the closed socket)
  // can no longer take it away on Linux. That is the peer that sends nothing and
  // never closes, whose reader would otherwise see the closing only at the
  // linger's end (and which would hold its slot, and ControlServer::stop(), that
  // long). A peer whose receive buffer is full has unacknowledged bytes and gets
  // the whole linger.
  bool draining = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    draining = draining_;
  }
  if (said_goodbye && draining && stream_->shutdown_write()) {
    constexpr milliseconds kDeliveryPoll{10};
    const auto until = Clock::now() + kCloseLinger;
    std::unique_lock<std::mutex> lock(mu_);
    while (!reader_done_.load() && !stream_->peer_has_everything()) {
      const auto now = Clock::now();
      if (now >= until) break;
      cv_.wait_for(lock, std::min<Clock::duration>(kDeliveryPoll, until - now),
                   [&] { return reader_done_.load(); });
    }
  }
  stream_->shutdown();
  {
    std::lock_guard<std::mutex> lock(mu_);
    closing_ = true;
  }
  drop_subscriptions();
  release_slot_if_done(writer_done_);
  peer_log(spdlog::level::info, "[{}] disconnected (session {})", peer_, session_id_);
}

}  // namespace depthcue::device
