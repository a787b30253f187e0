// The USB wire contract (sdk/usb/include/depthcue/usb/wire.h), the FunctionFS descriptor blobs
// (ffs_descriptors.h) and the device side's listen address: byte layouts
// checked against the USB and FunctionFS formats, field by field.
#include <gtest/gtest.h>

#include <linux/usb/functionfs.h>

#include <cstring>

#include "depthcue/usb/ffs_descriptors.h"
#include "depthcue/usb/gadget_listener.h"
#include "depthcue/usb/wire.h"

namespace depthcue::usb {
namespace {

std::uint32_t le32(const std::vector<std::uint8_t>& v, std::size_t at) {
  return v[at] | (v[at + 1] << 8) | (v[at + 2] << 16) | (static_cast<std::uint32_t>(v[at + 3]) << 24);
}
std::uint16_t le16(const std::vector<std::uint8_t>& v, std::size_t at) {
  return static_cast<std::uint16_t>(v[at] | (v[at + 1] << 8));
}

TEST(UsbWire, OpenReplyRoundTripsAndRefusesWhatIsNotOne) {
  std::uint8_t b[kOpenReplyBytes];
  encode_open_reply(OpenReply{kWireVersion, 0x01020304}, b);
  EXPECT_EQ(b[0], 'D');
  EXPECT_EQ(b[1], 'C');
  EXPECT_EQ(b[2], 2);
  EXPECT_EQ(b[3], 0);
  EXPECT_EQ(b[4], 0x04);
  EXPECT_EQ(b[7], 0x01);
  OpenReply r;
  ASSERT_TRUE(decode_open_reply(b, sizeof b, &r).is_ok());
  EXPECT_EQ(r.session_id, 0x01020304u);
  EXPECT_EQ(decode_open_reply(b, 7, &r).code(), StatusCode::kBadFormat);
  std::uint8_t bad[kOpenReplyBytes];
  std::memcpy(bad, b, sizeof b);
  bad[0] = 'X';
  EXPECT_EQ(decode_open_reply(bad, sizeof bad, &r).code(), StatusCode::kBadFormat);
  encode_open_reply(OpenReply{1, 5}, bad);
  const Status v = decode_open_reply(bad, sizeof bad, &r);
  EXPECT_EQ(v.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(v.message().find("wire version 1"), std::string::npos) << v.message();
  encode_open_reply(OpenReply{kWireVersion, 0}, bad);
  EXPECT_EQ(decode_open_reply(bad, sizeof bad, &r).code(), StatusCode::kBadFormat);
}

TEST(UsbWire, SessionMarkerNamesItsSessionOnly) {
  std::uint8_t m[kSessionMarkerBytes];
  encode_session_marker(0x01020304, m);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(m), 7), "DCSESSN");
  EXPECT_EQ(m[7], 0);
  EXPECT_EQ(m[8], 0x04);
  EXPECT_EQ(m[11], 0x01);
  EXPECT_EQ(m[12], 0xfb);
  EXPECT_EQ(m[15], 0xfe);
  EXPECT_TRUE(is_session_marker(m, 0x01020304));
  EXPECT_FALSE(is_session_marker(m, 0x01020305));
  m[13] ^= 1;
  EXPECT_FALSE(is_session_marker(m, 0x01020304));
}

TEST(UsbWire, DescriptorsHaveOneVendorInterfaceWithTwoBulkEndpointsAtEachSpeed) {
  std::vector<std::uint8_t> d;
  ASSERT_TRUE(build_ffs_descriptors({}, &d).is_ok());
  ASSERT_GE(d.size(), 24u);
  EXPECT_EQ(le32(d, 0), static_cast<std::uint32_t>(FUNCTIONFS_DESCRIPTORS_MAGIC_V2));
  EXPECT_EQ(le32(d, 4), d.size());
  EXPECT_EQ(le32(d, 8), static_cast<std::uint32_t>(FUNCTIONFS_HAS_FS_DESC | FUNCTIONFS_HAS_HS_DESC | FUNCTIONFS_HAS_SS_DESC));
  EXPECT_EQ(le32(d, 12), 3u);
  EXPECT_EQ(le32(d, 16), 3u);
  EXPECT_EQ(le32(d, 20), 5u);
  // Walk the descriptors: each bLength steps to the next.
  struct Seen { int interfaces = 0, in = 0, out = 0, companions = 0; std::vector<int> packets; };
  std::size_t at = 24;
  const int counts[3] = {3, 3, 5};
  const int packets[3] = {64, 512, 1024};
  for (int speed = 0; speed < 3; ++speed) {
    Seen seen;
    for (int i = 0; i < counts[speed]; ++i) {
      ASSERT_LT(at + 1, d.size());
      const std::uint8_t len = d[at], type = d[at + 1];
      ASSERT_GT(len, 0);
      ASSERT_LE(at + len, d.size());
      if (type == 4) {  // interface
        ASSERT_EQ(len, 9);
        ++seen.interfaces;
        EXPECT_EQ(d[at + 4], 2) << "bNumEndpoints";
        EXPECT_EQ(d[at + 5], kInterfaceClass);
        EXPECT_EQ(d[at + 6], kInterfaceSubClass);
        EXPECT_EQ(d[at + 7], kInterfaceProtocol);
        EXPECT_EQ(d[at + 8], 1) << "iInterface";
      } else if (type == 5) {  // endpoint
        ASSERT_EQ(len, 7);
        EXPECT_EQ(d[at + 3], 2) << "bulk";
        EXPECT_EQ(le16(d, at + 4), packets[speed]);
        if (d[at + 2] & 0x80) {
          ++seen.in;
        } else {
          ++seen.out;
        }
        // The IN endpoint comes first: FunctionFS names it ep1.
        if (seen.in + seen.out == 1) {
          EXPECT_TRUE(d[at + 2] & 0x80);
        }
      } else if (type == 0x30) {  // SuperSpeed companion
        ASSERT_EQ(len, 6);
        EXPECT_EQ(speed, 2);
        EXPECT_EQ(d[at + 2], 4) << "bMaxBurst default";
        ++seen.companions;
      } else {
        FAIL() << "unexpected descriptor type " << int(type);
      }
      at += len;
    }
    EXPECT_EQ(seen.interfaces, 1);
    EXPECT_EQ(seen.in, 1);
    EXPECT_EQ(seen.out, 1);
    EXPECT_EQ(seen.companions, speed == 2 ? 2 : 0);
  }
  EXPECT_EQ(at, d.size()) << "no bytes after the last descriptor";
}

TEST(UsbWire, StringsCarryTheInterfaceName) {
  std::vector<std::uint8_t> s;
  FfsDescriptorOptions o;
  o.interface_name = "depthcue test";
  ASSERT_TRUE(build_ffs_strings(o, &s).is_ok());
  EXPECT_EQ(le32(s, 0), static_cast<std::uint32_t>(FUNCTIONFS_STRINGS_MAGIC));
  EXPECT_EQ(le32(s, 4), s.size());
  EXPECT_EQ(le32(s, 8), 1u);
  EXPECT_EQ(le32(s, 12), 1u);
  EXPECT_EQ(le16(s, 16), 0x0409);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(s.data() + 18)), "depthcue test");
  EXPECT_EQ(s.size(), 18u + o.interface_name.size() + 1);
}

