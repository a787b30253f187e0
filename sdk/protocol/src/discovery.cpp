#include "depthcue/protocol/discovery.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <algorithm>
#include <cstring>
#include <map>
#include <random>

#include "depthcue/protocol/adapter.h"
#include "depthcue/protocol/framing.h"
#include "depthcue/protocol/tcp.h"
#include "depthcue/protocol/utf8.h"
#include "depthcue/protocol/version.h"

namespace depthcue::protocol {
namespace {

bool is_wildcard(const std::string& host) {
  return host.empty() || host == "0.0.0.0" || host == "::" || host == "*";
}

// Resolves an IPv4 UDP address (discovery is IPv4: broadcast has no IPv6 twin).
Status resolve_udp4(const std::string& host, std::uint16_t port, sockaddr_in* out) {
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  const int rc = ::getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res);
  if (rc != 0 || !res)
    return {StatusCode::kNotFound, "cannot resolve discovery address '" + host + "': " + gai_strerror(rc)};
  std::memcpy(out, res->ai_addr, sizeof *out);
  ::freeaddrinfo(res);
  return Status::ok();
}

// A token bucket: `burst` tokens, refilled at `per_s`.
struct Bucket {
  double tokens = 0;
  std::chrono::steady_clock::time_point at{};
  bool take(double per_s, double burst, std::chrono::steady_clock::time_point now) {
    if (at == std::chrono::steady_clock::time_point{}) tokens = burst;
    else tokens = std::min(burst, tokens + per_s * std::chrono::duration<double>(now - at).count());
    at = now;
    if (tokens < 1) return false;
    tokens -= 1;
    return true;
  }
};

}  // namespace

std::unique_ptr<DiscoveryResponder> DiscoveryResponder::start(const std::string& bind_host,
                                                              std::uint16_t port,
                                                              const DeviceIdentity& identity,
                                                              const std::string& control_host,
                                                              std::uint16_t tcp_port, Status* status,
                                                              DiscoveryLimits limits) {
  sockaddr_in addr{};
  Status s = resolve_udp4(is_wildcard(bind_host) ? "0.0.0.0" : bind_host, port, &addr);
  if (!s.is_ok()) {
    *status = s;
    return nullptr;
  }
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    *status = {StatusCode::kIoError, std::string("discovery socket: ") + std::strerror(errno)};
    return nullptr;
  }
  int one = 1;
  // Several devices on one host may share the port: each hears broadcasts.
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    *status = {StatusCode::kUnavailable, "cannot bind discovery port " + bind_host + ":" +
                                             std::to_string(port) + ": " + std::strerror(errno)};
    ::close(fd);
    return nullptr;
  }
  sockaddr_in bound{};
  socklen_t len = sizeof bound;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&bound), &len);
  std::unique_ptr<DiscoveryResponder> r(new DiscoveryResponder());
  r->fd_ = fd;
  r->port_ = ntohs(bound.sin_port);
  r->identity_ = identity;
  r->control_host_ = control_host;
  r->tcp_port_ = tcp_port;
  r->limits_ = limits;
  r->thread_ = std::thread([p = r.get()] { p->run(); });
  *status = Status::ok();
  return r;
}

DiscoveryResponder::~DiscoveryResponder() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  if (fd_ >= 0) ::close(fd_);
}

void DiscoveryResponder::run() {
  FramingLimits limits;
  limits.max_message_bytes = 4096;
  limits.max_chunk_bytes = 0;
  std::uint8_t buf[4096 + kRecordHeaderBytes];
  // What every reply says but its nonce: no serial number, no firmware version.
  v1::DiscoveryReply reply;
  {
    DeviceIdentity told;
    told.model = identity_.model;
    told.name = identity_.name;
    to_proto(told, reply.mutable_identity());
  }
  reply.set_control_uri(TcpEndpoint{control_host_, tcp_port_}.uri());
  reply.set_tcp_port(tcp_port_);
  reply.set_protocol_major(kProtocolMajor);
  reply.set_protocol_minor(kProtocolMinor);
  make_strings_valid_utf8(&reply);
  Bucket total;
  std::map<std::uint32_t, Bucket> per_sender;
  while (!stop_.load()) {
    pollfd pfd{fd_, POLLIN, 0};
    if (::poll(&pfd, 1, 100) <= 0) continue;
    sockaddr_in from{};
    socklen_t flen = sizeof from;
    const ssize_t n = ::recvfrom(fd_, buf, sizeof buf, 0, reinterpret_cast<sockaddr*>(&from), &flen);
    if (n <= 0) continue;
    RecordHeader h;
    std::string msg;
    if (!decode_record(buf, static_cast<std::size_t>(n), limits, &h, &msg).is_ok()) continue;
    if (h.type != MessageType::kDiscoveryProbe) continue;
    v1::DiscoveryProbe probe;
    if (!probe.ParseFromString(msg)) continue;
    if (static_cast<std::size_t>(n) < kMinProbeBytes || probe.protocol_major() != kProtocolMajor) {
      ignored_.fetch_add(1);
      continue;
    }
    const auto now = std::chrono::steady_clock::now();
    if (per_sender.size() >= limits_.max_senders && !per_sender.count(from.sin_addr.s_addr)) per_sender.clear();
    if (!per_sender[from.sin_addr.s_addr].take(limits_.per_sender_per_s, limits_.per_sender_burst, now) ||
        !total.take(limits_.total_per_s, limits_.total_burst, now)) {
      ignored_.fetch_add(1);
      continue;
    }
    reply.set_nonce(probe.nonce());
    const auto out = encode_record(MessageType::kDiscoveryReply, reply.SerializeAsString());
    if (out.size() > static_cast<std::size_t>(n)) {  // never more than was asked with
      ignored_.fetch_add(1);
      continue;
    }
    if (::sendto(fd_, out.data(), out.size(), 0, reinterpret_cast<sockaddr*>(&from), flen) > 0)
      answered_.fetch_add(1);
  }
}

