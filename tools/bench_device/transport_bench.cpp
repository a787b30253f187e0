// depthcue-bench-transport: what the transport (framing, control server, TCP on
// loopback, host SDK) adds to a frame, and how many it carries; docs/BENCHMARKS.md.
//
//   depthcue-bench-transport [--size 1920x1080] [--seconds 4] [--json]
//
// The frames are made once (a synthetic street-scene image, raw RGB and JPEG) and
// published through the device's real StreamHub and ControlServer to real SDK
// clients; the depth-cue pipeline is left out (on this machine's CPU it takes
// hundreds of ms per 2 MPix frame and would hide the transport). Per frame the
// latency is the device's send start (FrameHeader.send_time_unix_ns) to the SDK's
// last byte (Frame::receive_time_unix_ns), one clock (loopback).
//
// Anchor, in the same run: the same bytes over a plain blocking TCP socket on
// loopback (8-byte length prefix, one write, one read loop into a ready buffer):
// what any transport must pay at least.
//
// Runs:
//   closed loop   one frame in flight at a time, as fast as it goes: latency and throughput
//   30 fps        one client, frames offered at 30 fps: latency, drops
//   4 x 30 fps    four clients at 30 fps (JPEG and raw): latency, drops
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "depthcue/codec/jpeg.h"
#include "depthcue/device/control_server.h"
#include "depthcue/capture/frame_source.h"
#include "depthcue/device/stream_hub.h"
#include "depthcue/device/stream_only_handler.h"
#include "depthcue/host/device.h"
#include "depthcue/protocol/adapter.h"
#include "depthcue/protocol/version.h"

