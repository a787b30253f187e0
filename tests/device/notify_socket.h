// Test support: the service manager's end of the notify protocol (sd_notify(3)):
// an AF_UNIX datagram socket bound to a path, as systemd's NOTIFY_SOCKET is,
// that records every datagram with its arrival time and the sender's pid (the
// kernel's SCM_CREDENTIALS, as systemd checks them for NotifyAccess=main).
#pragma once

#include <sys/socket.h>
#include <sys/un.h>
#include <poll.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace depthcue::testing {

class NotifySocket {
 public:
  struct Message {
    std::chrono::steady_clock::time_point at;
    pid_t pid = 0;     ///< the sender, from its credentials (0: none came)
    std::string text;  ///< "READY=1\nSTATUS=..." as sent
    bool has(const std::string& assignment) const {
      return ("\n" + text + "\n").find("\n" + assignment + "\n") != std::string::npos;
    }
    /// The value of KEY=... in this message, or "" without it.
    std::string value(const std::string& key) const {
      const std::string t = "\n" + text;
      const auto a = t.find("\n" + key + "=");
      if (a == std::string::npos) return "";
      const auto b = a + key.size() + 2;
      return t.substr(b, t.find('\n', b) - b);
    }
  };

  explicit NotifySocket(const std::string& path) : path_(path) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
    ::unlink(path.c_str());
    const int on = 1;
    ok_ = fd_ >= 0 && path.size() < sizeof a.sun_path &&
          ::setsockopt(fd_, SOL_SOCKET, SO_PASSCRED, &on, sizeof on) == 0 &&
          ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    if (ok_) reader_ = std::thread([this] { read_main(); });
  }
  ~NotifySocket() {
    stop_.store(true);
    if (reader_.joinable()) reader_.join();
    if (fd_ >= 0) ::close(fd_);
    ::unlink(path_.c_str());
  }
  bool ok() const { return ok_; }
  const std::string& path() const { return path_; }
  std::vector<Message> messages() const {
    std::lock_guard<std::mutex> lock(mu_);
    return messages_;
  }

 private:
  void read_main() {
    while (!stop_.load()) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      char buf[4096];
      alignas(cmsghdr) char control[CMSG_SPACE(sizeof(ucred))];
      iovec iov{buf, sizeof buf};
      msghdr m{};
      m.msg_iov = &iov;
      m.msg_iovlen = 1;
      m.msg_control = control;
      m.msg_controllen = sizeof control;
      const ssize_t n = ::recvmsg(fd_, &m, MSG_DONTWAIT);
      if (n < 0) continue;
      Message msg;
      msg.at = std::chrono::steady_clock::now();
      msg.text.assign(buf, static_cast<std::size_t>(n));
      while (!msg.text.empty() && msg.text.back() == '\n') msg.text.pop_back();
      for (cmsghdr* c = CMSG_FIRSTHDR(&m); c; c = CMSG_NXTHDR(&m, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_CREDENTIALS) {
          ucred cred{};
          std::memcpy(&cred, CMSG_DATA(c), sizeof cred);
          msg.pid = cred.pid;
        }
      }
      std::lock_guard<std::mutex> lock(mu_);
      messages_.push_back(std::move(msg));
    }
  }

  std::string path_;
  int fd_ = -1;
  bool ok_ = false;
  std::atomic<bool> stop_{false};
  mutable std::mutex mu_;
  std::vector<Message> messages_;
  std::thread reader_;
};

}  // namespace depthcue::testing
