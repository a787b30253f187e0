// The USB transport through a real USB stack: the FunctionFS gadget
// (GadgetListener) behind dummy_hcd, and the host side (UsbHostStream, libusb) in
// the same VM (tests/vm). Run by the CTest tests vm.usb and vm.usb_super (in_vm.sh);
// outside the VM every test skips.
//
// Each test binds the gadget (the listener's open) and unbinds it (its close), so
// each starts from a fresh enumeration. Throughput is printed and written to
// $DCVM_OUT/usb_throughput.txt, never asserted (under emulation it is indicative).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <mutex>
#include <random>
#include <thread>
#include <vector>

#include "depthcue/protocol/framing.h"
#include "depthcue/protocol/tcp.h"
#include "depthcue/usb/gadget_listener.h"
#include "depthcue/usb/host_devices.h"
#include "depthcue/usb/host_stream.h"
#include "vm_usb_util.h"

namespace depthcue::usb {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using protocol::MessageType;
using protocol::RecordHeader;
using protocol::RecordReader;
using protocol::RecordWriter;
using std::chrono::milliseconds;

bool super_speed() {
  const char* s = std::getenv("DCUSB_SPEED");
  return s && std::string(s) == "super";
}

GadgetOptions test_options() {
  GadgetOptions o;
  o.ffs_dir = vmtest::kFfsDir;
  o.serial = vmtest::kSerial;  // the script set another one: the listener's wins
  return o;
}

class UsbVm : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::string why;
    if (!vmtest::usb_vm_ready(&why)) return;
    setup_rc_ = vmtest::gadget_script("setup", "--serial SET-BY-SCRIPT --vid 0x1209 --pid 0x0001", &setup_out_);
  }
  static void TearDownTestSuite() {
    std::string why, out;
    if (vmtest::usb_vm_ready(&why)) (void)vmtest::gadget_script("teardown", "", &out);
  }
  void SetUp() override {
    std::string why;
    if (!vmtest::usb_vm_ready(&why)) GTEST_SKIP() << why;
    ASSERT_EQ(setup_rc_, 0) << setup_out_;
    open_listener(test_options());
  }
  void TearDown() override { close_listener(); }

  void open_listener(const GadgetOptions& o) {
    Status s;
    listener_ = GadgetListener::open(o, &s);
    ASSERT_NE(listener_, nullptr) << s.to_string();
    s = vmtest::wait_for_device(vmtest::serial_address(), 20s, &info_);
    ASSERT_TRUE(s.is_ok()) << s.to_string() << " (UDC: '" << vmtest::read_udc() << "')";
  }
  void close_listener() {
    if (!listener_) return;
    listener_.reset();
    Status s = vmtest::wait_gone(vmtest::serial_address(), 10s);
    EXPECT_TRUE(s.is_ok()) << s.to_string();
  }
  std::unique_ptr<UsbHostStream> connect(const std::string& uri = "usb://serial/DCUSB-VM-0001",
                                         const UsbHostOptions& o = {}) {
    UsbAddress a;
    Status s = parse_usb_uri(uri, &a);
    EXPECT_TRUE(s.is_ok()) << s.to_string();
    auto stream = UsbHostStream::connect(a, 5000ms, &s, o);
    EXPECT_NE(stream, nullptr) << s.to_string();
    return stream;
  }
  std::unique_ptr<protocol::ByteStream> accept() {
    Status s;
    auto stream = listener_->accept(10000ms, &s);
    EXPECT_NE(stream, nullptr) << s.to_string();
    return stream;
  }

  static inline int setup_rc_ = -1;
  static inline std::string setup_out_;
  std::unique_ptr<GadgetListener> listener_;
  UsbDeviceInfo info_;
};

/// Device side: echoes every record of every session.
class DeviceEcho {
 public:
  explicit DeviceEcho(GadgetListener& l) : l_(l), t_([this] { run(); }) {}
  ~DeviceEcho() {
    stop_.store(true);
    t_.join();
  }
  int sessions() const { return sessions_.load(); }
  int ends() const { return ends_.load(); }