namespace {

using namespace depthcue;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

std::int64_t unix_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

struct Summary {
  std::size_t n = 0;
  double mean = 0, p50 = 0, p99 = 0, max = 0;
};
Summary summarize(std::vector<double> v) {
  Summary s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.n = v.size();
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / v.size();
  s.p50 = v[v.size() / 2];
  s.p99 = v[std::min(v.size() - 1, static_cast<std::size_t>(v.size() * 0.99))];
  s.max = v.back();
  return s;
}

struct RunResult {
  std::string name;
  int clients = 0;
  double offered_fps = 0;  // 0: closed loop
  std::uint64_t published = 0, received = 0, device_drops = 0, host_drops = 0;
  double seconds = 0;
  Summary latency_ms;
  double received_fps = 0, mbytes_per_s = 0;
  std::size_t frame_bytes = 0;
};

// One run through the real server and SDK.
RunResult run_sdk(const std::string& name, const std::vector<std::uint8_t>& payload, protocol::Codec codec, int width,
                  int height, int clients, double fps, double seconds) {
  device::StreamHub hub;
  protocol::DeviceInfo info;
  info.identity.model = "bench";
  info.capabilities.codecs = {protocol::Codec::kRaw, protocol::Codec::kJpeg};
  device::StreamOnlyHandler handler(info, "the transport bench");
  device::ServerOptions so;
  device::HandshakeInfo hs;
  hs.identity = info.identity;
  hs.capabilities = info.capabilities;
  device::ControlServer server(so, hub, handler, hs);
  RunResult r;
  r.name = name;
  r.clients = clients;
  r.offered_fps = fps;
  r.frame_bytes = payload.size();
  if (!server.start({"127.0.0.1", 0}).is_ok()) return r;

  std::mutex mu;
  std::vector<double> lat;
  std::vector<std::atomic<std::uint64_t>> got(static_cast<std::size_t>(clients));
  std::vector<std::unique_ptr<host::Device>> devs;
  std::vector<std::unique_ptr<host::Subscription>> subs;
  for (int i = 0; i < clients; ++i) {
    Status s;
    host::ConnectOptions co;
    co.client_name = "bench " + std::to_string(i);
    auto d = host::Device::connect(server.endpoint().uri(), co, &s);
    if (!d) {
      std::fprintf(stderr, "connect: %s\n", s.to_string().c_str());
      return r;
    }
    protocol::SubscribeOptions o;
    o.stream = protocol::StreamKind::kEnhanced;
    o.codec = codec;
    auto sub = d->subscribe(o, [&, i](const host::Frame& f) {
      std::lock_guard<std::mutex> lock(mu);
      lat.push_back(f.transport_ms());
      got[static_cast<std::size_t>(i)].fetch_add(1);
    }, &s);
    if (!sub) {
      std::fprintf(stderr, "subscribe: %s\n", s.to_string().c_str());
      return r;
    }
    devs.push_back(std::move(d));
    subs.push_back(std::move(sub));
  }
  while (hub.size() < static_cast<std::size_t>(clients)) std::this_thread::sleep_for(milliseconds(5));

  auto min_got = [&] {
    std::uint64_t m = UINT64_MAX;
    for (auto& g : got) m = std::min<std::uint64_t>(m, g.load());
    return m;
  };
  const auto t0 = Clock::now();
  const auto end = t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  const auto period = fps > 0 ? std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / fps))
                              : Clock::duration::zero();
  auto next = t0;
  std::uint64_t seq = 0;
  while (Clock::now() < end) {
    if (fps > 0) {
      std::this_thread::sleep_until(next);
      next += period;
    } else {
      // Closed loop: the next frame once every client has the previous one.
      const auto wait_end = Clock::now() + milliseconds(2000);
      while (min_got() < seq && Clock::now() < wait_end) std::this_thread::yield();
    }
    // Like the frame loop: a new frame object per frame, its payload written anew.
    auto f = std::make_shared<device::OutputFrame>();
    f->meta.stream = protocol::StreamKind::kEnhanced;
    f->meta.codec = codec;
    f->meta.pixel_format = protocol::PixelFormat::kRgb8;
    f->meta.width_px = width;
    f->meta.height_px = height;
    f->meta.row_stride_bytes = codec == protocol::Codec::kRaw ? static_cast<std::uint32_t>(width * 3) : 0;
    f->meta.output_sequence = seq;
    f->meta.capture_time_unix_ns = unix_ns();
    f->payload = payload;
    f->meta.payload_bytes = static_cast<std::uint32_t>(payload.size());
    const auto now = Clock::now();
    const auto keys = hub.wanted(now);
    for (const auto& k : keys)
      if (k.codec == codec) hub.publish({{k, f}}, now);
    ++seq;
  }
  const auto t_stop = Clock::now();
  // Let the last frames arrive.
  const auto drain = Clock::now() + milliseconds(2000);
  while (min_got() < seq && Clock::now() < drain && hub.accounting()->bytes.load() > 0)
    std::this_thread::sleep_for(milliseconds(5));
  std::this_thread::sleep_for(milliseconds(100));
  r.published = seq;
  r.seconds = std::chrono::duration<double>(t_stop - t0).count();
  for (auto& g : got) r.received += g.load();
  r.device_drops = hub.accounting()->dropped.load();
  for (auto& s : subs) r.host_drops += s->dropped_on_host();
  {
    std::lock_guard<std::mutex> lock(mu);
    r.latency_ms = summarize(lat);
  }
  r.received_fps = r.received / static_cast<double>(clients) / r.seconds;
  r.mbytes_per_s = r.received * payload.size() / r.seconds / 1e6;
  subs.clear();
  devs.clear();
  server.stop();
  return r;
}

