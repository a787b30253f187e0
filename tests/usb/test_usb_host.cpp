// The host side's errors where no depthcue device is attached (any machine: the
// transfers themselves are tested in the VM, test_usb_vm.cpp).
#include <gtest/gtest.h>

#include "depthcue/usb/host_devices.h"
#include "depthcue/usb/host_stream.h"

namespace depthcue::usb {
namespace {

using namespace std::chrono_literals;

TEST(UsbHost, ConnectingToAnAbsentDeviceNamesItAndWhatIsAttached) {
  UsbAddress a;
  ASSERT_TRUE(parse_usb_uri("usb://serial/NOT-ATTACHED-7", &a).is_ok());
  Status s;
  auto stream = UsbHostStream::connect(a, 500ms, &s);
  EXPECT_EQ(stream, nullptr);
  if (s.code() == StatusCode::kUnavailable) GTEST_SKIP() << "no libusb here: " << s.message();
  EXPECT_EQ(s.code(), StatusCode::kNotFound) << s.to_string();
  EXPECT_NE(s.message().find("usb://serial/NOT-ATTACHED-7"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("depthcue"), std::string::npos) << s.message();
}

TEST(UsbHost, BadTransferOptionsAreRefusedByName) {
  UsbAddress a;
  ASSERT_TRUE(parse_usb_uri("usb://1209:0001", &a).is_ok());
  UsbHostOptions o;
  o.in_transfer_bytes = 1000;
  Status s;
  EXPECT_EQ(UsbHostStream::connect(a, 100ms, &s, o), nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("in_transfer_bytes"), std::string::npos) << s.message();
  o = {};
  o.out_transfers = 0;
  EXPECT_EQ(UsbHostStream::connect(a, 100ms, &s, o), nullptr);
  EXPECT_NE(s.message().find("out_transfers"), std::string::npos) << s.message();
}

TEST(UsbHost, ListingAndMonitoringWorkWithNothingAttached) {
  std::vector<UsbDeviceInfo> all{UsbDeviceInfo{}};
  Status s = list_usb_devices(&all);
  if (s.code() == StatusCode::kUnavailable) GTEST_SKIP() << "no libusb here: " << s.message();
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  for (const auto& d : all) EXPECT_GE(d.interface_number, 0) << "only depthcue devices are listed";
  auto monitor = UsbDeviceMonitor::start([](const UsbDeviceEvent&) {}, true, &s);
  if (!monitor) {
    EXPECT_EQ(s.code(), StatusCode::kUnavailable) << s.to_string();
    return;
  }
  if (all.empty()) {
    EXPECT_TRUE(monitor->present().empty());
  }
  monitor.reset();  // stops without hanging
}

TEST(UsbHost, DeviceInfoAddressesAndMatching) {
  UsbDeviceInfo d;
  d.vendor_id = 0x1209;
  d.product_id = 0x0001;
  EXPECT_EQ(d.uri(), "usb://1209:0001") << "no serial: the VID:PID form";
  d.serial = "CAM 1";
  EXPECT_EQ(d.uri(), "usb://serial/CAM%201");
  UsbAddress a;
  ASSERT_TRUE(parse_usb_uri(d.uri(), &a).is_ok());
  EXPECT_TRUE(d.matches(a));
  ASSERT_TRUE(parse_usb_uri("usb://1209:0001", &a).is_ok());
  EXPECT_TRUE(d.matches(a));
  ASSERT_TRUE(parse_usb_uri("usb://1209:0002", &a).is_ok());
  EXPECT_FALSE(d.matches(a));
  ASSERT_TRUE(parse_usb_uri("usb://serial/CAM", &a).is_ok());
  EXPECT_FALSE(d.matches(a)) << "serials match whole";
  d.accessible = false;
  d.open_error = "no permission";
  EXPECT_NE(d.describe().find("no permission"), std::string::npos) << d.describe();
}

}  // namespace
}  // namespace depthcue::usb
