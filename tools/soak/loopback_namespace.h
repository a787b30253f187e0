// depthcue-soak: a network namespace of the soak's own, so that its fake
// GigE Vision camera (UDP port 3956 on 127.0.0.1) and its device collide with
// nothing else on the machine; the Aravis loopback tests enter theirs with it too
// (tests/capture/aravis/loopback_env.cpp, the library depthcue_loopback_namespace):
// as root unshare(CLONE_NEWNET), otherwise a user namespace
// owning a network namespace; then `lo` up with 127.0.0.2 ... 127.0.0.N added
// (each a peer address of its own: a client that connects to 127.0.0.2 comes
// from 127.0.0.2, and the device limits connections per peer address).
// Must run while the process is single-threaded.
#pragma once

#include <string>

namespace depthcue::soak {

/// Enters the namespace; false and *why when it cannot be made.
bool enter_loopback_namespace(int extra_addresses, std::string* why);

}  // namespace depthcue::soak
