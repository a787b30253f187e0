// depthcue host SDK: the "usb://" address forms (docs/USB.md, "Addresses").
//
//   usb://VID:PID         the first attached depthcue device with this vendor and
//                         product id (hex, 1-4 digits each: usb://1209:0001)
//   usb://serial/SERIAL   the attached depthcue device with this serial number
//                         (its USB iSerialNumber; %XX escapes any byte)
//
// Either form finds only devices with a depthcue interface (wire.h), so a
// VID:PID shared with other products is harmless.
//
// Thread-safety: value types and pure functions.
#pragma once

#include <cstdint>
#include <string>

#include "depthcue/status.h"

namespace depthcue::usb {

struct UsbAddress {
  enum class Kind { kVidPid, kSerial };
  Kind kind = Kind::kVidPid;
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;
  std::string serial;
  /// The canonical text: "usb://1209:0001" (lower-case, 4 digits) or
  /// "usb://serial/SIM-0042" (bytes outside [A-Za-z0-9._~-] as %XX).
  std::string uri() const;
};

/// True when `uri` starts with "usb://" (the scheme a caller dispatches on).
bool is_usb_uri(const std::string& uri);
/// kInvalidArgument naming the text and what is wrong with it.
Status parse_usb_uri(const std::string& uri, UsbAddress* out);

}  // namespace depthcue::usb
