// depthcue: device discovery by UDP (docs/PROTOCOL.md, "Discovery").
//
// A host sends a DISCOVERY_PROBE record (the same 16-byte framing as on TCP) to
// the broadcast address, or to given addresses, on the discovery port (default
// 7531); every device that hears it answers the sender with a DISCOVERY_REPLY
// carrying its identity and its control address.
//
// Thread-safety: DiscoveryResponder runs its own thread; its methods are
// thread-safe. discover() is reentrant.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "depthcue/protocol/types.h"
#include "depthcue/status.h"

namespace depthcue::protocol {

struct DiscoveredDevice {
  DeviceIdentity identity;
  std::string control_uri;  ///< ready to connect to ("tcp://127.0.0.1:7530")
  std::string reply_from;   ///< the address the reply came from
  std::uint32_t protocol_major = 0;
  std::uint32_t protocol_minor = 0;
};

/// The device side: answers probes until destroyed.
class DiscoveryResponder {
 public:
  /// Binds UDP `bind_host`:`port` (port 0: any free port, see port()) and starts
  /// answering. `control_host`/`tcp_port` are what the replies advertise; a
  /// wildcard host (0.0.0.0, ::) tells the client to use the reply's source address.
  static std::unique_ptr<DiscoveryResponder> start(const std::string& bind_host, std::uint16_t port,
                                                   const DeviceIdentity& identity,
                                                   const std::string& control_host,
                                                   std::uint16_t tcp_port, Status* status);
  ~DiscoveryResponder();
  DiscoveryResponder(const DiscoveryResponder&) = delete;
  DiscoveryResponder& operator=(const DiscoveryResponder&) = delete;
  std::uint16_t port() const { return port_; }
  std::uint64_t probes_answered() const { return answered_.load(); }

 private:
  DiscoveryResponder() = default;
  void run();
  int fd_ = -1;
  std::uint16_t port_ = 0;
  std::string reply_;  // the encoded reply message, without the nonce
  DeviceIdentity identity_;
  std::string control_host_;
  std::uint16_t tcp_port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> answered_{0};
  std::thread thread_;
};

/// The host side: probes every target ("HOST" or "HOST:PORT"; default port
/// `default_port`) and collects the replies that arrive within `wait`. An empty
/// target list probes the broadcast address 255.255.255.255. Finding nothing is
/// not an error (an empty list).
Status discover(const std::vector<std::string>& targets, std::uint16_t default_port,
                std::chrono::milliseconds wait, std::vector<DiscoveredDevice>* out);

}  // namespace depthcue::protocol
