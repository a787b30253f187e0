// The configuration tests' way to apply a ConfigUpdate: through its wire form (a
// SetConfigRequest), as the device applies what a client sends.
#pragma once

#include <string>
#include <vector>

#include "depthcue/protocol/adapter.h"

namespace depthcue::protocol {

/// `u` applied to `cur` into *next; *changed the paths it changed (when given),
/// *field the field at fault when it is refused.
inline Status apply(const DeviceConfig& cur, const ConfigUpdate& u, DeviceConfig* next, std::string* field,
                    std::vector<std::string>* changed = nullptr) {
  v1::SetConfigRequest req;
  to_proto(u, &req);
  std::vector<std::string> ignored;
  return apply_update(cur, req, next, changed ? changed : &ignored, field);
}

}  // namespace depthcue::protocol