TEST(UsbWire, BadDescriptorOptionsAreRefusedByName) {
  std::vector<std::uint8_t> d{1, 2, 3};
  FfsDescriptorOptions o;
  o.interface_name = "";
  Status s = build_ffs_descriptors(o, &d);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("interface name"), std::string::npos);
  EXPECT_EQ(d.size(), 3u) << "no partial output";
  o.interface_name = "caf\xc3\xa9";
  EXPECT_EQ(build_ffs_strings(o, &d).code(), StatusCode::kInvalidArgument);
  o.interface_name = "ok";
  o.ss_max_burst = 16;
  s = build_ffs_descriptors(o, &d);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("ss_max_burst"), std::string::npos);
}

TEST(UsbWire, GadgetListenAddresses) {
  GadgetOptions o;
  ASSERT_TRUE(parse_gadget_listen("usb", &o).is_ok());
  EXPECT_EQ(o.ffs_dir, kDefaultFfsDir);
  EXPECT_EQ(o.udc, "auto");
  ASSERT_TRUE(parse_gadget_listen("usb:/run/ffs?udc=none", &o).is_ok());
  EXPECT_EQ(o.ffs_dir, "/run/ffs");
  EXPECT_EQ(o.udc, "none");
  ASSERT_TRUE(parse_gadget_listen("usb:?udc=dummy_udc.0&gadget=/cfg/usb_gadget/g", &o).is_ok());
  EXPECT_EQ(o.ffs_dir, "/run/ffs") << "kept from before";
  EXPECT_EQ(o.udc, "dummy_udc.0");
  EXPECT_EQ(o.gadget_dir, "/cfg/usb_gadget/g");
  EXPECT_TRUE(is_gadget_listen("usb"));
  EXPECT_TRUE(is_gadget_listen("usb:/x"));
  EXPECT_FALSE(is_gadget_listen("usb://1209:0001"));
  EXPECT_FALSE(is_gadget_listen("tcp://0.0.0.0:7530"));
  for (const char* bad : {"usb:relative/dir", "usb:/x?udc=", "usb:/x?speed=high", "usb:/x?gadget=rel", "tcp://a:1"}) {
    GadgetOptions keep;
    keep.ffs_dir = "/keep";
    const Status s = parse_gadget_listen(bad, &keep);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << bad;
    EXPECT_EQ(keep.ffs_dir, "/keep") << bad;
  }
  EXPECT_FALSE(is_gadget_listen("usb://x"));
}

TEST(UsbWire, ListenerOnAMissingFunctionFsSaysWhatToRun) {
  GadgetOptions o;
  o.ffs_dir = "/nonexistent/depthcue-ffs";
  Status s;
  auto l = GadgetListener::open(o, &s);
  EXPECT_EQ(l, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("depthcue-usb-gadget.sh setup"), std::string::npos) << s.message();
  o.ffs_dir = "/tmp";
  o.read_buffer_bytes = 1000;
  l = GadgetListener::open(o, &s);
  EXPECT_EQ(l, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("read_buffer_bytes"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace depthcue::usb
