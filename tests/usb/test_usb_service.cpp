// The USB integration's parts that run on any machine (no USB stack needed):
// listen addresses of the service, several listeners at once, a ControlServer fed
// by its own StreamAcceptor, a usb listen address whose FunctionFS is missing, the
// SDK's usb:// addresses and USB discovery with nothing attached, and
// depthcue-ctl's help and USB discovery. The USB path itself runs in the VM
// (vm.depthcued_usb, vm.usb).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "depthcue/device/control_server.h"
#include "depthcue/device/service.h"
#include "depthcue/device/stream_hub.h"
#include "depthcue/capture/test_pattern_source.h"
#include "depthcue/host/device.h"
#include "depthcue/protocol/adapter.h"
#include "depthcue/protocol/tcp.h"

namespace {

using namespace depthcue;
using std::chrono::milliseconds;

std::unique_ptr<device::Service> make_service(const std::string& listen, std::vector<std::string> also,
                                              Status* status) {
  device::ServiceOptions o;
  o.listen = listen;
  o.also_listen = std::move(also);
  o.backend = Backend::kCpu;
  o.discovery_port = -1;
  o.identity.serial = "CAM-USB-TEST";
  capture::TestPatternConfig tp;
  tp.width = 64;
  tp.height = 48;
  tp.fps = 10;
  tp.still = true;
  return device::Service::create(o, std::make_unique<capture::TestPatternSource>(tp), status);
}

TEST(UsbService, ListenAddressesAreCheckedNamingTheFault) {
  EXPECT_TRUE(device::check_listen_address("tcp://127.0.0.1:0").is_ok());
  Status s = device::check_listen_address("usb://serial/X");
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("host's form"), std::string::npos) << s.message();
  s = device::check_listen_address("udp://x:1");
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("udp://x:1"), std::string::npos) << s.message();
  EXPECT_TRUE(device::is_usb_listen_address("usb"));
  EXPECT_TRUE(device::is_usb_listen_address("usb:/dev/usb-ffs/depthcue?udc=none"));
  EXPECT_FALSE(device::is_usb_listen_address("usb://1209:0001"));
  EXPECT_FALSE(device::is_usb_listen_address("usbx"));
  if (device::built_with_usb()) {
    EXPECT_TRUE(device::check_listen_address("usb").is_ok());
    EXPECT_TRUE(device::check_listen_address("usb:/dev/usb-ffs/depthcue?udc=dummy_udc.0").is_ok());
    s = device::check_listen_address("usb:relative/dir");
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(s.message().find("absolute"), std::string::npos) << s.message();
    s = device::check_listen_address("usb:/x?colour=red");
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(s.message().find("colour"), std::string::npos) << s.message();
  } else {
    s = device::check_listen_address("usb");
    EXPECT_EQ(s.code(), StatusCode::kUnavailable);
    EXPECT_NE(s.message().find("without USB support"), std::string::npos) << s.message();
  }
}

