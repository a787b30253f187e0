// Test support: an in-process depthcued (Service) on a free loopback port with a
// small test-pattern source, a temporary folder, and a raw protocol client that
// speaks the framing directly (to send what a well-behaved SDK never would).
#pragma once

#include <arpa/inet.h>
#include <dirent.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <atomic>
#include <functional>
#include <mutex>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "depthcue/device/service.h"
#include "depthcue/capture/test_pattern_source.h"
#include "depthcue/protocol/adapter.h"
#include "depthcue/protocol/framing.h"
#include "depthcue/protocol/tcp.h"
#include "depthcue/protocol/version.h"

namespace depthcue::testing {

using std::chrono::milliseconds;

/// A temporary folder, removed (recursively, one level deep) at the end.
class TempDir {
 public:
  TempDir() {
    char t[] = "/tmp/depthcue-test.XXXXXX";
    path_ = ::mkdtemp(t);
  }
  ~TempDir() { remove_tree(path_); }
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }
  static void remove_tree(const std::string& p) {
    if (DIR* d = ::opendir(p.c_str())) {
      while (dirent* e = ::readdir(d)) {
        const std::string n = e->d_name;
        if (n == "." || n == "..") continue;
        const std::string c = p + "/" + n;
        struct stat st {};
        if (::lstat(c.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) remove_tree(c);
        else ::unlink(c.c_str());
      }
      ::closedir(d);
    }
    ::rmdir(p.c_str());
  }

 private:
  std::string path_;
};

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << text;
}
inline std::string read_text(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
inline bool exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

/// Polls `pred` every 10 ms for at most `limit`. A liveness bound, not a timing claim.
inline bool eventually(const std::function<bool()>& pred, milliseconds limit = milliseconds(10000)) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(milliseconds(10));
  }
  return pred();
}

struct ServiceConfig {
  int width = 160;
  int height = 120;
  double fps = 20;
  bool still = true;         // identical frames: a changed image can only come from the configuration
  std::string config_dir;    // empty: no persistence
  int levels = 2;            // fewer levels: faster frames on a busy 2-core machine
  int idle_timeout_ms = 10000;  // the product's default; tests about timeouts set shorter ones
  int heartbeat_ms = 300;
  std::uint16_t port = 0;
  std::string calibration_file;  // ServiceOptions::calibration_file (depthcued --calibration)
  std::unique_ptr<capture::FrameSource> source;  // default: the test pattern above
  // Return once the frames are enhanced (the processor is made off the frame path and
  // the first frames are plain pictures); not past a camera that is not connected.
  bool wait_enhanced = true;
  // Changes the options last, before the service is made (limits of the hardening tests).
  std::function<void(device::ServiceOptions&)> adjust;
};

/// A running service. Stops in its destructor.
class TestService {
 public:
  static std::unique_ptr<TestService> start(ServiceConfig c = {}) {
    auto t = std::unique_ptr<TestService>(new TestService());
    device::ServiceOptions o;
    o.listen = "tcp://127.0.0.1:" + std::to_string(c.port);
    o.config_dir = c.config_dir;
    o.calibration_file = c.calibration_file;
    o.backend = Backend::kCpu;
    o.discovery_port = 0;
    o.server.idle_timeout = milliseconds(c.idle_timeout_ms);
    o.server.send_stall_timeout = milliseconds(c.idle_timeout_ms);
    o.server.heartbeat_interval = milliseconds(c.heartbeat_ms);
    o.frame_loop.lost_after = milliseconds(1000);
    o.frame_loop.max_backoff = milliseconds(200);
    if (c.adjust) c.adjust(o);
    if (!c.source) {
      capture::TestPatternConfig tp;
      tp.width = c.width;
      tp.height = c.height;
      tp.fps = c.fps;
      tp.still = c.still;
      c.source = std::make_unique<capture::TestPatternSource>(tp);
    }
    Status s;
    t->svc = device::Service::create(o, std::move(c.source), &s);
    EXPECT_TRUE(s.is_ok()) << s.to_string();
    if (!t->svc) return nullptr;
    if (c.levels > 0 && t->svc->config().current()->config.params.levels != c.levels) {
      std::string field;
      std::vector<std::string> changed;
      std::shared_ptr<const device::ConfigSnapshot> after;
      const int levels = c.levels;
      s = t->svc->config().update(
          [levels](const protocol::DeviceConfig& cur, protocol::DeviceConfig* next, std::string*) {
            *next = cur;
            next->params.levels = levels;
            return Status::ok();
          },
          nullptr, "test", &after, &changed, &field);
      EXPECT_TRUE(s.is_ok()) << s.to_string();
    }
    s = t->svc->start();
    EXPECT_TRUE(s.is_ok()) << s.to_string();
    if (c.wait_enhanced) {
      const auto t0 = std::chrono::steady_clock::now();
      while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(30)) {
        const protocol::Statistics st = t->svc->statistics();
        if (st.enhanced_ready) break;
        if (!st.camera_connected && std::chrono::steady_clock::now() - t0 > std::chrono::seconds(2)) break;
        std::this_thread::sleep_for(milliseconds(10));
      }
    }
    t->uri = t->svc->endpoint().uri();
    t->port = t->svc->endpoint().port;
    return t;
  }
  ~TestService() {
    if (svc) svc->stop();
  }
  std::unique_ptr<device::Service> svc;
  std::string uri;
  std::uint16_t port = 0;

 private:
  TestService() = default;
};

