// depthcue-soak: clients that speak the framing by hand and misbehave as a broken
// or hostile peer would: one that subscribes and then stops reading (its socket's
// buffers fill and the device's writes block), one that stops inside a record
// header, one that sends garbage, one that resets the connection in the middle
// of a frame, one that connects and leaves before its HELLO.
//
// Thread-safety: each function is self-contained (any thread).
#pragma once

#include <chrono>
#include <cstdint>
#include <random>
#include <string>

#include "depthcue/status.h"

namespace depthcue::soak {

enum class RawBehaviour {
  kStallReading,   ///< HELLO, subscribe, then read nothing for `hold`, then close
  kHalfHeader,     ///< 7 bytes of a record header, then nothing for `hold`, then close
  kGarbage,        ///< random bytes, then read until the device closes (bounded by `hold`)
  kResetMidFrame,  ///< HELLO, subscribe, read part of a frame, then close with a reset (RST)
  kNoHello,        ///< connect and close at once
};
constexpr int kRawBehaviours = 5;
const char* to_string(RawBehaviour b);

/// Runs one client against `uri` ("tcp://HOST:PORT"). ok: it did what it meant to;
/// otherwise why not (the device refused the connection, a read failed).
Status run_raw_client(const std::string& uri, RawBehaviour behaviour, std::chrono::milliseconds hold,
                      std::mt19937& rng);

}  // namespace depthcue::soak