// The anchor: a plain TCP socket pair on loopback, closed loop, same bytes.
RunResult run_plain_tcp(const std::string& name, const std::vector<std::uint8_t>& payload, double seconds) {
  RunResult r;
  r.name = name;
  r.clients = 1;
  r.frame_bytes = payload.size();
  const int ls = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(ls, reinterpret_cast<sockaddr*>(&a), sizeof a);
  ::listen(ls, 1);
  socklen_t len = sizeof a;
  ::getsockname(ls, reinterpret_cast<sockaddr*>(&a), &len);
  const int cs = ::socket(AF_INET, SOCK_STREAM, 0);
  ::connect(cs, reinterpret_cast<sockaddr*>(&a), sizeof a);
  const int ss = ::accept(ls, nullptr, nullptr);
  int one = 1;
  ::setsockopt(ss, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  std::atomic<std::int64_t> sent_ns{0};
  std::atomic<std::uint64_t> got{0};
  std::vector<double> lat;
  std::atomic<bool> stop{false};
  std::thread reader([&] {
    std::vector<std::uint8_t> buf(payload.size());
    for (;;) {
      std::uint64_t n = 0;
      std::size_t have = 0;
      while (have < 8) {
        const ssize_t k = ::recv(cs, reinterpret_cast<char*>(&n) + have, 8 - have, 0);
        if (k <= 0) return;
        have += static_cast<std::size_t>(k);
      }
      have = 0;
      while (have < n) {
        const ssize_t k = ::recv(cs, buf.data() + have, n - have, 0);
        if (k <= 0) return;
        have += static_cast<std::size_t>(k);
      }
      lat.push_back((unix_ns() - sent_ns.load()) / 1e6);
      got.fetch_add(1);
    }
  });
  const auto t0 = Clock::now();
  const auto end = t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  std::uint64_t seq = 0;
  while (Clock::now() < end && !stop) {
    while (got.load() < seq) std::this_thread::yield();
    const std::uint64_t n = payload.size();
    sent_ns.store(unix_ns());
    ::send(ss, &n, 8, MSG_NOSIGNAL);
    std::size_t off = 0;
    while (off < payload.size()) {
      const ssize_t k = ::send(ss, payload.data() + off, payload.size() - off, MSG_NOSIGNAL);
      if (k <= 0) break;
      off += static_cast<std::size_t>(k);
    }
    ++seq;
  }
  while (got.load() < seq) std::this_thread::yield();
  r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  ::shutdown(ss, SHUT_RDWR);
  ::close(ss);
  reader.join();
  ::close(cs);
  ::close(ls);
  r.published = r.received = seq;
  r.latency_ms = summarize(lat);
  r.received_fps = r.received / r.seconds;
  r.mbytes_per_s = r.received * payload.size() / r.seconds / 1e6;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string size = "1920x1080";
  double seconds = 4;
  bool json_out = false;
  int quality = 85;
  CLI::App app{"depthcue-bench-transport: loopback throughput and added latency of the depthcue transport"};
  app.add_option("--size", size, "frame size WxH")->capture_default_str();
  app.add_option("--seconds", seconds, "length of each run")->capture_default_str();
  app.add_option("--quality", quality, "JPEG quality")->capture_default_str();
  app.add_flag("--json", json_out, "one JSON object instead of the table");
  CLI11_PARSE(app, argc, argv);
  int w = 0, h = 0;
  if (std::sscanf(size.c_str(), "%dx%d", &w, &h) != 2 || w < 16 || h < 16) {
    std::fprintf(stderr, "depthcue-bench-transport: --size '%s' is not WxH\n", size.c_str());
    return 2;
  }
  // One image: the synthetic street scene where this build has it, else the test pattern.
  capture::SourceOptions so;
  so.width = w;
  so.height = h;
  so.fps = 1000;
  Status s;
  auto src = capture::FrameSourceRegistry::instance().create("synthetic", so, &s);
  if (!src) src = capture::FrameSourceRegistry::instance().create("test-pattern", so, &s);
  if (!src || !src->start().is_ok()) {
    std::fprintf(stderr, "depthcue-bench-transport: no source: %s\n", s.to_string().c_str());
    return 1;
  }
  capture::CapturedFrame frame;
  if (!(s = src->next(frame, milliseconds(10000))).is_ok()) {
    std::fprintf(stderr, "depthcue-bench-transport: %s\n", s.to_string().c_str());
    return 1;
  }
  const std::string image_kind = src->info().kind;
  src->stop();
  std::vector<std::uint8_t> raw(static_cast<std::size_t>(w) * h * 3);
  for (int y = 0; y < h; ++y) std::memcpy(raw.data() + static_cast<std::size_t>(y) * w * 3, frame.left.row(y), w * 3);
  std::vector<std::uint8_t> jpeg;
  codec::JpegEncoder enc;
  codec::JpegDecoder dec;
  std::vector<double> enc_ms, dec_ms;
  ImageU8 decoded;
  for (int i = 0; i < 12; ++i) {
    auto t = Clock::now();
    if (!(s = enc.encode(frame.left.cview(), quality, jpeg)).is_ok()) {
      std::fprintf(stderr, "JPEG encode: %s\n", s.to_string().c_str());
      return 1;
    }
    enc_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t).count());
    t = Clock::now();
    (void)dec.decode(jpeg.data(), jpeg.size(), 3, decoded);
    dec_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t).count());
  }
  const Summary enc_s = summarize(enc_ms), dec_s = summarize(dec_ms);

  std::vector<RunResult> runs;
  runs.push_back(run_plain_tcp("anchor: plain TCP, raw", raw, seconds));
  runs.push_back(run_sdk("depthcue, raw, closed loop", raw, protocol::Codec::kRaw, w, h, 1, 0, seconds));
  runs.push_back(run_plain_tcp("anchor: plain TCP, JPEG", jpeg, seconds));
  runs.push_back(run_sdk("depthcue, JPEG, closed loop", jpeg, protocol::Codec::kJpeg, w, h, 1, 0, seconds));
  runs.push_back(run_sdk("depthcue, raw, 30 fps", raw, protocol::Codec::kRaw, w, h, 1, 30, seconds));
  runs.push_back(run_sdk("depthcue, JPEG, 30 fps", jpeg, protocol::Codec::kJpeg, w, h, 1, 30, seconds));
  runs.push_back(run_sdk("depthcue, JPEG, 4 clients x 30 fps", jpeg, protocol::Codec::kJpeg, w, h, 4, 30, seconds));
  runs.push_back(run_sdk("depthcue, raw, 4 clients x 30 fps", raw, protocol::Codec::kRaw, w, h, 4, 30, seconds));

  if (json_out) {
    nlohmann::json j;
    j["size"] = size;
    j["image"] = image_kind;
    j["jpeg_bytes"] = jpeg.size();
    j["jpeg_quality"] = quality;
    j["jpeg_encode_ms"] = {{"mean", enc_s.mean}, {"p50", enc_s.p50}, {"max", enc_s.max}};
    j["jpeg_decode_ms"] = {{"mean", dec_s.mean}, {"p50", dec_s.p50}, {"max", dec_s.max}};
    for (const auto& r : runs)
      j["runs"].push_back({{"name", r.name},         {"clients", r.clients},          {"offered_fps", r.offered_fps},
                           {"frame_bytes", r.frame_bytes}, {"published", r.published}, {"received", r.received},
                           {"device_drops", r.device_drops}, {"host_drops", r.host_drops},
                           {"received_fps_per_client", r.received_fps}, {"mbytes_per_s", r.mbytes_per_s},
                           {"latency_ms", {{"mean", r.latency_ms.mean}, {"p50", r.latency_ms.p50},
                                           {"p99", r.latency_ms.p99}, {"max", r.latency_ms.max}}}});
    std::printf("%s\n", j.dump(1).c_str());
    return 0;
  }
  std::printf("frames %s (%s image): raw %zu bytes, JPEG q%d %zu bytes\n", size.c_str(), image_kind.c_str(),
              raw.size(), quality, jpeg.size());
  std::printf("JPEG encode %.2f ms (p50 %.2f), decode %.2f ms (p50 %.2f), 12 runs each\n", enc_s.mean, enc_s.p50,
              dec_s.mean, dec_s.p50);
  std::printf("%-38s %8s %9s %9s %9s %9s %8s %8s %8s\n", "run", "fps/cl", "MB/s", "lat mean", "lat p50", "lat p99",
              "sent", "drop dev", "drop host");
  for (const auto& r : runs)
    std::printf("%-38s %8.1f %9.1f %9.3f %9.3f %9.3f %8llu %8llu %8llu\n", r.name.c_str(), r.received_fps,
                r.mbytes_per_s, r.latency_ms.mean, r.latency_ms.p50, r.latency_ms.p99,
                static_cast<unsigned long long>(r.published), static_cast<unsigned long long>(r.device_drops),
                static_cast<unsigned long long>(r.host_drops));
  return 0;
}