 private:
  void run() {
    while (!stop_.load()) {
      Status s;
      auto stream = l_.accept(200ms, &s);
      if (!stream) continue;
      ++sessions_;
      serve(*stream);
    }
  }
  void serve(protocol::ByteStream& stream) {
    RecordReader r(stream, {});
    RecordWriter w(stream, {});
    std::vector<std::uint8_t> payload;
    while (!stop_.load()) {
      RecordHeader h;
      bool closed = false;
      const std::uint64_t before = r.bytes_read();
      Status s = r.read_header(&h, 200ms, &closed, 10000ms);
      if (s.code() == StatusCode::kTimeout && r.bytes_read() == before) continue;  // idle
      if (closed || !s.is_ok()) break;
      std::string msg;
      payload.resize(h.payload_bytes);
      if (!r.read_message(h, &msg, 10000ms).is_ok() || !r.read_payload(h, payload.data(), 10000ms).is_ok()) break;
      if (!w.write(h.type, msg, payload.data(), payload.size(), 10000ms).is_ok()) break;
    }
    ++ends_;
  }
  GadgetListener& l_;
  std::atomic<bool> stop_{false};
  std::atomic<int> sessions_{0}, ends_{0};
  std::thread t_;
};

/// Runs `f` when it goes out of scope (joins a test's threads on every path,
/// failed assertions included).
struct AtExit {
  std::function<void()> f;
  ~AtExit() { f(); }
};

Status read_record(RecordReader& r, RecordHeader* h, std::string* msg, std::vector<std::uint8_t>* payload,
                   bool* closed, milliseconds timeout = 10000ms) {
  Status s = r.read_header(h, timeout, closed);
  if (!s.is_ok() || *closed) return s;
  s = r.read_message(*h, msg, timeout);
  if (!s.is_ok()) return s;
  payload->resize(h->payload_bytes);
  return r.read_payload(*h, payload->data(), timeout);
}

void append_result(const std::string& line) {
  std::printf("%s\n", line.c_str());
  if (const char* out = std::getenv("DCVM_OUT")) {
    std::ofstream f(std::string(out) + "/usb_throughput.txt", std::ios::app);
    f << line << "\n";
  }
}

// ---------------------------------------------------------------------------
TEST_F(UsbVm, EnumeratesWithItsDescriptorsAndOpensByEitherAddress) {
  EXPECT_EQ(info_.vendor_id, 0x1209);
  EXPECT_EQ(info_.product_id, 0x0001);
  EXPECT_EQ(info_.serial, vmtest::kSerial) << "the listener wrote its serial over the script's";
  EXPECT_EQ(info_.manufacturer, "depthcue");
  EXPECT_EQ(info_.speed, super_speed() ? "super" : "high");
  EXPECT_EQ(info_.max_packet, super_speed() ? 1024 : 512);
  EXPECT_EQ(info_.interface_number, 0);
  EXPECT_TRUE(info_.endpoint_in & 0x80);
  EXPECT_FALSE(info_.endpoint_out & 0x80);
  EXPECT_TRUE(info_.accessible) << info_.open_error;
  EXPECT_EQ(listener_->link_state(), LinkState::kConfigured);
  EXPECT_EQ(listener_->statistics().max_packet, super_speed() ? 1024 : 512);
  EXPECT_EQ(listener_->bound_udc(), vmtest::first_udc());

  DeviceEcho echo(*listener_);
  std::uint32_t last_session = 0;
  for (const char* uri : {"usb://1209:0001", "usb://serial/DCUSB-VM-0001"}) {
    auto host = connect(uri);
    ASSERT_NE(host, nullptr);
    EXPECT_GT(host->statistics().session_id, last_session);
    last_session = host->statistics().session_id;
    EXPECT_NE(host->peer().find("session"), std::string::npos) << host->peer();
    RecordWriter w(*host, {});
    RecordReader r(*host, {});
    ASSERT_TRUE(w.write(MessageType::kHeartbeat, uri, nullptr, 0, 5000ms).is_ok());
    RecordHeader h;
    std::string msg;
    std::vector<std::uint8_t> p;
    bool closed = false;
    Status s = read_record(r, &h, &msg, &p, &closed);
    ASSERT_TRUE(s.is_ok()) << s.to_string();
    ASSERT_FALSE(closed);
    EXPECT_EQ(msg, uri);
  }
  // A device that is not there is named in the error, with what is attached.
  UsbAddress none;
  ASSERT_TRUE(parse_usb_uri("usb://serial/NO-SUCH-CAMERA", &none).is_ok());
  Status s;
  EXPECT_EQ(UsbHostStream::connect(none, 2000ms, &s), nullptr);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("NO-SUCH-CAMERA"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(vmtest::kSerial), std::string::npos) << "lists what is attached: " << s.message();
}

