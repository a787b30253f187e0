#include "depthcue/usb/host_uri.h"

#include <cctype>
#include <cstdio>

namespace depthcue::usb {
namespace {

constexpr char kScheme[] = "usb://";
constexpr std::size_t kSchemeLen = sizeof kScheme - 1;

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

Status parse_hex16(const std::string& uri, const std::string& text, const char* what, std::uint16_t* out) {
  std::string t = text;
  if (t.size() > 2 && t[0] == '0' && (t[1] == 'x' || t[1] == 'X')) t = t.substr(2);
  if (t.empty() || t.size() > 4)
    return {StatusCode::kInvalidArgument, "address '" + uri + "': " + what + " '" + text +
                                              "' must be 1 to 4 hex digits (usb://VID:PID, e.g. usb://1209:0001)"};
  unsigned v = 0;
  for (char c : t) {
    const int h = hex_value(c);
    if (h < 0)
      return {StatusCode::kInvalidArgument, "address '" + uri + "': " + what + " '" + text + "' is not hexadecimal"};
    v = v * 16 + static_cast<unsigned>(h);
  }
  *out = static_cast<std::uint16_t>(v);
  return Status::ok();
}

bool unreserved(unsigned char c) { return std::isalnum(c) || c == '.' || c == '_' || c == '~' || c == '-'; }

}  // namespace

bool is_usb_uri(const std::string& uri) { return uri.compare(0, kSchemeLen, kScheme) == 0; }

std::string UsbAddress::uri() const {
  if (kind == Kind::kVidPid) {
    char b[32];
    std::snprintf(b, sizeof b, "usb://%04x:%04x", vendor_id, product_id);
    return b;
  }
  std::string s = "usb://serial/";
  for (unsigned char c : serial) {
    if (unreserved(c)) {
      s += static_cast<char>(c);
    } else {
      char b[4];
      std::snprintf(b, sizeof b, "%%%02X", c);
      s += b;
    }
  }
  return s;
}

Status parse_usb_uri(const std::string& uri, UsbAddress* out) {
  if (!is_usb_uri(uri))
    return {StatusCode::kInvalidArgument,
            "address '" + uri + "' does not start with usb:// (expected usb://VID:PID or usb://serial/SERIAL)"};
  const std::string rest = uri.substr(kSchemeLen);
  if (rest.empty())
    return {StatusCode::kInvalidArgument, "address '" + uri + "' names no device (expected usb://VID:PID or usb://serial/SERIAL)"};
  UsbAddress a;
  const std::string serial_prefix = "serial/";
  if (rest.compare(0, serial_prefix.size(), serial_prefix) == 0) {
    const std::string enc = rest.substr(serial_prefix.size());
    std::string serial;
    for (std::size_t i = 0; i < enc.size(); ++i) {
      const char c = enc[i];
      if (c == '%') {
        const int h1 = i + 1 < enc.size() ? hex_value(enc[i + 1]) : -1;
        const int h2 = i + 2 < enc.size() ? hex_value(enc[i + 2]) : -1;
        if (h1 < 0 || h2 < 0)
          return {StatusCode::kInvalidArgument, "address '" + uri + "': '%' must be followed by two hex digits"};
        serial += static_cast<char>(h1 * 16 + h2);
        i += 2;
      } else {
        serial += c;
      }
    }
    if (serial.empty()) return {StatusCode::kInvalidArgument, "address '" + uri + "': the serial number is empty"};
    if (serial.size() > 126)
      return {StatusCode::kInvalidArgument, "address '" + uri + "': the serial number is longer than 126 bytes "
                                            "(the longest a USB string descriptor holds)"};
    for (unsigned char c : serial)
      if (c < 0x20 || c == 0x7f)
        return {StatusCode::kInvalidArgument, "address '" + uri + "': the serial number has a control character"};
    a.kind = UsbAddress::Kind::kSerial;
    a.serial = serial;
    *out = a;
    return Status::ok();
  }
  const auto colon = rest.find(':');
  if (colon == std::string::npos || rest.find('/') != std::string::npos)
    return {StatusCode::kInvalidArgument,
            "address '" + uri + "' is neither usb://VID:PID nor usb://serial/SERIAL"};
  a.kind = UsbAddress::Kind::kVidPid;
  if (Status s = parse_hex16(uri, rest.substr(0, colon), "vendor id", &a.vendor_id); !s.is_ok()) return s;
  if (Status s = parse_hex16(uri, rest.substr(colon + 1), "product id", &a.product_id); !s.is_ok()) return s;
  if (a.vendor_id == 0)
    return {StatusCode::kInvalidArgument, "address '" + uri + "': vendor id 0000 is not a USB vendor"};
  *out = a;
  return Status::ok();
}

}  // namespace depthcue::usb
