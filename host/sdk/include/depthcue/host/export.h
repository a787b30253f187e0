// depthcue: DEPTHCUE_HOST_API marks the host SDK's own classes and functions that
// libdepthcue_host.so exports. The SDK's sources are compiled with hidden
// visibility (host/sdk/CMakeLists.txt), so what is not marked (DeviceImpl, the
// connection's internals) stays inside the library. The protocol, the core and the
// generated messages the headers use are exported as a whole (host/sdk/exports.map).
//
// Thread-safety: a macro.
#pragma once

#if defined(__GNUC__) || defined(__clang__)
#define DEPTHCUE_HOST_API __attribute__((visibility("default")))
#else
#define DEPTHCUE_HOST_API
#endif
