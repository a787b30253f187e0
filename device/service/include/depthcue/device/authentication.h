// depthcue: the device's side of authentication (docs/SECURITY.md): who may
// connect without credentials, the store of the credentials it accepts, the
// throttle of failed attempts, and the role each request needs. The handshake
// that uses them is Connection::read_handshake (control_server.cpp); the proofs
// are protocol/auth.h's.
//
// Thread-safety: CredentialStore and AuthThrottle are thread-safe (every
// connection's reader thread asks them); the functions are pure.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <list>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "depthcue/protocol/auth.h"
#include "depthcue/status.h"

namespace depthcue::v1 {
class Request;
}

namespace depthcue::device {

/// Which listeners give an unauthenticated connection a role.
enum class AccessPolicy {
  /// A listener bound to a loopback address (127.0.0.0/8, ::1) gives it
  /// installer (the local demo, tools on the device itself); every other one
  /// (0.0.0.0, a network address, USB) gives it none: credentials needed.
  kOpenOnLoopback,
  /// Every listener needs credentials, loopback too (depthcued --require-credentials).
  kRequired,
  /// No listener needs credentials: every connection is installer
  /// (depthcued --allow-unauthenticated; logged as a warning).
  kOpen,
};
const char* to_string(AccessPolicy p);  ///< "open on loopback", "required", "open"

/// The credentials a device accepts: a credentials file (protocol/auth.h's
/// format, mode 0600), re-read whenever it changes (its inode, size or
/// modification time), so a credential created, rotated or revoked with
/// depthcue-ctl applies to the next handshake without a restart. A file that
/// becomes unreadable or readable by others accepts nobody until it is fixed.
class CredentialStore {
 public:
  explicit CredentialStore(std::string path);
  /// Reads the file now. kNotFound if it does not exist (nobody can
  /// authenticate until it does; not an error for the device), kPermissionDenied
  /// if the group or others may read it, kBadFormat naming the line.
  Status load();
  /// The credential of `key_id` (re-reading a changed file first). False if
  /// there is none; *why then says why nobody or not this key (for the log).
  bool find(const std::string& key_id, protocol::Credential* out, std::string* why = nullptr);
  std::size_t size() const;
  const std::string& path() const { return path_; }

 private:
  void refresh_locked();
  const std::string path_;
  mutable std::mutex mu_;
  std::vector<protocol::Credential> list_;
  Status state_;                        // of the last read
  bool read_once_ = false;
  std::uint64_t ino_ = 0, size_ = 0;    // of the file last read
  std::int64_t mtime_ns_ = -1, ctime_ns_ = -1;
};

/// How failed authentications are held back, per peer address.
struct AuthLimits {
  int free_failures = 3;  ///< failures in a row before any wait
  /// After more failures, the peer waits this long before its next attempt is
  /// even checked, doubling with every further failure up to max_backoff.
  std::chrono::milliseconds first_backoff{1000};
  std::chrono::milliseconds max_backoff{300000};
  std::size_t max_peers = 1024;  ///< peers remembered (the least recently failed are forgotten first)
};

/// Failed attempts per peer address, with backoff. A success clears the peer.
class AuthThrottle {
 public:
  using Clock = std::function<std::chrono::steady_clock::time_point()>;
  explicit AuthThrottle(AuthLimits limits, Clock clock = {});
  /// Ok if `peer` may try now; else kPermissionDenied "authentication from PEER
  /// is held back after N failed attempts: try again in T s".
  Status check(const std::string& peer);
  void failed(const std::string& peer);
  void succeeded(const std::string& peer);
  int failures(const std::string& peer) const;

 private:
  struct Entry {
    int failures = 0;
    std::chrono::steady_clock::time_point not_before{};
    std::list<std::string>::iterator order;
  };
  std::chrono::steady_clock::time_point now() const;
  const AuthLimits limits_;
  const Clock clock_;
  mutable std::mutex mu_;
  std::map<std::string, Entry> peers_;
  std::list<std::string> order_;  // least recently failed first
};

/// The role a request needs (kViewer for reading, kInstaller for changing).
protocol::Role required_role(const v1::Request& request);
/// The request's command as the protocol names it ("set_config", ...).
const char* command_name(const v1::Request& request);
/// The refusal of a request the connection's role may not make, naming both
/// roles: "set_config needs role installer; this connection is viewer".
Status role_refusal(const v1::Request& request, protocol::Role have);

/// Whether a TCP host is a loopback address (127.0.0.0/8, ::1, ::ffff:127.x.y.z).
bool is_loopback_host(const std::string& host);

}  // namespace depthcue::device
