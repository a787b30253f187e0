// depthcue: the control protocol's version and the handshake's compatibility rule.
//
// Thread-safety: constants and pure functions.
#pragma once

#include <cstdint>
#include <string>

#include "depthcue/status.h"
#include "depthcue/version.h"

namespace depthcue::protocol {

/// The protocol this build speaks. The major changes only with an incompatible
/// wire change; a minor adds messages or fields that an older peer may ignore.
constexpr std::uint32_t kProtocolMajor = 1;
constexpr std::uint32_t kProtocolMinor = 0;

/// The depthcued / SDK version, the project's (depthcue/version.h): the firmware
/// version in the device identity and the client's Hello.sdk_version.
constexpr const char* kSoftwareVersion = DEPTHCUE_VERSION_STRING;

/// The handshake rule, applied by the device to a client's Hello: the same major
/// is accepted whatever the minors (the session uses min(minor, kProtocolMinor));
/// another major is refused with a message that says both versions.
Status check_peer_version(std::uint32_t peer_major, std::uint32_t peer_minor);

/// "1.0"
std::string version_string(std::uint32_t major, std::uint32_t minor);

}  // namespace depthcue::protocol
