// depthcue: the device's control and stream server (docs/PROTOCOL.md), over any
// byte stream: TCP, and USB bulk endpoints (docs/USB.md), with the same framing.
//
// One accept thread per listener (StreamAcceptor: a TCP listener, a USB function;
// several may serve at once); per client connection two threads:
//   reader  reads records, enforces the framing limits and the idle timeout,
//           answers requests (through the RequestHandler) and handles heartbeats.
//           Any framing or parse error, an unknown message type, a record a client
//           must not send, or silence longer than the idle timeout ends that one
//           connection: a GOODBYE naming the reason, then close. Nothing a client
//           sends can stop the service or another connection.
//   writer  sends control records (responses, events, heartbeats, goodbye) before
//           frame data, at every opportunity: frames go out in chunks of at most
//           128 KiB (FRAME, then FRAME_DATA records), and the stream keeps at most
//           about 128 KiB unsent (TCP_NOTSENT_LOWAT; the USB function's
//           writable_below), so a control reply waits for
//           at most about one chunk, never for a whole frame. Subscriptions with
//           waiting frames are served round-robin.
// Bounded per connection: the control queue (1024 records and 4 MiB; a client
// that lets it fill up is disconnected), each subscription's frame queue (latest frame wins),
// and a peer that accepts no bytes for the send-stall timeout is disconnected.
// Bounded per peer (ConnectionSlots): connections in their handshake (which must
// be complete within the handshake timeout), connections from one address, and
// the established connections, with slots that can be kept for a role. A record
// must be complete within the record timeout once begun (no slow trickle).
//
// Roles (docs/SECURITY.md): the handshake gives every connection a role, by its
// credentials (the HMAC challenge-response of protocol/auth.h, checked against
// ServerOptions::credentials) or, without them, by its listener's access policy
// (installer where the listener is open, none where it needs credentials). The
// reader refuses a request the role may not make (PERMISSION_DENIED naming the
// role needed) before the RequestHandler sees it; a connection without a role
// gets no events. Failed authentications are held back per peer (AuthThrottle).
//
// Thread-safety: thread-safe.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "depthcue/device/authentication.h"
#include "depthcue/device/connection_slots.h"
#include "depthcue/device/stream_hub.h"
#include "depthcue/protocol/framing.h"
#include "depthcue/protocol/tcp.h"
#include "depthcue/protocol/types.h"
#include "depthcue/status.h"

namespace depthcue::v1 {
class Request;
class Response;
class Event;
class HelloAuth;
}  // namespace depthcue::v1