TEST_F(UsbVm, EchoesRecordsOfEverySizeAroundPacketBoundaries) {
  DeviceEcho echo(*listener_);
  auto host = connect();
  ASSERT_NE(host, nullptr);
  RecordWriter w(*host, {});
  RecordReader r(*host, {});
  const GadgetStatistics before_dev = listener_->statistics();
  // Record sizes (16-byte header + payload) on, just below and just above every
  // packet size, and several transfer sizes.
  std::vector<std::size_t> totals = {16, 17, 63, 64, 65, 511, 512, 513, 1023, 1024, 1025, 4096, 16384,
                                     65535, 65536, 65537, 131072, 200000, (1u << 20) + 16};
  std::mt19937 rng(7);
  for (std::size_t total : totals) {
    const std::size_t n = total - protocol::kRecordHeaderBytes;
    std::vector<std::uint8_t> sent(n);
    for (auto& b : sent) b = static_cast<std::uint8_t>(rng());
    const MessageType t = n == 0 ? MessageType::kHeartbeat : MessageType::kFrameData;
    Status s = w.write(t, "", sent.data(), n, 10000ms);
    ASSERT_TRUE(s.is_ok()) << total << ": " << s.to_string();
    RecordHeader h;
    std::string msg;
    std::vector<std::uint8_t> got;
    bool closed = false;
    s = read_record(r, &h, &msg, &got, &closed);
    ASSERT_TRUE(s.is_ok()) << "record of " << total << " bytes: " << s.to_string();
    ASSERT_FALSE(closed);
    EXPECT_EQ(h.type, t);
    ASSERT_EQ(got.size(), n);
    EXPECT_TRUE(got == sent) << "record of " << total << " bytes came back different";
  }
  const GadgetStatistics dev = listener_->statistics();
  const UsbHostStatistics hs = host->statistics();
  // Aligned records were followed by zero-length packets, and the host skipped them.
  EXPECT_GT(dev.zero_length_packets, before_dev.zero_length_packets);
  EXPECT_GT(hs.zero_length_in, 0u);
  EXPECT_EQ(hs.bytes_in, hs.bytes_out) << "an echo: as many bytes back as out";
  std::printf("zero-length packets: device wrote %llu, host skipped %llu\n",
              static_cast<unsigned long long>(dev.zero_length_packets - before_dev.zero_length_packets),
              static_cast<unsigned long long>(hs.zero_length_in));
}