/// A client that speaks the framing by hand.
class RawClient {
 public:
  struct Record {
    protocol::RecordHeader header;
    std::string message;
    std::vector<std::uint8_t> payload;
  };

  static std::unique_ptr<RawClient> connect(std::uint16_t port, int receive_buffer = 0) {
    Status s;
    auto stream = protocol::TcpStream::connect({"127.0.0.1", port}, milliseconds(2000), &s);
    EXPECT_TRUE(s.is_ok()) << s.to_string();
    if (!stream) return nullptr;
    if (receive_buffer > 0) stream->set_receive_buffer(receive_buffer);
    return std::unique_ptr<RawClient>(new RawClient(std::move(stream)));
  }

  /// Connects from the loopback address `source_ip` (127.0.0.2, ...): another peer
  /// address on the same machine.
  static std::unique_ptr<RawClient> connect_from(const std::string& source_ip, std::uint16_t port) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in src{};
    src.sin_family = AF_INET;
    ::inet_pton(AF_INET, source_ip.c_str(), &src.sin_addr);
    sockaddr_in dst{};
    dst.sin_family = AF_INET;
    dst.sin_port = htons(port);
    ::inet_pton(AF_INET, "127.0.0.1", &dst.sin_addr);
    if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&src), sizeof src) != 0 ||
        ::connect(fd, reinterpret_cast<sockaddr*>(&dst), sizeof dst) != 0) {
      ADD_FAILURE() << "cannot connect from " << source_ip << ": " << std::strerror(errno);
      if (fd >= 0) ::close(fd);
      return nullptr;
    }
    return std::unique_ptr<RawClient>(
        new RawClient(std::make_unique<protocol::TcpStream>(fd, "127.0.0.1:" + std::to_string(port))));
  }

  ~RawClient() {
    stop_heartbeats_ = true;
    if (heartbeats_.joinable()) heartbeats_.join();
  }

  protocol::TcpStream& stream() { return *stream_; }

  /// Sends a HEARTBEAT every `interval` from a thread of its own, as a real client does.
  void start_heartbeats(milliseconds interval) {
    heartbeats_ = std::thread([this, interval] {
      v1::Heartbeat hb;
      const std::string msg = hb.SerializeAsString();
      while (!stop_heartbeats_) {
        std::this_thread::sleep_for(interval);
        if (!send(protocol::MessageType::kHeartbeat, msg).is_ok()) return;
      }
    });
  }

  Status send(protocol::MessageType t, const std::string& msg) {
    std::lock_guard<std::mutex> lock(send_mu_);
    return writer_.write(t, msg, nullptr, 0, milliseconds(2000));
  }
  Status send_bytes(const std::vector<std::uint8_t>& bytes) {
    std::lock_guard<std::mutex> lock(send_mu_);
    protocol::ConstBuffer b{bytes.data(), bytes.size()};
    return stream_->write_all(&b, 1, milliseconds(2000));
  }
  /// The next record (any type). *closed on an orderly end.
  Status read(Record* r, milliseconds timeout, bool* closed) {
    Status s = reader_.read_header(&r->header, timeout, closed);
    if (!s.is_ok() || *closed) return s;
    s = reader_.read_message(r->header, &r->message, timeout);
    if (!s.is_ok()) return s;
    r->payload.resize(r->header.payload_bytes);
    return reader_.read_payload(r->header, r->payload.data(), timeout);
  }

  /// HELLO, then the HELLO_REPLY.
  Status hello(v1::HelloReply* reply, std::uint32_t major = protocol::kProtocolMajor,
               std::uint32_t minor = protocol::kProtocolMinor) {
    v1::Hello h;
    h.set_protocol_major(major);
    h.set_protocol_minor(minor);
    h.set_client_name("raw test client");
    Status s = send(protocol::MessageType::kHello, h.SerializeAsString());
    if (!s.is_ok()) return s;
    Record r;
    bool closed = false;
    s = read(&r, milliseconds(5000), &closed);
    if (!s.is_ok()) return s;
    if (closed) return {StatusCode::kIoError, "closed instead of HELLO_REPLY"};
    if (r.header.type != protocol::MessageType::kHelloReply)
      return {StatusCode::kBadFormat, std::string("got ") + protocol::to_string(r.header.type)};
    reply->ParseFromString(r.message);
    return Status::ok();
  }

  /// Sends a request and returns its response, collecting the other records it
  /// passes (events, frames, heartbeats) into *others.
  Status request(v1::Request req, v1::Response* resp, std::vector<Record>* others = nullptr) {
    req.set_request_id(++next_id_);
    Status s = send(protocol::MessageType::kRequest, req.SerializeAsString());
    if (!s.is_ok()) return s;
    for (int i = 0; i < 100000; ++i) {
      Record r;
      bool closed = false;
      s = read(&r, milliseconds(10000), &closed);
      if (!s.is_ok()) return s;
      if (closed) return {StatusCode::kIoError, "closed before the response"};
      if (r.header.type == protocol::MessageType::kResponse) {
        resp->ParseFromString(r.message);
        if (resp->request_id() == next_id_) return Status::ok();
      }
      if (others) others->push_back(std::move(r));
    }
    return {StatusCode::kTimeout, "no response"};
  }

  /// Reads until a GOODBYE (its reason) or the end; other records are skipped.
  /// *ended: the device then closed the connection.
  Status wait_goodbye(protocol::Result* reason, bool* ended) {
    *ended = false;
    bool got = false;
    for (int i = 0; i < 100000; ++i) {
      Record r;
      bool closed = false;
      Status s = read(&r, milliseconds(10000), &closed);
      if (closed || (!s.is_ok() && s.code() == StatusCode::kIoError)) {
        *ended = true;
        return got ? Status::ok() : Status(StatusCode::kNotFound, "closed without a GOODBYE");
      }
      if (!s.is_ok()) return s;
      if (r.header.type == protocol::MessageType::kGoodbye) {
        v1::Goodbye g;
        g.ParseFromString(r.message);
        *reason = protocol::from_proto(g.reason());
        got = true;
      }
    }
    return {StatusCode::kTimeout, "neither GOODBYE nor close"};
  }

 private:
  explicit RawClient(std::unique_ptr<protocol::TcpStream> s)
      : stream_(std::move(s)), reader_(*stream_, protocol::FramingLimits{}), writer_(*stream_, protocol::FramingLimits{}) {}
  std::unique_ptr<protocol::TcpStream> stream_;
  protocol::RecordReader reader_;
  protocol::RecordWriter writer_;
  std::mutex send_mu_;
  std::atomic<bool> stop_heartbeats_{false};
  std::thread heartbeats_;
  std::uint64_t next_id_ = 0;
};

