// depthcue_usb_service_bench: frames through the device's real ControlServer and
// the host SDK over USB, against the same over TCP on loopback in the same run
// (docs/BENCHMARKS.md, "USB transport"). Runs inside the VM (tests/usb/
// vm_usb_service_bench.sh sets the gadget up first): the ControlServer serves the
// FunctionFS function through ControlServer::start(StreamAcceptor) exactly as
// depthcued --listen usb does, and an SDK client in the same process subscribes
// over usb://serial/SERIAL.
//
//   depthcue_usb_service_bench [--seconds S] [--size WxH] [--out FILE]
//
// Closed loop: the next frame is published once the client has the previous one
// (raw RGB8, 128 KiB chunks, as the service sends them); the depth-cue pipeline is
// left out (under emulation it would hide the transport). Prints one line per
// transport: frames/s, MB/s, transport latency (device send start to the SDK's
// last byte) median and p99; --out appends the same lines to FILE.
// Exit 0 when both runs delivered frames; 1 otherwise.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "depthcue/device/control_server.h"
#include "depthcue/device/stream_hub.h"
#include "depthcue/device/stream_only_handler.h"
#include "depthcue/host/device.h"
#include "depthcue/protocol/adapter.h"
#include "depthcue/usb/gadget_listener.h"

namespace {

using namespace depthcue;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

constexpr char kSerial[] = "DCUSB-BENCH";

std::int64_t unix_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}


// The USB function's sessions as connections (what the Service does for a usb listen address).
class UsbAcceptor final : public device::StreamAcceptor {
 public:
  explicit UsbAcceptor(std::unique_ptr<usb::GadgetListener> l) : l_(std::move(l)) {}
  std::unique_ptr<protocol::ByteStream> accept(milliseconds timeout, Status* status) override {
    return l_->accept(timeout, status);
  }
  void shutdown() override { l_->shutdown(); }
  std::string describe() const override { return l_->describe(); }

 private:
  std::unique_ptr<usb::GadgetListener> l_;
};

struct Result {
  bool ok = false;
  std::string error;
  std::uint64_t frames = 0;
  double seconds = 0, fps = 0, mbytes_per_s = 0, p50_ms = 0, p99_ms = 0;
};