TEST_F(UsbVm, DeviceShutdownDeliversItsLastBytesThenEndOfStream) {
  auto host = connect();
  ASSERT_NE(host, nullptr);
  auto dev = accept();
  ASSERT_NE(dev, nullptr);
  {
    RecordWriter dw(*dev, {});
    std::vector<std::uint8_t> tail(100000, 0x5a);
    ASSERT_TRUE(dw.write(MessageType::kGoodbye, "bye", nullptr, 0, 5000ms).is_ok());
    ASSERT_TRUE(dw.write(MessageType::kFrameData, "", tail.data(), tail.size(), 5000ms).is_ok());
    dev->shutdown();  // at once: the bytes are still queued
    std::size_t got = 0;
    char b;
    EXPECT_EQ(dev->read_some(&b, 1, 100ms, &got).code(), StatusCode::kIoError) << "shut down: reads fail at once";
    dev.reset();
  }
  RecordReader r(*host, {});
  RecordHeader h;
  std::string msg;
  std::vector<std::uint8_t> p;
  bool closed = false;
  Status s = read_record(r, &h, &msg, &p, &closed);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(msg, "bye");
  s = read_record(r, &h, &msg, &p, &closed);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(p.size(), 100000u);
  s = r.read_header(&h, 10000ms, &closed);
  EXPECT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_TRUE(closed) << "the halted endpoints read as the end of the stream";
  const protocol::ConstBuffer one{"x", 1};
  EXPECT_EQ(host->write_all(&one, 1, 1000ms).code(), StatusCode::kIoError);
  host.reset();
  // The halts are cleared by the next session.
  DeviceEcho echo(*listener_);
  auto again = connect();
  ASSERT_NE(again, nullptr);
  RecordWriter w(*again, {});
  RecordReader r2(*again, {});
  ASSERT_TRUE(w.write(MessageType::kHeartbeat, "again", nullptr, 0, 5000ms).is_ok());
  s = read_record(r2, &h, &msg, &p, &closed);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(msg, "again");
}

TEST_F(UsbVm, HostCloseIsTheEndOfStreamOnTheDevice) {
  auto host = connect();
  ASSERT_NE(host, nullptr);
  auto dev = accept();
  ASSERT_NE(dev, nullptr);
  {
    RecordWriter w(*host, {});
    ASSERT_TRUE(w.write(MessageType::kGoodbye, "client closing", nullptr, 0, 5000ms).is_ok());
  }
  host.reset();  // linger, CLOSE_SESSION, release
  RecordReader r(*dev, {});
  RecordHeader h;
  std::string msg;
  std::vector<std::uint8_t> p;
  bool closed = false;
  Status s = read_record(r, &h, &msg, &p, &closed);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(msg, "client closing");
  s = r.read_header(&h, 5000ms, &closed);
  EXPECT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_TRUE(closed);
  const protocol::ConstBuffer one{"x", 1};
  Status ws = dev->write_all(&one, 1, 1000ms);
  EXPECT_EQ(ws.code(), StatusCode::kIoError);
  EXPECT_NE(ws.message().find("host closed"), std::string::npos) << ws.message();
}

TEST_F(UsbVm, SecondHostProcessIsRefusedWhileOneHoldsTheDevice) {
  DeviceEcho echo(*listener_);
  const std::string probe = vmtest::sibling("depthcue_usb_probe");
  auto host = connect();
  ASSERT_NE(host, nullptr);
  vmtest::ProcessResult r = vmtest::run_process({probe, "echo", "usb://serial/DCUSB-VM-0001"}, 20s);
  EXPECT_EQ(r.exit_code, 10 + static_cast<int>(StatusCode::kUnavailable)) << r.output;
  EXPECT_NE(r.output.find("in use by another host process"), std::string::npos) << r.output;
  // The first one is unaffected.
  {
    RecordWriter w(*host, {});
    RecordReader rr(*host, {});
    ASSERT_TRUE(w.write(MessageType::kHeartbeat, "still mine", nullptr, 0, 5000ms).is_ok());
    RecordHeader h;
    std::string msg;
    std::vector<std::uint8_t> p;
    bool closed = false;
    Status s = read_record(rr, &h, &msg, &p, &closed);
    ASSERT_TRUE(s.is_ok()) << s.to_string();
    EXPECT_EQ(msg, "still mine");
  }
  host.reset();
  r = vmtest::run_process({probe, "echo", "usb://serial/DCUSB-VM-0001"}, 20s);
  EXPECT_EQ(r.exit_code, 0) << "once the first host is gone the second is served: " << r.output;
  EXPECT_NE(r.output.find("echo ok"), std::string::npos) << r.output;
}