inline v1::Request subscribe_request(protocol::StreamKind stream, protocol::Codec codec, int depth = 0) {
  v1::Request r;
  r.mutable_subscribe()->set_stream(protocol::to_proto(stream));
  r.mutable_subscribe()->set_codec(protocol::to_proto(codec));
  r.mutable_subscribe()->set_queue_depth(static_cast<std::uint32_t>(depth));
  return r;
}

inline v1::Request set_request(const std::vector<std::string>& assignments, const std::uint64_t* if_gen = nullptr) {
  protocol::ConfigUpdate u;
  for (const auto& a : assignments) {
    // Also unknown paths must reach the device: bypass parse_assignment for them.
    if (!protocol::parse_assignment(a, &u).is_ok()) u.paths.push_back(a.substr(0, a.find('=')));
  }
  if (if_gen) u.if_generation = *if_gen;
  v1::Request r;
  protocol::to_proto(u, r.mutable_set_config());
  return r;
}

/// Reads records until a complete frame has arrived (FRAME + FRAME_DATA); returns its header.
inline Status read_frame(RawClient& c, v1::FrameHeader* header, std::vector<std::uint8_t>* payload,
                         milliseconds timeout = milliseconds(10000)) {
  payload->clear();
  bool in_frame = false;
  for (int i = 0; i < 100000; ++i) {
    RawClient::Record r;
    bool closed = false;
    Status s = c.read(&r, timeout, &closed);
    if (!s.is_ok()) return s;
    if (closed) return {StatusCode::kIoError, "closed"};
    if (r.header.type == protocol::MessageType::kFrame) {
      header->ParseFromString(r.message);
      *payload = std::move(r.payload);
      in_frame = true;
    } else if (r.header.type == protocol::MessageType::kFrameData && in_frame) {
      payload->insert(payload->end(), r.payload.begin(), r.payload.end());
    } else {
      continue;
    }
    if (in_frame && payload->size() == header->payload_bytes()) return Status::ok();
  }
  return {StatusCode::kTimeout, "no frame"};
}

}  // namespace depthcue::testing