TEST(UsbService, AUsbListenerWithoutItsFunctionFsFailsTheStartAndClosesTheOthers) {
  Status s;
  std::uint16_t port = 0;
  {
    auto l = protocol::TcpListener::listen({"127.0.0.1", 0}, &s);
    ASSERT_NE(l, nullptr) << s.to_string();
    port = l->local_endpoint().port;  // free a moment ago: the service's TCP listener takes it
  }
  auto svc = make_service("tcp://127.0.0.1:" + std::to_string(port), {"usb:/nonexistent/usb-ffs?udc=none"}, &s);
  ASSERT_NE(svc, nullptr) << s.to_string();
  s = svc->start();
  ASSERT_FALSE(s.is_ok());
  if (device::built_with_usb()) {
    EXPECT_EQ(s.code(), StatusCode::kNotFound) << s.to_string();
    EXPECT_NE(s.message().find("/nonexistent/usb-ffs"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("depthcue-usb-gadget.sh setup"), std::string::npos) << s.message();
  } else {
    EXPECT_EQ(s.code(), StatusCode::kUnavailable) << s.to_string();
  }
  EXPECT_TRUE(svc->control_uris().empty());
  auto c = protocol::TcpStream::connect({"127.0.0.1", port}, milliseconds(1000), &s);
  EXPECT_EQ(c, nullptr) << "the TCP listener opened before the failure is closed again";
}

TEST(UsbService, EveryListenAddressIsServedAndClientsSeeOneDevice) {
  Status s;
  auto svc = make_service("tcp://127.0.0.1:0", {"tcp://127.0.0.1:0"}, &s);
  ASSERT_NE(svc, nullptr) << s.to_string();
  ASSERT_TRUE(svc->start().is_ok());
  ASSERT_EQ(svc->control_uris().size(), 2u);
  ASSERT_EQ(svc->listeners().size(), 2u);
  EXPECT_EQ(svc->control_uris()[0], svc->endpoint().uri()) << "endpoint() is the first TCP listener";
  EXPECT_NE(svc->control_uris()[0], svc->control_uris()[1]);
  host::ConnectOptions co;
  co.reconnect = false;
  auto a = host::Device::connect(svc->control_uris()[0], co, &s);
  ASSERT_NE(a, nullptr) << s.to_string();
  auto b = host::Device::connect(svc->control_uris()[1], co, &s);
  ASSERT_NE(b, nullptr) << s.to_string();
  EXPECT_EQ(a->info().identity.serial, "CAM-USB-TEST");
  EXPECT_EQ(b->info().identity.serial, "CAM-USB-TEST");
  std::uint64_t gen = 0;
  ASSERT_TRUE(a->set({"focus.distance_m=4"}, &gen).is_ok());
  protocol::DeviceConfig c;
  std::uint64_t gen_b = 0;
  ASSERT_TRUE(b->get_config(&c, &gen_b).is_ok());
  EXPECT_EQ(gen_b, gen) << "one configuration behind both listeners";
  EXPECT_FLOAT_EQ(c.params.focus_distance_m, 4.0f);
  protocol::Statistics st;
  ASSERT_TRUE(b->get_statistics(&st).is_ok());
  EXPECT_EQ(st.connections.size(), 2u) << "both clients counted by one server";
  svc->stop();
}

// A stream acceptor of the test's own: connections come from a TCP listener
// the test made, through ControlServer::start(StreamAcceptor) (the path a USB
// function takes).
class CountingAcceptor final : public device::StreamAcceptor {
 public:
  explicit CountingAcceptor(std::unique_ptr<protocol::TcpListener> l) : l_(std::move(l)) {}
  std::unique_ptr<protocol::ByteStream> accept(milliseconds timeout, Status* status) override {
    auto s = l_->accept(timeout, status);
    if (s) ++accepted;
    return s;
  }
  void shutdown() override { l_->shutdown(); }
  std::string describe() const override { return "counting " + l_->local_endpoint().uri(); }
  std::atomic<int> accepted{0};

 private:
  std::unique_ptr<protocol::TcpListener> l_;
};

class InfoHandler final : public device::RequestHandler {
 public:
  void handle(const v1::Request& req, device::Connection&, v1::Response* resp) override {
    if (req.has_get_info()) {
      protocol::DeviceInfo i;
      i.identity.serial = "ACCEPTOR-1";
      protocol::to_proto(i, resp->mutable_get_info());
    }
    protocol::to_proto(protocol::to_result(Status::ok()), resp->mutable_result());
  }
};

TEST(UsbService, AControlServerServesConnectionsFromAnyStreamAcceptor) {
  device::StreamHub hub;
  InfoHandler handler;
  device::HandshakeInfo hs;
  hs.identity.serial = "ACCEPTOR-1";
  // An acceptor of its own is not known to be loopback-only: open it explicitly.
  device::ServerOptions so;
  so.access = device::AccessPolicy::kOpen;
  device::ControlServer server(so, hub, handler, hs);
  Status s;
  auto l = protocol::TcpListener::listen({"127.0.0.1", 0}, &s);
  ASSERT_NE(l, nullptr) << s.to_string();
  const std::string uri = l->local_endpoint().uri();
  auto acceptor = std::make_unique<CountingAcceptor>(std::move(l));
  CountingAcceptor* raw = acceptor.get();
  ASSERT_TRUE(server.start(std::move(acceptor)).is_ok());
  EXPECT_EQ(server.endpoint().port, 0) << "no TCP listener of the server's own";
  ASSERT_EQ(server.listeners().size(), 1u);
  EXPECT_EQ(server.listeners()[0], "counting " + uri);
  EXPECT_EQ(server.start(nullptr).code(), StatusCode::kInvalidArgument);
  host::ConnectOptions co;
  co.reconnect = false;
  auto dev = host::Device::connect(uri, co, &s);
  ASSERT_NE(dev, nullptr) << s.to_string();
  EXPECT_EQ(dev->info().identity.serial, "ACCEPTOR-1");
  EXPECT_EQ(raw->accepted.load(), 1);
  EXPECT_EQ(server.connection_count(), 1u);
  server.stop();  // shuts the acceptor down and destroys it
  EXPECT_EQ(server.start(protocol::TcpEndpoint{"127.0.0.1", 0}).code(), StatusCode::kFailedPrecondition);
}

TEST(UsbSdk, UsbAddressesAreParsedAndAMissingDeviceIsNamed) {
  Status s;
  auto dev = host::Device::connect("usb://zz:1", {}, &s);
  EXPECT_EQ(dev, nullptr);
#if defined(DEPTHCUE_TEST_SDK_USB)
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.to_string();
  EXPECT_NE(s.message().find("usb://zz:1"), std::string::npos) << s.message();
  host::ConnectOptions co;
  co.connect_timeout = milliseconds(500);
  dev = host::Device::connect("usb://serial/NO-SUCH-CAMERA", co, &s);
  EXPECT_EQ(dev, nullptr);
  // No USB here: not found (or, where libusb cannot start at all, unavailable).
  EXPECT_TRUE(s.code() == StatusCode::kNotFound || s.code() == StatusCode::kUnavailable ||
              s.code() == StatusCode::kInternal)
      << s.to_string();
  EXPECT_NE(s.message().find("NO-SUCH-CAMERA"), std::string::npos) << s.message();
#else
  EXPECT_EQ(s.code(), StatusCode::kUnavailable) << s.to_string();
  EXPECT_NE(s.message().find("without USB support"), std::string::npos) << s.message();
#endif
  dev = host::Device::connect("ftp://x", {}, &s);
  EXPECT_EQ(dev, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("usb://serial/SERIAL"), std::string::npos) << "names the forms: " << s.message();
}

TEST(UsbSdk, DiscoveryAndTheWatcherWorkWithNothingAttached) {
  std::vector<host::UsbCamera> cams;
  Status s = host::list_usb_cameras(&cams);
#if defined(DEPTHCUE_TEST_SDK_USB)
  if (!s.is_ok()) GTEST_SKIP() << "libusb cannot start on this machine: " << s.to_string();
  for (const auto& c : cams) EXPECT_EQ(c.uri.rfind("usb://", 0), 0u) << c.uri;
  auto w = host::UsbCameraWatcher::start(nullptr, true, &s);
  EXPECT_EQ(w, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  w = host::UsbCameraWatcher::start([](host::UsbCameraEventKind, const host::UsbCamera&) {}, true, &s);
  if (!w) {
    EXPECT_EQ(s.code(), StatusCode::kUnavailable) << s.to_string();  // a libusb without hotplug
  }
  w.reset();  // stops at once
#else
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
#endif
  EXPECT_STREQ(host::to_string(host::UsbCameraEventKind::kLeft), "left");
}

#if defined(DEPTHCUE_CTL_PATH)
std::string run_ctl(const std::string& args, int* rc) {
  const std::string cmd = std::string(DEPTHCUE_CTL_PATH) + " " + args + " 2>&1";
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return out;
  std::array<char, 512> buf{};
  while (std::fgets(buf.data(), buf.size(), p)) out += buf.data();
  const int st = ::pclose(p);
  *rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

TEST(UsbCtl, HelpNamesTheUsbFormsAndDiscoverListsUsbCameras) {
  int rc = -1;
  std::string out = run_ctl("--help", &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("usb://VID:PID"), std::string::npos) << out;
  EXPECT_NE(out.find("usb://serial/SERIAL"), std::string::npos) << out;
  out = run_ctl("discover --usb --json", &rc);
  if (rc != 0) GTEST_SKIP() << "no USB discovery on this machine: " << out;
  EXPECT_NE(out.find("\"usb_devices\""), std::string::npos) << out;
#if defined(DEPTHCUE_TEST_SDK_USB)
  out = run_ctl("--device usb://zz:1 info", &rc);
  EXPECT_EQ(rc, 2) << "a bad address is a usage error: " << out;
  EXPECT_NE(out.find("usb://zz:1"), std::string::npos) << out;
#endif
}
#endif

}  // namespace
