// depthcue: the USB wire contract, shared by the device (a FunctionFS gadget,
// device/usb) and the host (libusb, host/usb). docs/USB.md describes it in full.
//
// One vendor-class interface (class 0xff, subclass 0xdc, protocol 0x01) with one
// bulk IN and one bulk OUT endpoint carries the same record stream as TCP
// (depthcue/protocol/framing.h): device -> host on IN, host -> device on OUT.
// USB has no connection of its own, so two vendor requests to the interface
// delimit a session (one host process at a time):
//
//   OPEN_SESSION   bmRequestType 0xc1 (IN, vendor, interface), bRequest 0x01,
//                  wValue 0, wIndex = interface number, wLength 8.
//                  The device ends any earlier session, drops every byte still
//                  queued in either direction, and answers an OpenReply. Bytes
//                  sent after the reply belong to the new session. The device's
//                  first bytes of a session on IN are a SessionMarker with its
//                  id: the host drops whatever comes before it (bytes of an
//                  earlier session that a host process dying mid-transfer left
//                  in the pipe: the kernel may release its interface before
//                  its transfers are gone, and those bytes then surface in the
//                  next session; seen under dummy_hcd, wire version 2).
//   CLOSE_SESSION  bmRequestType 0x41 (OUT, vendor, interface), bRequest 0x02,
//                  wValue = session id (low 16 bits), wIndex = interface number,
//                  wLength 0. The device reads what was sent before as the end of
//                  the stream (like a TCP FIN). A stale id is ignored.
//
// The device ends a session by halting both bulk endpoints once the bytes it has
// written are delivered (or after a linger time): the host's reads and writes
// then STALL, which the host reads as the end of the stream. A host clears both
// halts before OPEN_SESSION.
//
// Bulk transfers: a transfer whose length is a multiple of the endpoint's
// wMaxPacketSize is followed by a zero-length packet, both ways; readers skip
// zero-length transfers.
//
// Thread-safety: constants and pure functions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "depthcue/status.h"

namespace depthcue::usb {

/// pid.codes' vendor id and its test product id: fine for development and
/// private use; a product ships its own VID:PID (docs/USB.md, "Identifiers").
/// The host finds depthcue devices by their interface, whatever the VID:PID.
constexpr std::uint16_t kDefaultVendorId = 0x1209;
constexpr std::uint16_t kDefaultProductId = 0x0001;

constexpr std::uint8_t kInterfaceClass = 0xff;     ///< vendor specific
constexpr std::uint8_t kInterfaceSubClass = 0xdc;  ///< depthcue
constexpr std::uint8_t kInterfaceProtocol = 0x01;  ///< record stream
constexpr char kInterfaceName[] = "depthcue";      ///< the interface string (iInterface)

/// 1: the first version; 2: a SessionMarker starts every session on IN.
constexpr std::uint16_t kWireVersion = 2;

constexpr std::uint8_t kRequestOpenSession = 0x01;
constexpr std::uint8_t kRequestCloseSession = 0x02;
constexpr std::uint8_t kRequestTypeVendorInterfaceIn = 0xc1;
constexpr std::uint8_t kRequestTypeVendorInterfaceOut = 0x41;

/// OPEN_SESSION's answer: 8 bytes, little endian:
///   0  2  magic "DC"
///   2  2  wire version
///   4  4  session id (> 0; a new one each time)
struct OpenReply {
  std::uint16_t wire_version = kWireVersion;
  std::uint32_t session_id = 0;
};
constexpr std::size_t kOpenReplyBytes = 8;

inline void encode_open_reply(const OpenReply& r, std::uint8_t out[kOpenReplyBytes]) {
  out[0] = 'D';
  out[1] = 'C';
  out[2] = static_cast<std::uint8_t>(r.wire_version);
  out[3] = static_cast<std::uint8_t>(r.wire_version >> 8);
  for (int i = 0; i < 4; ++i) out[4 + i] = static_cast<std::uint8_t>(r.session_id >> (8 * i));
}

/// kBadFormat when `size` is short, the magic is wrong or the session id is 0;
/// kFailedPrecondition for another wire version.
inline Status decode_open_reply(const std::uint8_t* in, std::size_t size, OpenReply* out) {
  if (size < kOpenReplyBytes)
    return {StatusCode::kBadFormat, "OPEN_SESSION reply of " + std::to_string(size) + " bytes (expected " +
                                        std::to_string(kOpenReplyBytes) + ")"};
  if (in[0] != 'D' || in[1] != 'C')
    return {StatusCode::kBadFormat, "OPEN_SESSION reply has no \"DC\" magic: not a depthcue interface"};
  OpenReply r;
  r.wire_version = static_cast<std::uint16_t>(in[2] | (in[3] << 8));
  r.session_id = 0;
  for (int i = 0; i < 4; ++i) r.session_id |= static_cast<std::uint32_t>(in[4 + i]) << (8 * i);
  if (r.wire_version != kWireVersion)
    return {StatusCode::kFailedPrecondition, "the device speaks USB wire version " + std::to_string(r.wire_version) +
                                                 ", this side " + std::to_string(kWireVersion)};
  if (r.session_id == 0) return {StatusCode::kBadFormat, "OPEN_SESSION reply with session id 0"};
  *out = r;
  return Status::ok();
}

/// The first 16 bytes of a session on IN, little endian:
///   0  8  magic "DCSESSN\0"
///   8  4  session id (as in the OpenReply)
///  12  4  ~session id
constexpr std::size_t kSessionMarkerBytes = 16;

inline void encode_session_marker(std::uint32_t session_id, std::uint8_t out[kSessionMarkerBytes]) {
  const char magic[8] = {'D', 'C', 'S', 'E', 'S', 'S', 'N', 0};
  for (int i = 0; i < 8; ++i) out[i] = static_cast<std::uint8_t>(magic[i]);
  for (int i = 0; i < 4; ++i) {
    out[8 + i] = static_cast<std::uint8_t>(session_id >> (8 * i));
    out[12 + i] = static_cast<std::uint8_t>(~session_id >> (8 * i));
  }
}

/// True when the 16 bytes at `in` are the marker of `session_id`.
inline bool is_session_marker(const std::uint8_t* in, std::uint32_t session_id) {
  std::uint8_t m[kSessionMarkerBytes];
  encode_session_marker(session_id, m);
  for (std::size_t i = 0; i < kSessionMarkerBytes; ++i)
    if (in[i] != m[i]) return false;
  return true;
}

}  // namespace depthcue::usb