TEST_F(UsbVm, NewSessionNeverSeesBytesOfAnAbandonedOne) {
  // Session 1: a host process that dies while the device has bytes queued for it.
  std::atomic<bool> writer_done{false};
  std::string writer_error;
  std::thread writer([&] {
    auto dev = accept();
    if (!dev) return;
    RecordWriter w(*dev, {});
    std::vector<std::uint8_t> chunk(60000, 0xee);
    for (;;) {
      Status s = w.write(MessageType::kFrameData, "", chunk.data(), chunk.size(), 20000ms);
      if (!s.is_ok()) {
        writer_error = s.message();
        break;
      }
    }
    writer_done.store(true);
  });
  AtExit join_writer{[&] {
    if (writer.joinable()) writer.join();
  }};
  vmtest::ProcessResult r =
      vmtest::run_process({vmtest::sibling("depthcue_usb_probe"), "hold-and-die", "usb://serial/DCUSB-VM-0001"}, 20s);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Session 2, from this process: the device drops the old queue.
  auto host = connect();
  ASSERT_NE(host, nullptr);
  writer.join();
  ASSERT_TRUE(writer_done.load());
  EXPECT_NE(writer_error.find("replaced by a new session"), std::string::npos) << writer_error;
  auto dev = accept();
  ASSERT_NE(dev, nullptr);
  RecordWriter dw(*dev, {});
  ASSERT_TRUE(dw.write(MessageType::kHeartbeat, "fresh", nullptr, 0, 5000ms).is_ok());
  RecordReader hr(*host, {});
  RecordHeader h;
  std::string msg;
  std::vector<std::uint8_t> p;
  bool closed = false;
  Status s = read_record(hr, &h, &msg, &p, &closed);
  ASSERT_TRUE(s.is_ok()) << "the first bytes of the new session are a whole record: " << s.to_string();
  EXPECT_EQ(h.type, MessageType::kHeartbeat);
  EXPECT_EQ(msg, "fresh");
}

TEST_F(UsbVm, ASessionStartsCleanAfterAHostProcessDiesWhileTheDeviceKeepsWriting) {
  // The case vm.depthcued_usb met: a host process dies with transfers in flight
  // while the device goes on writing small records (heartbeats) to it. Those
  // bytes must not reach the next session (wire version 2: the session marker).
  std::atomic<bool> stop{false};
  std::string writer_error;
  std::thread writer([&] {
    auto dev = accept();
    if (!dev) return;
    RecordWriter w(*dev, {});
    for (int i = 0; !stop.load(); ++i) {
      Status s = w.write(MessageType::kHeartbeat, "stale " + std::to_string(i), nullptr, 0, 20000ms);
      if (!s.is_ok()) {
        writer_error = s.message();
        return;
      }
      std::this_thread::sleep_for(20ms);
    }
  });
  AtExit join_writer{[&] {
    stop.store(true);
    if (writer.joinable()) writer.join();
  }};
  vmtest::ProcessResult r =
      vmtest::run_process({vmtest::sibling("depthcue_usb_probe"), "hold-and-die", "usb://serial/DCUSB-VM-0001"}, 20s);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::this_thread::sleep_for(150ms);  // the device writes on into the dead process's pipe
  auto host = connect();
  ASSERT_NE(host, nullptr);
  writer.join();
  EXPECT_NE(writer_error.find("replaced by a new session"), std::string::npos) << writer_error;
  auto dev = accept();
  ASSERT_NE(dev, nullptr);
  RecordWriter dw(*dev, {});
  ASSERT_TRUE(dw.write(MessageType::kHeartbeat, "fresh", nullptr, 0, 5000ms).is_ok());
  RecordReader hr(*host, {});
  RecordHeader h;
  std::string msg;
  std::vector<std::uint8_t> p;
  bool closed = false;
  Status s = read_record(hr, &h, &msg, &p, &closed);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  EXPECT_EQ(msg, "fresh") << "the first record of the new session";
  std::printf("[ info     ] bytes of the dead session dropped before the marker: %llu\n",
              static_cast<unsigned long long>(host->statistics().stale_bytes_dropped));
}

