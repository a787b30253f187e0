// depthcue: TCP transport (a ByteStream over a connected socket) and the
// "tcp://HOST:PORT" address form.
//
// Sockets are made for low latency: TCP_NODELAY, and TCP_NOTSENT_LOWAT so that
// only a small amount of unsent data sits in the kernel; the sender keeps the rest
// in its own queues, where control records can overtake frame data.
//
// Thread-safety: TcpStream as ByteStream (one reader and one writer thread,
// shutdown() from any thread). TcpListener: accept() from one thread, shutdown()
// from any.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "depthcue/protocol/byte_stream.h"
#include "depthcue/status.h"

namespace depthcue::protocol {

constexpr std::uint16_t kDefaultTcpPort = 7530;
constexpr std::uint16_t kDefaultDiscoveryPort = 7531;

struct TcpEndpoint {
  std::string host;        ///< a name or a numeric IPv4/IPv6 address
  std::uint16_t port = 0;
  std::string uri() const;  ///< "tcp://host:port" (IPv6 in brackets)
};

/// Parses "tcp://HOST:PORT" ("tcp://[::1]:7530" for IPv6). The port must be
/// in [1, 65535], or 0 when `allow_port_zero` (listen on any free port).
/// Errors name the text and what is wrong with it.
Status parse_tcp_uri(const std::string& uri, TcpEndpoint* out, bool allow_port_zero = false);

class TcpStream final : public ByteStream {
 public:
  /// Connects within `timeout`; on failure returns null and sets *status
  /// (kUnavailable "connection refused by 127.0.0.1:7530", kTimeout, kNotFound for
  /// an unknown host).
  static std::unique_ptr<TcpStream> connect(const TcpEndpoint& to, std::chrono::milliseconds timeout,
                                            Status* status);
  /// Takes ownership of a connected socket.
  TcpStream(int fd, std::string peer);
  ~TcpStream() override;
  TcpStream(const TcpStream&) = delete;
  TcpStream& operator=(const TcpStream&) = delete;

  Status read_some(void* buf, std::size_t size, std::chrono::milliseconds timeout,
                   std::size_t* got) override;
  Status write_all(const ConstBuffer* buffers, int count, std::chrono::milliseconds timeout) override;
  bool wait_writable(std::chrono::milliseconds timeout) override;
  void shutdown() override;
  bool shutdown_write() override;
  bool peer_has_everything() override;
  bool reader_sees_write_errors() const override { return true; }
  std::string peer() const override { return peer_; }

  /// The kernel's receive buffer size (SO_RCVBUF), e.g. for a test client that
  /// wants to fill up quickly. Call before data flows.
  void set_receive_buffer(int bytes);
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
  std::string peer_;
  std::atomic<bool> shut_{false};
};

class TcpListener {
 public:
  /// Binds and listens; port 0 picks a free port (see local_endpoint()).
  static std::unique_ptr<TcpListener> listen(const TcpEndpoint& at, Status* status);
  ~TcpListener();
  /// Waits at most `timeout`: a connection, or null with *status kTimeout
  /// (nothing came) or kIoError/kAborted (shut down).
  std::unique_ptr<TcpStream> accept(std::chrono::milliseconds timeout, Status* status);
  /// The address actually bound (the real port when 0 was asked for).
  TcpEndpoint local_endpoint() const { return local_; }
  void shutdown();

 private:
  TcpListener(int fd, TcpEndpoint local) : fd_(fd), local_(std::move(local)) {}
  int fd_ = -1;
  int wake_[2] = {-1, -1};
  TcpEndpoint local_;
  std::atomic<bool> shut_{false};
};

/// "127.0.0.1:7530" / "[::1]:7530" for a sockaddr (used for peers in logs).
std::string format_address(const void* sockaddr, unsigned len);

}  // namespace depthcue::protocol
