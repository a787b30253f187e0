#include "depthcue/protocol/version.h"

namespace depthcue::protocol {

std::string version_string(std::uint32_t major, std::uint32_t minor) {
  return std::to_string(major) + "." + std::to_string(minor);
}

Status check_peer_version(std::uint32_t peer_major, std::uint32_t peer_minor) {
  if (peer_major == kProtocolMajor) return Status::ok();
  return {StatusCode::kFailedPrecondition,
          "protocol version " + version_string(peer_major, peer_minor) +
              " is not supported: this side speaks " + version_string(kProtocolMajor, kProtocolMinor) +
              " (major versions must match; update the " +
              (peer_major > kProtocolMajor ? "device" : "client") + ")"};
}

}  // namespace depthcue::protocol