TEST_F(UsbVm, UnplugAndReplugMidStreamThenTheStreamResumes) {
  std::mutex mu;
  std::vector<UsbDeviceEvent> events;
  Status ms;
  auto monitor = UsbDeviceMonitor::start(
      [&](const UsbDeviceEvent& e) {
        std::lock_guard<std::mutex> lock(mu);
        events.push_back(e);
      },
      true, &ms);
  ASSERT_NE(monitor, nullptr) << ms.to_string();

  // Device: every session gets frames (1 MiB in 128 KiB records) until it fails.
  std::atomic<bool> stop{false};
  std::atomic<int> sessions{0};
  std::vector<std::string> device_errors;
  std::thread streamer([&] {
    std::vector<std::uint8_t> chunk(128 * 1024);
    while (!stop.load()) {
      Status s;
      auto dev = listener_->accept(200ms, &s);
      if (!dev) continue;
      ++sessions;
      RecordWriter w(*dev, {});
      for (std::uint32_t f = 0; !stop.load(); ++f) {
        Status ws = w.write(MessageType::kFrame, "frame", nullptr, 0, 10000ms);
        for (int c = 0; ws.is_ok() && c < 8; ++c) {
          std::memcpy(chunk.data(), &f, sizeof f);
          ws = w.write(MessageType::kFrameData, "", chunk.data(), chunk.size(), 10000ms);
        }
        if (!ws.is_ok()) {
          std::lock_guard<std::mutex> lock(mu);
          device_errors.push_back(ws.message());
          break;
        }
      }
    }
  });
  AtExit join_streamer{[&] {
    stop.store(true);
    if (streamer.joinable()) streamer.join();
  }};
  auto read_frames = [&](UsbHostStream& host, int n, Status* why) {
    RecordReader r(host, {});
    int frames = 0, chunks = 0;
    RecordHeader h;
    std::string msg;
    std::vector<std::uint8_t> p;
    bool closed = false;
    while (frames < n) {
      *why = read_record(r, &h, &msg, &p, &closed);
      if (!why->is_ok()) return frames;
      if (closed) {
        *why = {StatusCode::kIoError, "end of stream"};
        return frames;
      }
      if (h.type == MessageType::kFrame) chunks = 0;
      else if (++chunks == 8) ++frames;
    }
    return frames;
  };

  auto host = connect();
  ASSERT_NE(host, nullptr);
  const std::uint32_t first_session = host->statistics().session_id;
  Status why;
  ASSERT_EQ(read_frames(*host, 3, &why), 3) << why.to_string();

  // Unplug: clear the gadget's UDC mid-stream.
  ASSERT_TRUE(vmtest::write_udc("").is_ok());
  const int more = read_frames(*host, 1000, &why);
  EXPECT_LT(more, 1000);
  EXPECT_EQ(why.code(), StatusCode::kIoError) << why.to_string();
  EXPECT_NE(why.message().find("unplugged"), std::string::npos) << why.to_string();
  host.reset();
  for (int i = 0; i < 100 && listener_->link_state() != LinkState::kDown; ++i) std::this_thread::sleep_for(50ms);
  EXPECT_EQ(listener_->link_state(), LinkState::kDown);

  // Replug; the host retries until the device is back, like the SDK's reconnect.
  ASSERT_TRUE(vmtest::write_udc(vmtest::first_udc()).is_ok());
  const auto until = Clock::now() + 30s;
  while (!host && Clock::now() < until) {
    Status s;
    host = UsbHostStream::connect(vmtest::serial_address(), 2000ms, &s);
    if (!host) std::this_thread::sleep_for(100ms);
  }
  ASSERT_NE(host, nullptr) << "the device came back";
  EXPECT_GT(host->statistics().session_id, first_session);
  EXPECT_EQ(read_frames(*host, 3, &why), 3) << why.to_string();
  host.reset();
  stop.store(true);
  streamer.join();

  EXPECT_EQ(sessions.load(), 2);
  {
    std::lock_guard<std::mutex> lock(mu);
    ASSERT_FALSE(device_errors.empty());
    EXPECT_NE(device_errors.front().find("link down"), std::string::npos) << device_errors.front();
  }
  const GadgetStatistics st = listener_->statistics();
  EXPECT_EQ(st.link_downs, 1u);
  EXPECT_EQ(st.link_ups, 2u);
  // The monitor saw it present, leave and come back, in that order.
  for (int i = 0; i < 100; ++i) {
    {
      std::lock_guard<std::mutex> lock(mu);
      if (events.size() >= 3) break;
    }
    std::this_thread::sleep_for(50ms);
  }
  std::lock_guard<std::mutex> lock(mu);
  std::vector<std::string> seen;
  for (const auto& e : events)
    if (e.device.serial == vmtest::kSerial) seen.push_back(to_string(e.kind));
  EXPECT_EQ(seen, (std::vector<std::string>{"arrived", "left", "arrived"}));
}

