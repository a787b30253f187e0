// depthcue: device discovery by UDP (docs/PROTOCOL.md, "Discovery").
//
// A host sends a DISCOVERY_PROBE record (the same 16-byte framing as on TCP) to
// the broadcast address, or to given addresses, on the discovery port (default
// 7531); every device that hears it answers the sender with a DISCOVERY_REPLY
// carrying its model, name and control address.
//
// Against misuse (docs/SECURITY.md): a device answers only probes of its own
// major version that are at least kMinProbeBytes long (discover() pads them),
// never with a reply longer than the probe, at most DiscoveryLimits' rate per
// sender address and in all, and without the serial number or the firmware
// version.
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

/// The smallest probe datagram a device answers, header included.
constexpr std::size_t kMinProbeBytes = 256;
/// The size discover() pads its probes to (room for a long device name in the reply).
constexpr std::size_t kProbeBytes = 512;

/// How often a device answers: token buckets of `burst` replies refilled at
/// `per_s`, one per sender address (the most recent kMaxSenders of them) and one
/// for all senders together.
struct DiscoveryLimits {
  double per_sender_per_s = 2;
  double per_sender_burst = 5;
  double total_per_s = 20;
  double total_burst = 40;
  std::size_t max_senders = 1024;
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
                                                   std::uint16_t tcp_port, Status* status,
                                                   DiscoveryLimits limits = {});
  ~DiscoveryResponder();
  DiscoveryResponder(const DiscoveryResponder&) = delete;
  DiscoveryResponder& operator=(const DiscoveryResponder&) = delete;
  std::uint16_t port() const { return port_; }
  std::uint64_t probes_answered() const { return answered_.load(); }
  /// Probes not answered: too small, another major version, or over the rate.
  std::uint64_t probes_ignored() const { return ignored_.load(); }

 private:
  DiscoveryResponder() = default;
  void run();
  int fd_ = -1;
  std::uint16_t port_ = 0;
  DeviceIdentity identity_;
  std::string control_host_;
  std::uint16_t tcp_port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> answered_{0};
  std::atomic<std::uint64_t> ignored_{0};
  DiscoveryLimits limits_;
  std::thread thread_;
};

/// The host side: probes every target ("HOST" or "HOST:PORT"; default port
/// `default_port`) and collects the replies that arrive within `wait`. An empty
/// target list probes the broadcast address 255.255.255.255. Finding nothing is
/// not an error (an empty list).
Status discover(const std::vector<std::string>& targets, std::uint16_t default_port,
                std::chrono::milliseconds wait, std::vector<DiscoveredDevice>* out);

}  // namespace depthcue::protocol