Result run(bool over_usb, int width, int height, double seconds) {
  Result r;
  device::StreamHub hub;
  protocol::DeviceInfo info;
  info.identity.model = "usb-bench";
  info.identity.serial = kSerial;
  info.capabilities.codecs = {protocol::Codec::kRaw};
  info.capabilities.streams = {protocol::StreamKind::kEnhanced};
  device::StreamOnlyHandler handler(info, "the USB service bench");
  device::HandshakeInfo hs;
  hs.identity = info.identity;
  hs.capabilities = info.capabilities;
  // The bench measures the transport: the USB function opened to clients without credentials.
  device::ServerOptions so;
  so.access = device::AccessPolicy::kOpen;
  device::ControlServer server(so, hub, handler, hs);
  std::string uri;
  Status s;
  if (over_usb) {
    usb::GadgetOptions go;
    go.serial = kSerial;
    auto l = usb::GadgetListener::open(go, &s);
    if (!l) {
      r.error = "USB function: " + s.to_string();
      return r;
    }
    s = server.start(std::make_unique<UsbAcceptor>(std::move(l)));
    uri = std::string("usb://serial/") + kSerial;
  } else {
    s = server.start(protocol::TcpEndpoint{"127.0.0.1", 0});
    uri = server.endpoint().uri();
  }
  if (!s.is_ok()) {
    r.error = "listen: " + s.to_string();
    return r;
  }
  // The host enumerates the gadget a moment after it is bound.
  std::unique_ptr<host::Device> dev;
  const auto connect_until = Clock::now() + std::chrono::seconds(30);
  for (;;) {
    host::ConnectOptions co;
    co.client_name = "usb-service-bench";
    co.connect_timeout = milliseconds(5000);
    co.request_timeout = milliseconds(20000);
    dev = host::Device::connect(uri, co, &s);
    if (dev || Clock::now() > connect_until || s.code() != StatusCode::kNotFound) break;
    std::this_thread::sleep_for(milliseconds(200));
  }
  if (!dev) {
    r.error = "connect " + uri + ": " + s.to_string();
    return r;
  }
  std::mutex mu;
  std::vector<double> lat;
  std::atomic<std::uint64_t> got{0};
  protocol::SubscribeOptions o;
  o.stream = protocol::StreamKind::kEnhanced;
  o.codec = protocol::Codec::kRaw;
  auto sub = dev->subscribe(o, [&](const host::Frame& f) {
    {
      std::lock_guard<std::mutex> lock(mu);
      lat.push_back(f.transport_ms());
    }
    got.fetch_add(1);
  }, &s);
  if (!sub) {
    r.error = "subscribe: " + s.to_string();
    return r;
  }
  while (hub.size() < 1) std::this_thread::sleep_for(milliseconds(5));
  std::vector<std::uint8_t> payload(static_cast<std::size_t>(width) * height * 3);
  for (std::size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<std::uint8_t>(i * 131 + (i >> 11));

  const auto t0 = Clock::now();
  const auto end = t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  std::uint64_t seq = 0;
  while (Clock::now() < end) {
    const auto wait_end = Clock::now() + milliseconds(10000);
    while (got.load() < seq && Clock::now() < wait_end) std::this_thread::sleep_for(milliseconds(1));
    if (got.load() < seq) break;  // a frame did not arrive in 10 s
    auto f = std::make_shared<device::OutputFrame>();
    f->meta.stream = protocol::StreamKind::kEnhanced;
    f->meta.codec = protocol::Codec::kRaw;
    f->meta.pixel_format = protocol::PixelFormat::kRgb8;
    f->meta.width_px = width;
    f->meta.height_px = height;
    f->meta.row_stride_bytes = static_cast<std::uint32_t>(width * 3);
    f->meta.output_sequence = seq;
    f->meta.capture_time_unix_ns = unix_ns();
    f->payload = payload;
    f->meta.payload_bytes = static_cast<std::uint32_t>(payload.size());
    const auto now = Clock::now();
    for (const auto& k : hub.wanted(now))
      if (k.codec == protocol::Codec::kRaw) hub.publish({{k, f}}, now);
    ++seq;
  }
  const auto drain = Clock::now() + milliseconds(10000);
  while (got.load() < seq && Clock::now() < drain) std::this_thread::sleep_for(milliseconds(2));
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  r.frames = got.load();
  r.seconds = secs;
  r.fps = r.frames / secs;
  r.mbytes_per_s = r.frames * static_cast<double>(payload.size()) / secs / 1e6;
  {
    std::lock_guard<std::mutex> lock(mu);
    std::sort(lat.begin(), lat.end());
    if (!lat.empty()) {
      r.p50_ms = lat[lat.size() / 2];
      r.p99_ms = lat[std::min(lat.size() - 1, static_cast<std::size_t>(lat.size() * 0.99))];
    }
  }
  r.ok = r.frames > 0 && got.load() == seq;
  if (!r.ok) r.error = std::to_string(got.load()) + " of " + std::to_string(seq) + " frames arrived";
  sub.reset();
  dev.reset();
  server.stop();
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 10;
  int width = 1280, height = 720;
  std::string out;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seconds" && i + 1 < argc) {
      seconds = std::atof(argv[++i]);
    } else if (a == "--size" && i + 1 < argc) {
      if (std::sscanf(argv[++i], "%dx%d", &width, &height) != 2 || width <= 0 || height <= 0) {
        std::fprintf(stderr, "usb-bench: --size must be WxH\n");
        return 2;
      }
    } else if (a == "--out" && i + 1 < argc) {
      out = argv[++i];
    } else {
      std::fprintf(stderr, "usage: %s [--seconds S] [--size WxH] [--out FILE]\n", argv[0]);
      return 2;
    }
  }
  if (seconds <= 0 || seconds > 600) {
    std::fprintf(stderr, "usb-bench: --seconds must be in (0, 600]\n");
    return 2;
  }
  bool all_ok = true;
  std::string lines;
  Result tcp;
  for (bool usb_run : {false, true}) {
    const Result r = run(usb_run, width, height, seconds);
    char line[512];
    if (!r.ok) {
      std::snprintf(line, sizeof line, "usb-bench: %s: FAILED: %s\n", usb_run ? "usb" : "tcp", r.error.c_str());
      all_ok = false;
    } else {
      std::snprintf(line, sizeof line,
                    "usb-bench: %s: %dx%d raw RGB8 (%.2f MB) closed loop, %llu frames in %.1f s: %.2f frames/s, "
                    "%.1f MB/s, transport median %.1f ms, p99 %.1f ms%s\n",
                    usb_run ? "usb" : "tcp", width, height, width * height * 3 / 1e6,
                    static_cast<unsigned long long>(r.frames), r.seconds, r.fps, r.mbytes_per_s, r.p50_ms, r.p99_ms,
                    usb_run && tcp.ok ? (", " + std::to_string(r.mbytes_per_s / tcp.mbytes_per_s).substr(0, 5) +
                                         "x the TCP loopback throughput")
                                            .c_str()
                                      : "");
    }
    if (!usb_run) tcp = r;
    std::fputs(line, stdout);
    std::fflush(stdout);
    lines += line;
  }
  if (!out.empty()) {
    if (FILE* f = std::fopen(out.c_str(), "a")) {
      std::fputs(lines.c_str(), f);
      std::fclose(f);
    }
  }
  return all_ok ? 0 : 1;
}