// Device -> host frames of 4 MiB in 128 KiB records (as the control server sends
// them), verified byte for byte; then host -> device. The anchor is the same
// transfer with one transfer in flight on each side; TCP over the VM's loopback
// shows what the emulated CPU allows the framing at all.
TEST_F(UsbVm, ThroughputWithSeveralTransfersInFlightAgainstOne) {
  const char* mib_env = std::getenv("DCUSB_BENCH_MIB");
  const int total_mib = mib_env ? std::max(4, std::atoi(mib_env)) : 16;
  const std::size_t frame_bytes = 4u << 20, chunk = 128u << 10;
  const int frames = std::max(1, total_mib / 4);
  std::vector<std::uint8_t> pattern(frame_bytes);
  std::mt19937 rng(11);
  for (auto& b : pattern) b = static_cast<std::uint8_t>(rng());
  const std::string speed = super_speed() ? "super" : "high";

  // MiB/s of `frames` frames from tx to rx; 0 (and a failure) if they did not arrive whole.
  auto measure = [&](protocol::ByteStream& tx, protocol::ByteStream& rx) -> double {
    Status send_status;
    const auto t0 = Clock::now();
    std::thread sender([&] {
      RecordWriter w(tx, {});
      std::vector<std::uint8_t> stamped(chunk);
      for (int f = 0; f < frames && send_status.is_ok(); ++f) {
        send_status = w.write(MessageType::kFrame, "f", nullptr, 0, 20000ms);
        for (std::size_t off = 0; off < frame_bytes && send_status.is_ok(); off += chunk) {
          std::memcpy(stamped.data(), pattern.data() + off, chunk);
          std::memcpy(stamped.data(), &f, sizeof f);
          send_status = w.write(MessageType::kFrameData, "", stamped.data(), chunk, 20000ms);
        }
      }
    });
    AtExit join_sender{[&] {
      if (sender.joinable()) sender.join();
    }};
    RecordReader r(rx, {});
    protocol::FrameAssembler asmb;
    int complete = 0, bad = 0;
    RecordHeader h;
    std::string msg;
    bool closed = false;
    Status s;
    while (complete < frames) {
      s = r.read_header(&h, 20000ms, &closed);
      if (!s.is_ok() || closed) break;
      if (!(s = r.read_message(h, &msg, 20000ms)).is_ok()) break;
      if (h.type == MessageType::kFrame) {
        if (!(s = asmb.begin(frame_bytes, frame_bytes)).is_ok()) break;
        continue;
      }
      std::uint8_t* dst = nullptr;
      if (!(s = asmb.reserve(h.payload_bytes, &dst)).is_ok()) break;
      const std::size_t off = frame_bytes - asmb.remaining();
      if (!(s = r.read_payload(h, dst, 20000ms)).is_ok()) break;
      std::int32_t stamp;
      std::memcpy(&stamp, dst, sizeof stamp);
      if (stamp != complete || std::memcmp(dst + 4, pattern.data() + off + 4, h.payload_bytes - 4) != 0) ++bad;
      asmb.commit(h.payload_bytes);
      if (asmb.complete()) {
        (void)asmb.take();
        ++complete;
      }
    }
    const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
    sender.join();
    EXPECT_TRUE(send_status.is_ok()) << send_status.to_string();
    EXPECT_TRUE(s.is_ok()) << s.to_string();
    EXPECT_FALSE(closed);
    EXPECT_EQ(complete, frames);
    EXPECT_EQ(bad, 0) << "records whose bytes differ";
    return complete == frames && bad == 0 ? frames * (frame_bytes / 1048576.0) / secs : 0.0;
  };
  auto report = [&](const std::string& what, const char* dir, double mibs) {
    char line[256];
    std::snprintf(line, sizeof line, "usb throughput %s speed, %s, %s: %d MiB at %.2f MiB/s", speed.c_str(),
                  what.c_str(), dir, frames * 4, mibs);
    append_result(line);
  };

  struct Config {
    const char* name;
    int device_buffers;
    std::size_t device_in_flight;
    int host_transfers;
  };
  const Config configs[] = {{"one in flight (anchor)", 1, 64 * 1024, 1}, {"several in flight (default)", 8, 256 * 1024, 4}};
  double rate[2][2] = {{0, 0}, {0, 0}};
  for (int ci = 0; ci < 2; ++ci) {
    const Config& c = configs[ci];
    close_listener();
    GadgetOptions o = test_options();
    o.write_buffers = c.device_buffers;
    o.max_write_in_flight = c.device_in_flight;
    o.read_buffers = c.host_transfers;
    open_listener(o);
    UsbHostOptions ho;
    ho.in_transfers = c.host_transfers;
    ho.out_transfers = c.host_transfers;
    auto host = connect("usb://serial/DCUSB-VM-0001", ho);
    ASSERT_NE(host, nullptr);
    auto dev = accept();
    ASSERT_NE(dev, nullptr);
    rate[ci][0] = measure(*dev, *host);
    report(c.name, "device->host", rate[ci][0]);
    rate[ci][1] = measure(*host, *dev);
    report(c.name, "host->device", rate[ci][1]);
  }
  for (int dir = 0; dir < 2; ++dir) {
    char line[160];
    std::snprintf(line, sizeof line, "usb throughput %s speed, ratio several/one, %s: %.2f", speed.c_str(),
                  dir == 0 ? "device->host" : "host->device", rate[0][dir] > 0 ? rate[1][dir] / rate[0][dir] : 0.0);
    append_result(line);
  }

  // The reference: the same records over TCP on the VM's loopback.
  Status ts;
  auto tcp_listener = protocol::TcpListener::listen({"127.0.0.1", 0}, &ts);
  if (!tcp_listener) {
    append_result("usb throughput: no TCP reference (" + ts.message() + ")");
    return;
  }
  auto tcp_client = protocol::TcpStream::connect(tcp_listener->local_endpoint(), 5000ms, &ts);
  if (!tcp_client) {
    append_result("usb throughput: no TCP reference (" + ts.message() + "; is lo up in the VM?)");
    return;
  }
  auto tcp_server = tcp_listener->accept(5000ms, &ts);
  ASSERT_NE(tcp_server, nullptr) << ts.to_string();
  report("TCP loopback (reference)", "server->client", measure(*tcp_server, *tcp_client));
}

}  // namespace
}  // namespace depthcue::usb
