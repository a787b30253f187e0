#include "depthcue/protocol/tcp.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <linux/sockios.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <vector>

namespace depthcue::protocol {
namespace {

using Clock = std::chrono::steady_clock;

std::string errno_text(int e) { return std::strerror(e); }

int remaining_ms(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return left < 0 ? 0 : static_cast<int>(left);
}

void set_nonblocking(int fd) {
  const int fl = ::fcntl(fd, F_GETFL, 0);
  ::fcntl(fd, F_SETFL, fl | O_NONBLOCK);
}

// Low-latency options for a connected stream socket.
void tune_stream_socket(int fd) {
  int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  ::setsockopt(fd, SOL_SOCKET, SO_KEEPALIVE, &one, sizeof one);
#ifdef TCP_NOTSENT_LOWAT
  // Unsent bytes kept in the kernel: beyond this the socket is not writable, so
  // frame data waits in our queues, where control records overtake it.
  int lowat = 128 * 1024;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NOTSENT_LOWAT, &lowat, sizeof lowat);
#endif
}

}  // namespace

std::string format_address(const void* sa, unsigned len) {
  char host[NI_MAXHOST] = "?";
  char serv[NI_MAXSERV] = "?";
  if (::getnameinfo(static_cast<const sockaddr*>(sa), len, host, sizeof host, serv, sizeof serv,
                    NI_NUMERICHOST | NI_NUMERICSERV) != 0)
    return "?";
  const bool v6 = static_cast<const sockaddr*>(sa)->sa_family == AF_INET6;
  return v6 ? "[" + std::string(host) + "]:" + serv : std::string(host) + ":" + serv;
}

std::string TcpEndpoint::uri() const {
  const bool v6 = host.find(':') != std::string::npos;
  return "tcp://" + (v6 ? "[" + host + "]" : host) + ":" + std::to_string(port);
}

Status parse_tcp_uri(const std::string& uri, TcpEndpoint* out, bool allow_port_zero) {
  const std::string scheme = "tcp://";
  if (uri.compare(0, scheme.size(), scheme) != 0)
    return {StatusCode::kInvalidArgument,
            "address '" + uri + "' does not start with tcp:// (expected tcp://HOST:PORT)"};
  std::string rest = uri.substr(scheme.size());
  std::string host, port;
  if (!rest.empty() && rest[0] == '[') {
    const auto close = rest.find(']');
    if (close == std::string::npos || close + 1 >= rest.size() || rest[close + 1] != ':')
      return {StatusCode::kInvalidArgument, "address '" + uri + "': expected tcp://[IPV6]:PORT"};
    host = rest.substr(1, close - 1);
    port = rest.substr(close + 2);
  } else {
    const auto colon = rest.rfind(':');
    if (colon == std::string::npos)
      return {StatusCode::kInvalidArgument, "address '" + uri + "' has no port (expected tcp://HOST:PORT)"};
    host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
  }
  if (host.empty()) return {StatusCode::kInvalidArgument, "address '" + uri + "' has no host"};
  if (port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos)
    return {StatusCode::kInvalidArgument, "address '" + uri + "': port '" + port + "' is not a number"};
  const long p = std::stol(port);
  if (p > 65535 || (p == 0 && !allow_port_zero))
    return {StatusCode::kInvalidArgument,
            "address '" + uri + "': port " + port + " is out of range [" + (allow_port_zero ? "0" : "1") +
                ", 65535]"};
  out->host = host;
  out->port = static_cast<std::uint16_t>(p);
  return Status::ok();
}

// ---------------------------------------------------------------------------
TcpStream::TcpStream(int fd, std::string peer) : fd_(fd), peer_(std::move(peer)) {
  set_nonblocking(fd_);
  tune_stream_socket(fd_);
}

TcpStream::~TcpStream() {
  if (fd_ >= 0) ::close(fd_);
}