namespace depthcue::device {

class Connection;

/// Where client connections come from: a TCP listener (make_tcp_acceptor), a USB
/// gadget function (the Service makes one for a usb listen address), a test's own.
/// Thread-safety: accept() from one thread, shutdown() from any.
class StreamAcceptor {
 public:
  virtual ~StreamAcceptor() = default;
  /// Waits at most `timeout`: a connected stream, or null with *status kTimeout
  /// (nothing came) or another code (kAborted / kIoError once shut down).
  virtual std::unique_ptr<protocol::ByteStream> accept(std::chrono::milliseconds timeout, Status* status) = 0;
  /// Wakes accept() and refuses further connections. Idempotent.
  virtual void shutdown() = 0;
  /// For logs: "tcp://127.0.0.1:7530", "usb:/dev/usb-ffs/depthcue (gadget ..., UDC ...)".
  virtual std::string describe() const = 0;
  /// Only this machine can reach it (a TCP listener bound to a loopback
  /// address): AccessPolicy::kOpenOnLoopback lets its connections in without
  /// credentials. False for everything else (USB too).
  virtual bool loopback() const { return false; }
};

/// Listens on TCP (port 0 picks a free one); null with *status when it cannot.
/// *bound (if not null) receives the address actually bound.
std::unique_ptr<StreamAcceptor> make_tcp_acceptor(const protocol::TcpEndpoint& at, Status* status,
                                                  protocol::TcpEndpoint* bound = nullptr);

/// Answers requests; implemented by the Service. Called on a connection's reader
/// thread (several connections at once).
class RequestHandler {
 public:
  virtual ~RequestHandler() = default;
  virtual void handle(const v1::Request& request, Connection& connection, v1::Response* response) = 0;
};

/// The longest client name (HELLO.client_name) the device keeps, in bytes; a
/// longer one is cut on a UTF-8 character boundary.
constexpr std::size_t kMaxClientNameBytes = 200;
/// The longest SDK version (HELLO.sdk_version) the device keeps, in bytes; cut
/// like the client name.
constexpr std::size_t kMaxSdkVersionBytes = 64;

struct ServerOptions {
  protocol::FramingLimits limits;
  std::chrono::milliseconds heartbeat_interval{1000};
  std::chrono::milliseconds idle_timeout{10000};      ///< nothing received for this long: close
  /// The clock the idle timeout is counted on; empty: std::chrono::steady_clock.
  /// The socket is waited on for what this clock says is left of the timeout (at
  /// least 1 ms), and again while it says the timeout has not passed: a test's
  /// clock decides when a quiet peer is idle, whatever the scheduling.
  std::function<std::chrono::steady_clock::time_point()> idle_clock;
  std::chrono::milliseconds send_stall_timeout{10000};  ///< peer accepts no bytes for this long: close
  /// The whole HELLO must have arrived this long after the connection was accepted.
  std::chrono::milliseconds handshake_timeout{5000};
  /// A record, once begun, must be complete within this long (a peer that
  /// trickles bytes in to stay under the idle timeout is closed).
  std::chrono::milliseconds record_timeout{5000};
  int max_connections = 16;    ///< established connections, every listener together
  int max_connections_per_peer = 8;  ///< from one peer address, in their handshake or established
  int max_handshaking = 8;     ///< connections accepted that have not finished their handshake
  /// Slots kept for the connections of one role (see ConnectionSlots; the roles
  /// are protocol::to_string(Role): "installer", "viewer", "none"); empty: one
  /// pool. By default a flood of viewers (or of unauthenticated connections)
  /// leaves installers two slots, and the other way round.
  std::map<std::string, int> reserved_slots{{"installer", 2}, {"viewer", 2}};
  /// Which listeners let unauthenticated connections in with a role.
  AccessPolicy access = AccessPolicy::kOpenOnLoopback;
  /// The credentials accepted; null: none (nobody can authenticate).
  std::shared_ptr<CredentialStore> credentials;
  AuthLimits auth;
  int max_subscriptions = 8;   ///< per connection
  /// Distinct JPEG encodings (stream and quality) of the whole device: each costs
  /// one encode per frame; subscriptions of a quality in use share it.
  int max_jpeg_outputs = 4;
  /// Distinct H.264 encoders (stream, bitrate, VBV, refresh) of the whole device:
  /// an x264 encoder each, and one encode per frame; subscriptions that ask for
  /// the same share it.
  int max_h264_outputs = 2;
  std::size_t control_queue_records = 1024;
  /// The control queue's bytes (responses, events): a client that lets more wait
  /// is disconnected, however few records they are.
  std::size_t control_queue_bytes = 4u << 20;
  std::uint32_t frame_chunk_bytes = 128 * 1024;
};

/// What a connection needs to answer the handshake.
struct HandshakeInfo {
  protocol::DeviceIdentity identity;
  protocol::Capabilities capabilities;
};

class ControlServer {
 public:
  ControlServer(ServerOptions options, StreamHub& hub, RequestHandler& handler, HandshakeInfo handshake);
  ~ControlServer();
  /// Binds and starts accepting on TCP. Port 0 picks a free port (see endpoint()).
  Status start(const protocol::TcpEndpoint& listen);
  /// Starts accepting from `acceptor` (a USB function, ...) on its own thread.
  /// Either start() may be called more than once before stop(): every listener
  /// serves at the same time, max_connections counts them all.
  Status start(std::unique_ptr<StreamAcceptor> acceptor);
  /// Whether connections from `acceptor` need credentials to have a role (the
  /// access policy applied to it).
  bool requires_credentials(const StreamAcceptor& acceptor) const;
  /// Says GOODBYE ("device shutting down") to every client, closes, joins.
  void stop();
  /// The first TCP listener's bound address (empty host and port 0 when none).
  protocol::TcpEndpoint endpoint() const { return endpoint_; }
  /// describe() of every listener, in the order they were started.
  std::vector<std::string> listeners() const;
  /// Sends an event to every connection that finished its handshake.
  void broadcast(const protocol::Event& event);
  std::vector<protocol::ConnectionStatistics> statistics() const;
  std::size_t connection_count() const;
  const ServerOptions& options() const { return options_; }
  const ConnectionSlots& slots() const { return slots_; }
  AuthThrottle& throttle() { return throttle_; }

