#include "depthcue/device/authentication.h"

#include <arpa/inet.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstdio>

#include "depthcue/v1/control.pb.h"

namespace depthcue::device {

using SteadyClock = std::chrono::steady_clock;

const char* to_string(AccessPolicy p) {
  switch (p) {
    case AccessPolicy::kOpenOnLoopback: return "open on loopback";
    case AccessPolicy::kRequired: return "required";
    case AccessPolicy::kOpen: return "open";
  }
  return "?";
}

// ---------------------------------------------------------------------------
// CredentialStore

CredentialStore::CredentialStore(std::string path) : path_(std::move(path)) {}

Status CredentialStore::load() {
  std::lock_guard<std::mutex> lock(mu_);
  mtime_ns_ = ctime_ns_ = -1;  // read whatever the file's times say
  read_once_ = false;
  refresh_locked();
  return state_;
}

void CredentialStore::refresh_locked() {
  struct stat st {};
  if (::lstat(path_.c_str(), &st) != 0) {
    if (read_once_ && state_.code() == StatusCode::kNotFound) return;
    list_.clear();
    state_ = {StatusCode::kNotFound, path_ + " does not exist"};
    read_once_ = true;
    ino_ = size_ = 0;
    mtime_ns_ = ctime_ns_ = -1;
    return;
  }
  const std::int64_t mtime = static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
  const std::int64_t ctime = static_cast<std::int64_t>(st.st_ctim.tv_sec) * 1000000000 + st.st_ctim.tv_nsec;
  // ctime too: a chmod changes no content but may make the file unacceptable.
  if (read_once_ && st.st_ino == ino_ && static_cast<std::uint64_t>(st.st_size) == size_ && mtime == mtime_ns_ &&
      ctime == ctime_ns_)
    return;
  std::vector<protocol::Credential> list;
  state_ = protocol::read_credentials_file(path_, &list);
  list_ = state_.is_ok() ? std::move(list) : std::vector<protocol::Credential>{};
  read_once_ = true;
  ino_ = st.st_ino;
  size_ = static_cast<std::uint64_t>(st.st_size);
  mtime_ns_ = mtime;
  ctime_ns_ = ctime;
}

bool CredentialStore::find(const std::string& key_id, protocol::Credential* out, std::string* why) {
  std::lock_guard<std::mutex> lock(mu_);
  refresh_locked();
  if (!state_.is_ok()) {
    if (why) *why = "no credentials are provisioned: " + state_.message();
    return false;
  }
  for (const auto& c : list_) {
    if (c.key_id == key_id) {
      *out = c;
      return true;
    }
  }
  if (why) *why = "key " + key_id + " is not in " + path_;
  return false;
}

std::size_t CredentialStore::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return list_.size();
}

// ---------------------------------------------------------------------------
// AuthThrottle

AuthThrottle::AuthThrottle(AuthLimits limits, Clock clock) : limits_(limits), clock_(std::move(clock)) {}

SteadyClock::time_point AuthThrottle::now() const { return clock_ ? clock_() : SteadyClock::now(); }

Status AuthThrottle::check(const std::string& peer) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = peers_.find(peer);
  if (it == peers_.end()) return Status::ok();
  const auto t = now();
  if (t >= it->second.not_before) return Status::ok();
  const auto wait_ms = std::chrono::duration_cast<std::chrono::milliseconds>(it->second.not_before - t).count();
  char wait[32];
  std::snprintf(wait, sizeof wait, "%.1f", wait_ms / 1000.0);
  return {StatusCode::kPermissionDenied, "authentication from " + peer + " is held back after " +
                                             std::to_string(it->second.failures) +
                                             " failed attempts: try again in " + wait + " s"};
}

void AuthThrottle::failed(const std::string& peer) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = peers_.find(peer);
  if (it == peers_.end()) {
    while (!order_.empty() && peers_.size() >= limits_.max_peers) {
      peers_.erase(order_.front());
      order_.pop_front();
    }
    order_.push_back(peer);
    it = peers_.emplace(peer, Entry{}).first;
    it->second.order = std::prev(order_.end());
  } else {
    order_.splice(order_.end(), order_, it->second.order);  // most recently failed last
  }
  Entry& e = it->second;
  ++e.failures;
  const int over = e.failures - limits_.free_failures;
  if (over > 0) {
    auto wait = limits_.first_backoff;
    for (int i = 1; i < over && wait < limits_.max_backoff; ++i) wait *= 2;
    e.not_before = now() + std::min(wait, limits_.max_backoff);
  }
}

void AuthThrottle::succeeded(const std::string& peer) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = peers_.find(peer);
  if (it == peers_.end()) return;
  order_.erase(it->second.order);
  peers_.erase(it);
}

int AuthThrottle::failures(const std::string& peer) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = peers_.find(peer);
  return it == peers_.end() ? 0 : it->second.failures;
}

// ---------------------------------------------------------------------------
// Roles of requests

protocol::Role required_role(const v1::Request& r) {
  switch (r.command_case()) {
    case v1::Request::kSetConfig:
    case v1::Request::kSaveConfig:
    case v1::Request::kResetConfig:
      return protocol::Role::kInstaller;
    case v1::Request::kGetInfo:
    case v1::Request::kGetConfig:
    case v1::Request::kGetStatistics:
    case v1::Request::kSubscribe:
    case v1::Request::kUnsubscribe:
    case v1::Request::kSnapshot:
    case v1::Request::COMMAND_NOT_SET:
      break;
  }
  return protocol::Role::kViewer;
}

const char* command_name(const v1::Request& r) {
  switch (r.command_case()) {
    case v1::Request::kGetInfo: return "get_info";
    case v1::Request::kGetConfig: return "get_config";
    case v1::Request::kSetConfig: return "set_config";
    case v1::Request::kSaveConfig: return "save_config";
    case v1::Request::kResetConfig: return "reset_config";
    case v1::Request::kGetStatistics: return "get_statistics";
    case v1::Request::kSubscribe: return "subscribe";
    case v1::Request::kUnsubscribe: return "unsubscribe";
    case v1::Request::kSnapshot: return "snapshot";
    case v1::Request::COMMAND_NOT_SET: break;
  }
  return "request";
}

Status role_refusal(const v1::Request& r, protocol::Role have) {
  const protocol::Role need = required_role(r);
  std::string text = std::string(command_name(r)) + " needs role " + protocol::to_string(need) + "; this connection ";
  if (have == protocol::Role::kNone)
    text += "is unauthenticated and has no role (this listener needs credentials: depthcue-ctl --credentials FILE, "
            "or DEPTHCUE_CREDENTIALS=FILE)";
  else
    text += std::string("is ") + protocol::to_string(have) + " (credentials of role " + protocol::to_string(need) +
            " are needed)";
  return {StatusCode::kPermissionDenied, text};
}

bool is_loopback_host(const std::string& host) {
  in_addr a4{};
  if (::inet_pton(AF_INET, host.c_str(), &a4) == 1) return (ntohl(a4.s_addr) >> 24) == 127;
  in6_addr a6{};
  if (::inet_pton(AF_INET6, host.c_str(), &a6) == 1) {
    if (IN6_IS_ADDR_LOOPBACK(&a6)) return true;
    if (IN6_IS_ADDR_V4MAPPED(&a6)) return a6.s6_addr[12] == 127;
    return false;
  }
  return host == "localhost";
}

}  // namespace depthcue::device
