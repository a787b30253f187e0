// The USB wire format (sdk/usb/include/depthcue/usb/wire.h) as the host reads
// it: the OPEN_SESSION reply and the session marker that starts a session on the
// IN endpoint; and the usb:// addresses the host SDK and depthcue-ctl take
// (host_uri.h). Input: bytes that are read as all three.
//
// Beyond "no crash": an accepted reply re-encodes to its own bytes; an accepted
// address prints as a canonical one that parses to the same device.
#include <cstdint>
#include <cstring>
#include <string>

#include "depthcue/usb/host_uri.h"
#include "depthcue/usb/wire.h"
#include "fuzz_check.h"

namespace usb = depthcue::usb;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  usb::OpenReply reply;
  if (usb::decode_open_reply(data, size, &reply).is_ok()) {
    std::uint8_t again[usb::kOpenReplyBytes];
    usb::encode_open_reply(reply, again);
    DEPTHCUE_FUZZ_CHECK(std::memcmp(again, data, usb::kOpenReplyBytes) == 0, "OPEN_SESSION reply re-encodes");
    DEPTHCUE_FUZZ_CHECK(reply.session_id != 0, "session id > 0");
    // What follows the reply's 8 bytes, as the IN endpoint's first bytes: the
    // marker of this session, found as the host finds it (a sliding window).
    for (std::size_t i = usb::kOpenReplyBytes; i + usb::kSessionMarkerBytes <= size; ++i) {
      if (usb::is_session_marker(data + i, reply.session_id)) {
        std::uint8_t m[usb::kSessionMarkerBytes];
        usb::encode_session_marker(reply.session_id, m);
        DEPTHCUE_FUZZ_CHECK(std::memcmp(m, data + i, sizeof m) == 0, "a marker is its session's encoding");
        break;
      }
    }
  }

  const std::string text(reinterpret_cast<const char*>(data), size);
  usb::UsbAddress a;
  if (usb::parse_usb_uri(text, &a).is_ok()) {
    usb::UsbAddress b;
    const depthcue::Status s = usb::parse_usb_uri(a.uri(), &b);
    DEPTHCUE_FUZZ_CHECK(s.is_ok(), "a canonical address parses: " + s.message());
    DEPTHCUE_FUZZ_CHECK(a.kind == b.kind && a.vendor_id == b.vendor_id && a.product_id == b.product_id &&
                            a.serial == b.serial,
                        "a canonical address names the same device");
    DEPTHCUE_FUZZ_CHECK(b.uri() == a.uri(), "the canonical text is stable");
  }
  return 0;
}