std::unique_ptr<TcpStream> TcpStream::connect(const TcpEndpoint& to, std::chrono::milliseconds timeout,
                                              Status* status) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const std::string port = std::to_string(to.port);
  const int rc = ::getaddrinfo(to.host.c_str(), port.c_str(), &hints, &res);
  if (rc != 0) {
    *status = {StatusCode::kNotFound, "cannot resolve host '" + to.host + "': " + gai_strerror(rc)};
    return nullptr;
  }
  const auto deadline = Clock::now() + timeout;
  Status last{StatusCode::kUnavailable, "no address for " + to.uri()};
  for (addrinfo* ai = res; ai; ai = ai->ai_next) {
    const int fd = ::socket(ai->ai_family, ai->ai_socktype | SOCK_CLOEXEC, ai->ai_protocol);
    if (fd < 0) {
      last = {StatusCode::kIoError, "socket(): " + errno_text(errno)};
      continue;
    }
    set_nonblocking(fd);
    int r = ::connect(fd, ai->ai_addr, ai->ai_addrlen);
    if (r != 0 && errno == EINPROGRESS) {
      pollfd pfd{fd, POLLOUT, 0};
      r = ::poll(&pfd, 1, remaining_ms(deadline));
      if (r == 0) {
        ::close(fd);
        last = {StatusCode::kTimeout, "connecting to " + to.uri() + " timed out after " +
                                          std::to_string(timeout.count()) + " ms"};
        continue;
      }
      int err = 0;
      socklen_t len = sizeof err;
      ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
      if (err != 0) {
        errno = err;
        r = -1;
      } else {
        r = 0;
      }
    }
    if (r != 0) {
      const int e = errno;
      ::close(fd);
      last = {e == ECONNREFUSED ? StatusCode::kUnavailable : StatusCode::kIoError,
              "cannot connect to " + to.uri() + ": " + errno_text(e)};
      continue;
    }
    std::string peer = format_address(ai->ai_addr, ai->ai_addrlen);  // ai lives in res
    ::freeaddrinfo(res);
    *status = Status::ok();
    return std::make_unique<TcpStream>(fd, std::move(peer));
  }
  ::freeaddrinfo(res);
  *status = last;
  return nullptr;
}

Status TcpStream::read_some(void* buf, std::size_t size, std::chrono::milliseconds timeout,
                            std::size_t* got) {
  *got = 0;
  const auto deadline = Clock::now() + timeout;
  for (;;) {
    if (shut_.load()) return {StatusCode::kIoError, "connection to " + peer_ + " was shut down"};
    const ssize_t n = ::recv(fd_, buf, size, MSG_DONTWAIT);
    if (n > 0) {
      *got = static_cast<std::size_t>(n);
      return Status::ok();
    }
    if (n == 0) return shut_.load() ? Status{StatusCode::kIoError, "connection to " + peer_ + " was shut down"}
                                    : Status::ok();
    if (errno == EINTR) continue;
    if (errno != EAGAIN && errno != EWOULDBLOCK)
      return {StatusCode::kIoError, "reading from " + peer_ + ": " + errno_text(errno)};
    const int left = remaining_ms(deadline);
    if (left == 0) return {StatusCode::kTimeout, "nothing from " + peer_ + " for " +
                                                    std::to_string(timeout.count()) + " ms"};
    pollfd pfd{fd_, POLLIN, 0};
    const int r = ::poll(&pfd, 1, left);
    if (r < 0 && errno != EINTR) return {StatusCode::kIoError, "poll: " + errno_text(errno)};
  }
}

Status TcpStream::write_all(const ConstBuffer* buffers, int count, std::chrono::milliseconds timeout) {
  std::vector<iovec> iov;
  iov.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i)
    if (buffers[i].size > 0) iov.push_back({const_cast<void*>(buffers[i].data), buffers[i].size});
  std::size_t first = 0;
  auto deadline = Clock::now() + timeout;
  while (first < iov.size()) {
    if (shut_.load()) return {StatusCode::kIoError, "connection to " + peer_ + " was shut down"};
    msghdr msg{};
    msg.msg_iov = iov.data() + first;
    msg.msg_iovlen = std::min<std::size_t>(iov.size() - first, 64);
    const ssize_t n = ::sendmsg(fd_, &msg, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      std::size_t left = static_cast<std::size_t>(n);
      while (left > 0 && first < iov.size()) {
        if (left >= iov[first].iov_len) {
          left -= iov[first].iov_len;
          ++first;
        } else {
          iov[first].iov_base = static_cast<char*>(iov[first].iov_base) + left;
          iov[first].iov_len -= left;
          left = 0;
        }
      }
      deadline = Clock::now() + timeout;  // progress: the timeout restarts
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK)
      return {StatusCode::kIoError, "writing to " + peer_ + ": " + errno_text(errno)};
    const int left = remaining_ms(deadline);
    if (left == 0)
      return {StatusCode::kTimeout, peer_ + " accepted no data for " + std::to_string(timeout.count()) + " ms"};
    pollfd pfd{fd_, POLLOUT, 0};
    const int r = ::poll(&pfd, 1, left);
    if (r < 0 && errno != EINTR) return {StatusCode::kIoError, "poll: " + errno_text(errno)};
  }
  return Status::ok();
}