Status discover(const std::vector<std::string>& targets_in, std::uint16_t default_port,
                std::chrono::milliseconds wait, std::vector<DiscoveredDevice>* out) {
  out->clear();
  std::vector<std::string> targets = targets_in;
  if (targets.empty()) targets.push_back("255.255.255.255");
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return {StatusCode::kIoError, std::string("discovery socket: ") + std::strerror(errno)};
  int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_BROADCAST, &one, sizeof one);
  const std::uint64_t nonce = std::random_device{}() * 0x100000001ull + 1;
  v1::DiscoveryProbe probe;
  probe.set_protocol_major(kProtocolMajor);
  probe.set_nonce(nonce);
  // Padded: a device answers no probe smaller than its reply could be.
  const std::size_t bare = kRecordHeaderBytes + probe.ByteSizeLong() + 3;  // tag and a 2-byte length
  probe.set_padding(std::string(kProbeBytes > bare ? kProbeBytes - bare : 0, '\0'));
  const auto rec = encode_record(MessageType::kDiscoveryProbe, probe.SerializeAsString());
  int sent = 0;
  Status last_error;
  for (const auto& t : targets) {
    std::string host = t;
    std::uint16_t port = default_port;
    const auto colon = t.rfind(':');
    if (colon != std::string::npos) {
      host = t.substr(0, colon);
      const std::string ps = t.substr(colon + 1);
      if (ps.empty() || ps.find_first_not_of("0123456789") != std::string::npos || std::stol(ps) > 65535 ||
          std::stol(ps) == 0) {
        ::close(fd);
        return {StatusCode::kInvalidArgument, "discovery target '" + t + "': bad port"};
      }
      port = static_cast<std::uint16_t>(std::stol(ps));
    }
    sockaddr_in addr{};
    Status s = resolve_udp4(host, port, &addr);
    if (!s.is_ok()) {
      ::close(fd);
      return s;
    }
    if (::sendto(fd, rec.data(), rec.size(), 0, reinterpret_cast<sockaddr*>(&addr), sizeof addr) > 0)
      ++sent;
    else
      last_error = {StatusCode::kIoError, "sending a probe to " + t + ": " + std::strerror(errno)};
  }
  if (sent == 0) {
    ::close(fd);
    return last_error;
  }
  FramingLimits limits;
  limits.max_message_bytes = 4096;
  limits.max_chunk_bytes = 0;
  std::uint8_t buf[4096 + kRecordHeaderBytes];
  const auto deadline = std::chrono::steady_clock::now() + wait;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    pollfd pfd{fd, POLLIN, 0};
    if (::poll(&pfd, 1, static_cast<int>(left.count())) <= 0) continue;
    sockaddr_in from{};
    socklen_t flen = sizeof from;
    const ssize_t n = ::recvfrom(fd, buf, sizeof buf, 0, reinterpret_cast<sockaddr*>(&from), &flen);
    if (n <= 0) continue;
    RecordHeader h;
    std::string msg;
    if (!decode_record(buf, static_cast<std::size_t>(n), limits, &h, &msg).is_ok()) continue;
    if (h.type != MessageType::kDiscoveryReply) continue;
    v1::DiscoveryReply reply;
    if (!reply.ParseFromString(msg) || reply.nonce() != nonce) continue;
    DiscoveredDevice d;
    from_proto(reply.identity(), &d.identity);
    char ip[INET_ADDRSTRLEN] = "";
    ::inet_ntop(AF_INET, &from.sin_addr, ip, sizeof ip);
    d.reply_from = std::string(ip) + ":" + std::to_string(ntohs(from.sin_port));
    TcpEndpoint ep;
    if (parse_tcp_uri(reply.control_uri(), &ep).is_ok() && is_wildcard(ep.host)) ep.host = ip;
    else if (!parse_tcp_uri(reply.control_uri(), &ep).is_ok()) ep = {ip, static_cast<std::uint16_t>(reply.tcp_port())};
    d.control_uri = ep.uri();
    d.protocol_major = reply.protocol_major();
    d.protocol_minor = reply.protocol_minor();
    bool dup = false;
    for (const auto& e : *out) dup = dup || e.control_uri == d.control_uri;
    if (!dup) out->push_back(std::move(d));
  }
  ::close(fd);
  return Status::ok();
}

}  // namespace depthcue::protocol
