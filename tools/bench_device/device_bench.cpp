// depthcue-bench-device: each stage's latency inside depthcued at a given size
// (default 2 MPix, 1920x1080) with the real frame loop, synthetic camera and one
// SDK client taking the enhanced stream as JPEG; docs/BENCHMARKS.md.
//
//   depthcue-bench-device [--size 1920x1080] [--frames 8] [--backend cpu] [--json]
//
// Anchor, in the same process and on the same frames afterwards: the bare
// pipeline (make_pipeline(backend)->process) with nothing else running, so the
// ratio says what the service adds around it (capture, queueing, encoding,
// sending) and what contention with its own threads costs.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "depthcue/backends.h"
#include "depthcue/device/service.h"
#include "depthcue/host/device.h"
#include "depthcue/protocol/adapter.h"

namespace {
using namespace depthcue;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

struct Stat {
  double mean = 0, p50 = 0, max = 0;
};
Stat stat(std::vector<double> v) {
  Stat s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / v.size();
  s.p50 = v[v.size() / 2];
  s.max = v.back();
  return s;
}
}  // namespace

int main(int argc, char** argv) {
  std::string size = "1920x1080", backend = "cpu", source = "synthetic";
  int frames = 8, warmup = 2;
  bool json_out = false;
  CLI::App app{"depthcue-bench-device: per-stage latency of the device at a frame size"};
  app.add_option("--size", size, "frame size WxH")->capture_default_str();
  app.add_option("--frames", frames, "frames measured (after the warm-up)")->capture_default_str();
  app.add_option("--warmup", warmup, "frames skipped first")->capture_default_str();
  app.add_option("--backend", backend, "cpu, cuda or auto")->capture_default_str();
  app.add_option("--source", source, "synthetic or test-pattern")->capture_default_str();
  app.add_flag("--json", json_out, "one JSON object");
  CLI11_PARSE(app, argc, argv);
  int w = 0, h = 0;
  if (std::sscanf(size.c_str(), "%dx%d", &w, &h) != 2) return 2;

  device::ServiceOptions o;
  o.listen = "tcp://127.0.0.1:0";
  o.source = source;
  o.source_options.width = w;
  o.source_options.height = h;
  o.source_options.fps = 30;
  o.discovery_port = -1;
  Status s = parse_backend(backend, &o.backend);
  if (!s.is_ok()) {
    std::fprintf(stderr, "%s\n", s.message().c_str());
    return 2;
  }
  // The anchor: the bare pipeline on frames of the same source and size, run
  // before and after the service (the machine is shared: both are reported).
  std::map<std::string, std::vector<double>> bare_stages;
  auto bare_pipeline = [&]() {
    std::vector<double> bare_ms;
    Status st;
    auto src = capture::FrameSourceRegistry::instance().create(source, o.source_options, &st);
    std::string note;
    auto pipe = make_pipeline(o.backend, &st, &note);
    if (src && pipe && src->start().is_ok() && pipe->configure(w, h).is_ok()) {
      // The frames are captured first, on a thread of their own (as in the
      // service): the renderer's OpenMP settings then cannot touch the pipeline's.
      std::vector<capture::CapturedFrame> captured(static_cast<std::size_t>(warmup + frames));
      std::thread cap([&] {
        for (auto& cf : captured)
          if (!src->next(cf, milliseconds(10000)).is_ok()) break;
      });
      cap.join();
      ImageU8 out(w, h, 3);
      Params p;
      p.camera = src->info().calibration.value_or(p.camera);
      for (int i = 0; i < warmup + frames; ++i) {
        const auto& cf = captured[static_cast<std::size_t>(i)];
        if (cf.left.empty()) break;
        const auto t = Clock::now();
        FrameTimings tm;
        if (!pipe->process({cf.left.cview(), cf.ground_truth.cview()}, p, {out.view(), {}}, &tm).is_ok()) break;
        if (i >= warmup) {
          bare_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t).count());
          for (int k = 0; k < tm.count; ++k) bare_stages[tm.stages[k].name].push_back(tm.stages[k].ms);
        }
      }
    }
    return bare_ms;
  };
  // On a thread of its own, like the service's processing thread.
  auto on_thread = [&]() {
    std::vector<double> r;
    std::thread t([&] { r = bare_pipeline(); });
    t.join();
    return r;
  };
  const std::vector<double> bare_before = on_thread();

  auto svc = device::Service::create(o, nullptr, &s);
  if (!svc || !(s = svc->start()).is_ok()) {
    std::fprintf(stderr, "depthcue-bench-device: %s\n", s.to_string().c_str());
    return 1;
  }
  host::ConnectOptions co;
  co.client_name = "bench";
  co.request_timeout = milliseconds(60000);
  auto dev = host::Device::connect(svc->endpoint().uri(), co, &s);
  if (!dev) {
    std::fprintf(stderr, "connect: %s\n", s.to_string().c_str());
    return 1;
  }
  protocol::SubscribeOptions so;
  so.codec = dev->info().capabilities.has_codec(protocol::Codec::kJpeg) ? protocol::Codec::kJpeg : protocol::Codec::kRaw;
  so.queue_depth = 4;
  auto sub = dev->subscribe(so, &s, 16);
  if (!sub) {
    std::fprintf(stderr, "subscribe: %s\n", s.to_string().c_str());
    return 1;
  }
  std::vector<std::string> order;
  std::map<std::string, std::vector<double>> per_stage;
  std::vector<double> device_ms, transport_ms, e2e_ms;
  host::Frame f;
  for (int i = 0; i < warmup + frames; ++i) {
    if (!sub->next(&f, milliseconds(120000))) {
      std::fprintf(stderr, "depthcue-bench-device: no frame within 120 s\n");
      return 1;
    }
    if (i < warmup) continue;
    double total = 0;
    for (const auto& st : f.meta.stages) {
      if (!per_stage.count(st.name)) order.push_back(st.name);
      per_stage[st.name].push_back(st.duration_us / 1000.0);
      total += st.duration_us / 1000.0;
    }
    device_ms.push_back((f.meta.send_time_unix_ns - f.meta.capture_time_unix_ns) / 1e6);
    transport_ms.push_back(f.transport_ms());
    e2e_ms.push_back(f.end_to_end_ms());
  }
  protocol::Statistics stats;
  (void)dev->get_statistics(&stats);
  sub.reset();
  dev.reset();
  svc->stop();
  const std::vector<double> bare_after = on_thread();
  std::vector<double> bare_ms = bare_before;
  bare_ms.insert(bare_ms.end(), bare_after.begin(), bare_after.end());
  const Stat before_s = stat(bare_before), after_s = stat(bare_after);

  const Stat dev_s = stat(device_ms), bare_s = stat(bare_ms), tr_s = stat(transport_ms), e2e_s = stat(e2e_ms);
  if (json_out) {
    nlohmann::json j;
    j["size"] = size;
    j["backend"] = stats.backend;
    j["frames"] = frames;
    for (const auto& n : order) {
      const Stat x = stat(per_stage[n]);
      j["stages_ms"][n] = {{"mean", x.mean}, {"p50", x.p50}, {"max", x.max}};
      if (bare_stages.count(n)) {
        const Stat b = stat(bare_stages[n]);
        j["anchor_stages_ms"][n] = {{"mean", b.mean}, {"p50", b.p50}, {"max", b.max}};
      }
    }
    j["device_ms"] = {{"mean", dev_s.mean}, {"p50", dev_s.p50}, {"max", dev_s.max}};
    j["transport_ms"] = {{"mean", tr_s.mean}, {"p50", tr_s.p50}, {"max", tr_s.max}};
    j["end_to_end_ms"] = {{"mean", e2e_s.mean}, {"p50", e2e_s.p50}, {"max", e2e_s.max}};
    j["anchor_bare_pipeline_ms"] = {{"mean", bare_s.mean}, {"p50", bare_s.p50}, {"max", bare_s.max},
                                    {"p50_before", before_s.p50}, {"p50_after", after_s.p50}};
    j["processed_fps"] = stats.processed_fps;
    std::printf("%s\n", j.dump(1).c_str());
    return 0;
  }
  std::printf("depthcued at %s, backend %s, %s source, %d frames after %d warm-up (enhanced stream as %s)\n",
              size.c_str(), stats.backend.c_str(), source.c_str(), frames, warmup, protocol::to_string(so.codec));
  std::printf("  %-22s %9s %9s %9s\n", "stage", "mean ms", "p50 ms", "max ms");
  for (const auto& n : order) {
    const Stat x = stat(per_stage[n]);
    std::printf("  %-22s %9.2f %9.2f %9.2f\n", n.c_str(), x.mean, x.p50, x.max);
  }
  for (const auto& n : order)
    if (bare_stages.count(n)) {
      const Stat x = stat(bare_stages[n]);
      std::printf("  %-22s %9.2f %9.2f %9.2f   (anchor run)\n", n.c_str(), x.mean, x.p50, x.max);
    }
  std::printf("  %-22s %9.2f %9.2f %9.2f\n", "capture -> send", dev_s.mean, dev_s.p50, dev_s.max);
  std::printf("  %-22s %9.2f %9.2f %9.2f\n", "transport", tr_s.mean, tr_s.p50, tr_s.max);
  std::printf("  %-22s %9.2f %9.2f %9.2f\n", "capture -> host", e2e_s.mean, e2e_s.p50, e2e_s.max);
  std::printf("  %-22s %9.2f %9.2f %9.2f\n", "anchor: bare, before", before_s.mean, before_s.p50, before_s.max);
  std::printf("  %-22s %9.2f %9.2f %9.2f\n", "anchor: bare, after", after_s.mean, after_s.p50, after_s.max);
  if (bare_s.p50 > 0) std::printf("  capture -> send / bare pipeline (p50): %.2f\n", dev_s.p50 / bare_s.p50);
  return 0;
}