bool TcpStream::wait_writable(std::chrono::milliseconds timeout) {
  if (shut_.load()) return true;  // the next write reports it
  pollfd pfd{fd_, POLLOUT, 0};
  const int r = ::poll(&pfd, 1, static_cast<int>(timeout.count()));
  return r > 0;
}

void TcpStream::shutdown() {
  shut_.store(true);
  ::shutdown(fd_, SHUT_RDWR);
}

bool TcpStream::shutdown_write() { return ::shutdown(fd_, SHUT_WR) == 0; }

bool TcpStream::peer_has_everything() {
  // SIOCOUTQ: the bytes written and not yet acknowledged, the FIN of a half close
  // included (Linux counts it in the send sequence).
  int unacknowledged = 0;
  return ::ioctl(fd_, SIOCOUTQ, &unacknowledged) == 0 && unacknowledged == 0;
}

void TcpStream::set_receive_buffer(int bytes) {
  ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &bytes, sizeof bytes);
}

// ---------------------------------------------------------------------------
std::unique_ptr<TcpListener> TcpListener::listen(const TcpEndpoint& at, Status* status) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE;
  addrinfo* res = nullptr;
  const std::string port = std::to_string(at.port);
  const int rc = ::getaddrinfo(at.host.c_str(), port.c_str(), &hints, &res);
  if (rc != 0) {
    *status = {StatusCode::kNotFound, "cannot resolve listen host '" + at.host + "': " + gai_strerror(rc)};
    return nullptr;
  }
  Status last{StatusCode::kUnavailable, "no address for " + at.uri()};
  for (addrinfo* ai = res; ai; ai = ai->ai_next) {
    const int fd = ::socket(ai->ai_family, ai->ai_socktype | SOCK_CLOEXEC, ai->ai_protocol);
    if (fd < 0) continue;
    int one = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (::bind(fd, ai->ai_addr, ai->ai_addrlen) != 0 || ::listen(fd, 64) != 0) {
      last = {StatusCode::kUnavailable, "cannot listen on " + at.uri() + ": " + errno_text(errno)};
      ::close(fd);
      continue;
    }
    sockaddr_storage ss{};
    socklen_t len = sizeof ss;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&ss), &len);
    TcpEndpoint local = at;
    local.port = ntohs(ss.ss_family == AF_INET6 ? reinterpret_cast<sockaddr_in6*>(&ss)->sin6_port
                                                : reinterpret_cast<sockaddr_in*>(&ss)->sin_port);
    ::freeaddrinfo(res);
    set_nonblocking(fd);
    std::unique_ptr<TcpListener> l(new TcpListener(fd, local));
    if (::pipe2(l->wake_, O_CLOEXEC | O_NONBLOCK) != 0) {
      *status = {StatusCode::kIoError, "pipe: " + errno_text(errno)};
      return nullptr;
    }
    *status = Status::ok();
    return l;
  }
  ::freeaddrinfo(res);
  *status = last;
  return nullptr;
}

TcpListener::~TcpListener() {
  if (fd_ >= 0) ::close(fd_);
  for (int f : wake_)
    if (f >= 0) ::close(f);
}

std::unique_ptr<TcpStream> TcpListener::accept(std::chrono::milliseconds timeout, Status* status) {
  const auto deadline = Clock::now() + timeout;
  for (;;) {
    if (shut_.load()) {
      *status = {StatusCode::kAborted, "listener shut down"};
      return nullptr;
    }
    sockaddr_storage ss{};
    socklen_t len = sizeof ss;
    const int fd = ::accept4(fd_, reinterpret_cast<sockaddr*>(&ss), &len, SOCK_CLOEXEC);
    if (fd >= 0) {
      *status = Status::ok();
      return std::make_unique<TcpStream>(fd, format_address(&ss, len));
    }
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR && errno != ECONNABORTED) {
      *status = {StatusCode::kIoError, "accept: " + errno_text(errno)};
      return nullptr;
    }
    const int left = remaining_ms(deadline);
    if (left == 0) {
      *status = {StatusCode::kTimeout, "no connection"};
      return nullptr;
    }
    pollfd pfd[2] = {{fd_, POLLIN, 0}, {wake_[0], POLLIN, 0}};
    ::poll(pfd, 2, left);
  }
}

void TcpListener::shutdown() {
  shut_.store(true);
  const char c = 1;
  [[maybe_unused]] ssize_t n = ::write(wake_[1], &c, 1);
}

}  // namespace depthcue::protocol
