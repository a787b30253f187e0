// depthcue: who may hold the device's connection slots (docs/SECURITY.md,
// "Hardening against broken and hostile peers").
//
// A connection takes a slot in two steps:
//   admit()        when it is accepted: at most max_handshaking connections may be
//                  in their handshake at once, and at most max_per_peer
//                  connections (in their handshake or established) may come from
//                  one peer address. The handshake has a deadline of its own
//                  (ServerOptions::handshake_timeout), so these places free up fast.
//   establish()    when its handshake has succeeded, with the connection's role:
//                  at most max_connections established connections in all. A role
//                  may have slots reserved for it (`reserved`): connections of other
//                  roles cannot take them, and a role's connections beyond its own
//                  reserve share the unreserved rest. With no roles configured
//                  every connection is of one role and shares every slot; roles
//                  come with authentication (installer, viewer), which only has to
//                  say a connection's role here.
// A Ticket gives its places back when it is released or destroyed.
//
// Thread-safety: thread-safe; a Ticket is owned by one connection.
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "depthcue/status.h"

namespace depthcue::device {

struct SlotLimits {
  int max_connections = 16;   ///< established connections, every listener and peer together
  int max_per_peer = 8;       ///< connections from one peer address (handshaking or established)
  int max_handshaking = 8;    ///< connections that have not finished their handshake
  /// Slots only connections of a role may take (role name -> slots); their sum
  /// must not exceed max_connections. Empty: one shared pool.
  std::map<std::string, int> reserved;
};

/// The address part of a peer description: "192.0.2.7" for "192.0.2.7:50312",
/// "::1" for "[::1]:50312"; anything else (a USB host) as it is.
std::string peer_address(const std::string& peer);

class ConnectionSlots {
 public:
  explicit ConnectionSlots(SlotLimits limits);

  class Ticket {
   public:
    Ticket() = default;
    ~Ticket() { release(); }
    Ticket(Ticket&& o) noexcept;
    Ticket& operator=(Ticket&& o) noexcept;
    Ticket(const Ticket&) = delete;
    Ticket& operator=(const Ticket&) = delete;
    /// Gives its places back. Idempotent.
    void release();
    bool held() const { return owner_ != nullptr; }
    bool established() const { return established_; }
    const std::string& role() const { return role_; }

   private:
    friend class ConnectionSlots;
    ConnectionSlots* owner_ = nullptr;
    std::string peer_;
    std::string role_;
    bool established_ = false;
  };

  /// A place for a new connection from `peer` (an address, see peer_address()):
  /// kUnavailable naming the limit that refuses it.
  Status admit(const std::string& peer, Ticket* ticket);
  /// The handshake succeeded: the connection becomes an established one of
  /// `role`. kUnavailable naming the limit that refuses it (the ticket keeps its
  /// handshake place until released).
  Status establish(Ticket* ticket, const std::string& role);

  int handshaking() const;
  int established() const;
  int from_peer(const std::string& peer) const;
  const SlotLimits& limits() const { return limits_; }

 private:
  void give_back(Ticket* t);
  bool fits_locked(const std::string& role) const;
  const SlotLimits limits_;
  mutable std::mutex mu_;
  int handshaking_ = 0;
  std::map<std::string, int> per_peer_;
  std::map<std::string, int> per_role_;  // established
};

}  // namespace depthcue::device
