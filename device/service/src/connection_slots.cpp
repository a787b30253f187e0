#include "depthcue/device/connection_slots.h"

#include <algorithm>
#include <cctype>

namespace depthcue::device {

std::string peer_address(const std::string& peer) {
  if (!peer.empty() && peer.front() == '[') {
    const auto close = peer.find(']');
    if (close != std::string::npos) return peer.substr(1, close - 1);
  }
  const auto colon = peer.rfind(':');
  if (colon == std::string::npos || colon + 1 == peer.size() || peer.find(':') != colon) return peer;
  for (std::size_t i = colon + 1; i < peer.size(); ++i)
    if (!std::isdigit(static_cast<unsigned char>(peer[i]))) return peer;
  return peer.substr(0, colon);
}

ConnectionSlots::ConnectionSlots(SlotLimits limits) : limits_(std::move(limits)) {}

ConnectionSlots::Ticket::Ticket(Ticket&& o) noexcept
    : owner_(o.owner_), peer_(std::move(o.peer_)), role_(std::move(o.role_)), established_(o.established_) {
  o.owner_ = nullptr;
  o.established_ = false;
}

ConnectionSlots::Ticket& ConnectionSlots::Ticket::operator=(Ticket&& o) noexcept {
  if (this != &o) {
    release();
    owner_ = o.owner_;
    peer_ = std::move(o.peer_);
    role_ = std::move(o.role_);
    established_ = o.established_;
    o.owner_ = nullptr;
    o.established_ = false;
  }
  return *this;
}

void ConnectionSlots::Ticket::release() {
  if (owner_) owner_->give_back(this);
  owner_ = nullptr;
  established_ = false;
}

Status ConnectionSlots::admit(const std::string& peer, Ticket* t) {
  t->release();
  std::lock_guard<std::mutex> lock(mu_);
  if (handshaking_ >= limits_.max_handshaking)
    return {StatusCode::kUnavailable, "too many connections in their handshake (" +
                                          std::to_string(limits_.max_handshaking) + "): try again shortly"};
  auto it = per_peer_.find(peer);
  if (it != per_peer_.end() && it->second >= limits_.max_per_peer)
    return {StatusCode::kUnavailable, "too many connections from " + peer + " (at most " +
                                          std::to_string(limits_.max_per_peer) + " per peer address)"};
  ++handshaking_;
  ++per_peer_[peer];
  t->owner_ = this;
  t->peer_ = peer;
  t->established_ = false;
  return Status::ok();
}

bool ConnectionSlots::fits_locked(const std::string& role) const {
  int total = 0, reserved_total = 0, shared_used = 0;
  for (const auto& [r, n] : per_role_) total += n;
  if (total >= limits_.max_connections) return false;
  for (const auto& [r, n] : limits_.reserved) reserved_total += n;
  for (const auto& [r, n] : per_role_) {
    const auto res = limits_.reserved.find(r);
    shared_used += std::max(0, n - (res == limits_.reserved.end() ? 0 : res->second));
  }
  const auto own = limits_.reserved.find(role);
  const auto used = per_role_.find(role);
  if (own != limits_.reserved.end() && (used == per_role_.end() ? 0 : used->second) < own->second) return true;
  return shared_used < limits_.max_connections - reserved_total;
}

Status ConnectionSlots::establish(Ticket* t, const std::string& role) {
  if (t->owner_ != this) return {StatusCode::kFailedPrecondition, "establish: the connection holds no slot"};
  if (t->established_) return Status::ok();
  std::lock_guard<std::mutex> lock(mu_);
  if (!fits_locked(role)) {
    const auto own = limits_.reserved.find(role);
    return {StatusCode::kUnavailable,
            "too many connections (" + std::to_string(limits_.max_connections) + ")" +
                (limits_.reserved.empty()
                     ? std::string()
                     : " for role " + role + " (" +
                           std::to_string(own == limits_.reserved.end() ? 0 : own->second) +
                           " reserved for it, the rest shared)")};
  }
  --handshaking_;
  ++per_role_[role];
  t->role_ = role;
  t->established_ = true;
  return Status::ok();
}

void ConnectionSlots::give_back(Ticket* t) {
  std::lock_guard<std::mutex> lock(mu_);
  if (t->established_) {
    if (--per_role_[t->role_] <= 0) per_role_.erase(t->role_);
  } else {
    --handshaking_;
  }
  auto it = per_peer_.find(t->peer_);
  if (it != per_peer_.end() && --it->second <= 0) per_peer_.erase(it);
}

int ConnectionSlots::handshaking() const {
  std::lock_guard<std::mutex> lock(mu_);
  return handshaking_;
}

int ConnectionSlots::established() const {
  std::lock_guard<std::mutex> lock(mu_);
  int n = 0;
  for (const auto& [r, c] : per_role_) n += c;
  return n;
}

int ConnectionSlots::from_peer(const std::string& peer) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = per_peer_.find(peer);
  return it == per_peer_.end() ? 0 : it->second;
}

}  // namespace depthcue::device
