// usb:// addresses (host/usb/host_uri.h): every form, the canonical text, and
// the errors, which name the text and what is wrong.
#include <gtest/gtest.h>

#include "depthcue/usb/host_uri.h"

namespace depthcue::usb {
namespace {

TEST(UsbUri, VidPidInHexWithOrWithoutPrefixAndCase) {
  UsbAddress a;
  ASSERT_TRUE(parse_usb_uri("usb://1209:0001", &a).is_ok());
  EXPECT_EQ(a.kind, UsbAddress::Kind::kVidPid);
  EXPECT_EQ(a.vendor_id, 0x1209);
  EXPECT_EQ(a.product_id, 0x0001);
  ASSERT_TRUE(parse_usb_uri("usb://0xABCD:0Xef", &a).is_ok());
  EXPECT_EQ(a.vendor_id, 0xabcd);
  EXPECT_EQ(a.product_id, 0x00ef);
  EXPECT_EQ(a.uri(), "usb://abcd:00ef");
  ASSERT_TRUE(parse_usb_uri("usb://1:2", &a).is_ok());
  EXPECT_EQ(a.uri(), "usb://0001:0002");
}

TEST(UsbUri, SerialWithEscapes) {
  UsbAddress a;
  ASSERT_TRUE(parse_usb_uri("usb://serial/SIM-0042", &a).is_ok());
  EXPECT_EQ(a.kind, UsbAddress::Kind::kSerial);
  EXPECT_EQ(a.serial, "SIM-0042");
  EXPECT_EQ(a.uri(), "usb://serial/SIM-0042");
  ASSERT_TRUE(parse_usb_uri("usb://serial/a%20b%2Fc:d", &a).is_ok());
  EXPECT_EQ(a.serial, "a b/c:d");
  EXPECT_EQ(a.uri(), "usb://serial/a%20b%2Fc%3Ad");
  UsbAddress back;
  ASSERT_TRUE(parse_usb_uri(a.uri(), &back).is_ok());
  EXPECT_EQ(back.serial, a.serial);
  // A serial may contain a slash when written as is (everything after serial/).
  ASSERT_TRUE(parse_usb_uri("usb://serial/x/y", &a).is_ok());
  EXPECT_EQ(a.serial, "x/y");
}

void expect_bad(const std::string& uri, const std::string& says) {
  UsbAddress a;
  a.vendor_id = 0x7777;
  const Status s = parse_usb_uri(uri, &a);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << uri;
  EXPECT_NE(s.message().find(says), std::string::npos) << uri << ": " << s.message();
  EXPECT_NE(s.message().find(uri), std::string::npos) << "the message names the text: " << s.message();
  EXPECT_EQ(a.vendor_id, 0x7777) << "a refused address leaves the output alone";
}

TEST(UsbUri, RefusesWhatIsNotAnAddress) {
  expect_bad("tcp://1.2.3.4:7530", "does not start with usb://");
  expect_bad("usb://", "names no device");
  expect_bad("usb://1209", "neither usb://VID:PID nor usb://serial/SERIAL");
  expect_bad("usb://1209:0001/extra", "neither");
  expect_bad("usb://12345:0001", "1 to 4 hex digits");
  expect_bad("usb://:0001", "1 to 4 hex digits");
  expect_bad("usb://1209:", "1 to 4 hex digits");
  expect_bad("usb://12g9:0001", "not hexadecimal");
  expect_bad("usb://0:1", "vendor id 0000");
  expect_bad("usb://serial/", "serial number is empty");
  expect_bad("usb://serial/ab%2", "two hex digits");
  expect_bad("usb://serial/ab%zz", "two hex digits");
  expect_bad("usb://serial/a%0Ab", "control character");
  expect_bad("usb://serial/" + std::string(127, 'x'), "longer than 126");
}

TEST(UsbUri, SchemeTest) {
  EXPECT_TRUE(is_usb_uri("usb://1209:0001"));
  EXPECT_TRUE(is_usb_uri("usb://"));
  EXPECT_FALSE(is_usb_uri("usb:1209:0001"));
  EXPECT_FALSE(is_usb_uri("tcp://host:1"));
  EXPECT_FALSE(is_usb_uri(""));
}

}  // namespace
}  // namespace depthcue::usb