 private:
  void accept_main(StreamAcceptor& acceptor, bool credentials_required);
  void reap(bool all);
  ServerOptions options_;
  StreamHub& hub_;
  RequestHandler& handler_;
  HandshakeInfo handshake_;
  ConnectionSlots slots_;
  AuthThrottle throttle_;
  std::vector<std::unique_ptr<StreamAcceptor>> acceptors_;  // start()/stop() thread only
  std::vector<std::thread> accept_threads_;
  std::vector<std::string> listener_names_;  // under mu_
  protocol::TcpEndpoint endpoint_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mu_;
  std::vector<std::shared_ptr<Connection>> connections_;
  std::atomic<std::uint64_t> next_session_{1};
  std::atomic<std::uint64_t> event_sequence_{0};
};

/// One client connection (see ControlServer). Its public methods are for the
/// RequestHandler.
class Connection : public std::enable_shared_from_this<Connection> {
 public:
  Connection(std::unique_ptr<protocol::ByteStream> stream, const ServerOptions& options, StreamHub& hub,
             RequestHandler& handler, const HandshakeInfo& handshake, std::uint64_t session_id,
             std::atomic<std::uint64_t>& event_sequence, ConnectionSlots& slots, ConnectionSlots::Ticket ticket,
             AuthThrottle& throttle, bool credentials_required);
  ~Connection();
  void start();
  /// Ends the connection: GOODBYE with `reason`, then close. Idempotent, non-blocking.
  void close(const protocol::Result& reason);
  /// Shuts the stream down now (a peer that does not read during close).
  void abort();
  bool finished() const { return reader_done_.load() && writer_done_.load(); }
  void join();

  /// Adds a subscription (kUnavailable beyond max_subscriptions). *id > 0. It
  /// starts receiving frames once the response to the current request is queued,
  /// so a client never sees a frame before the reply that names its subscription.
  /// A JPEG subscription that needs a new encoding beyond max_jpeg_outputs is
  /// refused (*field: subscribe.jpeg_quality), an H.264 one beyond max_h264_outputs
  /// too (*field: subscribe.h264_bitrate_kbps).
  Status subscribe(const protocol::SubscribeOptions& options, std::uint32_t* id, std::string* field = nullptr);
  Status unsubscribe(std::uint32_t id);
  /// Queues an event (dropped if the connection is closing). Thread-safe.
  void send_event(const protocol::Event& event);
  bool ready() const { return ready_.load(); }

  const std::string& peer() const { return peer_; }
  std::string client_name() const;
  /// What this connection may do (set by the handshake; kNone before it).
  protocol::Role role() const { return static_cast<protocol::Role>(role_.load()); }
  protocol::ConnectionStatistics statistics() const;

 private:
  struct ControlRecord {
    protocol::MessageType type;
    std::string message;
  };
  void reader_main();
  void writer_main();
  bool read_handshake(protocol::RecordReader& reader);
  /// The challenge-response of a HELLO with credentials: true with the role and
  /// the device's proof, or false with the refusal in *refused.
  bool authenticate(protocol::RecordReader& reader, const v1::HelloAuth& auth, std::chrono::milliseconds timeout,
                    protocol::Role* role, std::string* device_proof, protocol::Result* refused);
  // mark_ready: the connection becomes ready (events reach it) in the same step
  // as the record enters the queue, under the lock events are queued with.
  bool enqueue_control(protocol::MessageType type, std::string message, bool mark_ready = false);
  void fail(protocol::ResultCode code, const std::string& message);
  void mark_closing_locked(const protocol::Result& reason);
  void read_failed(const Status& s);
  /// Marks one thread done (`mine`); the last one gives the slot back.
  void release_slot_if_done(std::atomic<bool>& mine);
  void drop_subscriptions();
  void activate_pending();
  void stream_state_event(std::uint32_t id, protocol::StreamKind stream, protocol::StreamStateKind state,
                          const std::string& reason);

  std::unique_ptr<protocol::ByteStream> stream_;
  const ServerOptions& options_;
  StreamHub& hub_;
  RequestHandler& handler_;
  const HandshakeInfo& handshake_;
  const std::uint64_t session_id_;
  std::atomic<std::uint64_t>& event_sequence_;  // the server's: one numbering per device
  ConnectionSlots& slots_;
  ConnectionSlots::Ticket ticket_;  // under mu_; released when both threads are done
  AuthThrottle& throttle_;
  const bool credentials_required_;
  std::atomic<int> role_{static_cast<int>(protocol::Role::kNone)};
  const std::string peer_;
  const std::chrono::steady_clock::time_point connected_at_ = std::chrono::steady_clock::now();

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<ControlRecord> control_;
  std::size_t control_bytes_ = 0;  // of the records in control_
  std::vector<std::shared_ptr<Subscription>> subs_;
  std::vector<std::shared_ptr<Subscription>> pending_;  // subscribed, not yet in the hub
  std::uint32_t next_sub_id_ = 1;
  bool frames_waiting_ = false;
  bool closing_ = false;
  bool draining_ = false;  // the device ends it: the reader discards what the peer still sends (writer_main's end)
  std::string client_name_;
  std::string sdk_version_;  // HELLO.sdk_version, cut to kMaxSdkVersionBytes; under mu_
  std::atomic<bool> ready_{false};
  std::atomic<bool> reader_done_{false}, writer_done_{false};
  std::thread reader_, writer_;
};

}  // namespace depthcue::device
