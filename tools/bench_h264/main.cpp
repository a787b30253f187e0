// depthcue-bench-h264: the H.264 stream codec on the synthetic street
// (docs/BENCHMARKS.md, "H.264 stream codec").
//
//   depthcue-bench-h264 [--sizes 1920x1080,1280x720] [--frames 90] [--bitrate-kbps 20000[,10000,...]]
//                       [--refresh-frames 7] [--threads 0] [--g2g-seconds 10] [--json]
//
// Part 1, the codec, per size: `--frames` consecutive frames of the synthetic
// street at 30 fps of scene time, each enhanced by the CPU pipeline (ground-truth
// disparity, default parameters: what depthcued sends); then, frame by frame in
// stream order, H264Encoder (the device's settings) and, in the same run, JPEG
// at quality 90 (the codec before). Reported: bitrate at 30 fps, PSNR of the
// decoded picture against the uncompressed enhanced frame (RGB, all three
// channels), encode time per frame (wall, p50 / p99), and the JPEG/H.264 ratio.
// The enhancement runs before each frame's encodes, never beside them.
//
// Part 2, glass-to-glass, per size: the real service in this process (frame
// loop, synthetic camera at 30 fps, no depth-cue processor: the plain picture,
// so that the CPU pipeline's ~1 s a frame at 1080p on this machine does not hide
// the stream path) and an SDK client on loopback taking H.264 and decoding every
// frame with FrameDecoder: capture (the frame's exposure timestamp) -> picture
// decoded at the client, same clock. And joins: a second client subscribes
// every 1.5 s; time from its subscribe() call to its first picture.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>
#include <string>
#include <thread>
#include <vector>

#include "depthcue/backends.h"
#include "depthcue/capture/frame_source.h"
#include "depthcue/codec/h264.h"
#include "depthcue/codec/jpeg.h"
#include "depthcue/device/service.h"
#include "depthcue/host/device.h"
#include "depthcue/host/frame_decoder.h"
#include "depthcue/sim/street_scene.h"

namespace {
using namespace depthcue;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;
using nlohmann::json;

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }
// CPU time of the whole process (x264's worker threads included), ms: during the
// codec part nothing else of this process runs, so the delta around an encode is
// that encode's CPU time, which the other programs on the machine do not inflate.
double process_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec / 1e6;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t i = static_cast<std::size_t>(std::ceil(p / 100.0 * v.size())) - 1;
  return v[std::min(i, v.size() - 1)];
}
double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / v.size();
}

double psnr(ImageView<const std::uint8_t> a, ImageView<const std::uint8_t> b) {
  double se = 0;
  for (int y = 0; y < a.height; ++y)
    for (int i = 0; i < a.width * 3; ++i) {
      const double d = static_cast<double>(a.row(y)[i]) - b.row(y)[i];
      se += d * d;
    }
  const double mse = se / (static_cast<double>(a.width) * a.height * 3);
  return mse == 0 ? 99.0 : 10.0 * std::log10(255.0 * 255.0 / mse);
}

double load_average() {
  double l = -1;
  if (FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(f, "%lf", &l) != 1) l = -1;
    std::fclose(f);
  }
  return l;
}

struct Settings {
  int frames = 90;
  /// The codec part encodes each frame at every one of these; the first is the
  /// glass-to-glass run's.
  std::vector<int> bitrates_kbps = {protocol::kDefaultH264BitrateKbps};
  int vbv_kbit = 0;
  int refresh = protocol::kDefaultH264RefreshFrames;
  int threads = 0;
  int jpeg_quality = 90;
  double g2g_seconds = 10;
};

json codec_run(int w, int h, const Settings& set) {
  json r;
  r["size"] = std::to_string(w) + "x" + std::to_string(h);
  sim::StreetSceneConfig sc;
  sc.width = w;
  sc.height = h;
  sc.fps = 30;
  const sim::StreetScene scene(sc);
  // The camera model the device would use: the synthetic source's own.
  capture::SourceOptions so;
  so.width = w;
  so.height = h;
  Status st;
  Params params;
  if (auto src = capture::FrameSourceRegistry::instance().create("synthetic", so, &st))
    params.camera = src->info().calibration.value_or(params.camera);
  auto pipe = make_pipeline(Backend::kCpu, &st);
  if (!pipe || !(st = pipe->configure(w, h)).is_ok()) {
    r["error"] = st.to_string();
    return r;
  }
  // One encoder and decoder per bitrate, all fed the same enhanced frames.
  struct Run {
    codec::H264EncoderSettings es;
    std::unique_ptr<codec::H264Encoder> enc;
    std::unique_ptr<codec::H264Decoder> dec;
    std::vector<double> enc_ms, enc_cpu_ms, dec_ms, psnr;
    double bytes = 0, max_frame = 0, max_p = 0;
    int pictures = 0;
  };
  std::vector<Run> runs;
  for (int kbps : set.bitrates_kbps) {
    Run run;
    run.es.width = w;
    run.es.height = h;
    run.es.fps = 30;
    run.es.bitrate_kbps = kbps;
    run.es.vbv_buffer_kbit = set.vbv_kbit > 0 ? set.vbv_kbit : std::max(10, kbps / 15);
    run.es.refresh_frames = set.refresh;
    run.es.threads = set.threads;
    run.enc = codec::H264Encoder::create(run.es, &st);
    if (run.enc) run.dec = codec::H264Decoder::create(&st);
    if (!run.enc || !run.dec) {
      r["error"] = st.to_string();
      return r;
    }
    runs.push_back(std::move(run));
  }
  codec::JpegEncoder jenc;
  codec::JpegDecoder jdec;
  sim::StereoFrame frame;
  ImageU8 enhanced(w, h, 3), decoded, jdecoded;
  codec::H264AccessUnit au;
  std::vector<std::uint8_t> jpeg;
  std::vector<double> jenc_ms, jenc_cpu_ms, psnr_jpeg, pipe_ms;
  double jpeg_bytes = 0;
  const double load_before = load_average();
  for (int i = 0; i < set.frames; ++i) {
    scene.render(i, frame);
    auto t = Clock::now();
    FrameTimings tm;
    if (!(st = pipe->process({frame.left.cview(), frame.ground_truth.cview()}, params, {enhanced.view(), {}}, &tm))
             .is_ok()) {
      r["error"] = st.to_string();
      return r;
    }
    pipe_ms.push_back(ms_since(t));
    for (Run& run : runs) {
      t = Clock::now();
      const double cpu = process_cpu_ms();
      if (!(st = run.enc->encode(enhanced.cview(), i, &au)).is_ok()) {
        r["error"] = st.to_string();
        return r;
      }
      run.enc_ms.push_back(ms_since(t));
      run.enc_cpu_ms.push_back(process_cpu_ms() - cpu);
      run.bytes += au.bytes.size();
      run.max_frame = std::max(run.max_frame, static_cast<double>(au.bytes.size()));
      if (i > 0) run.max_p = std::max(run.max_p, static_cast<double>(au.bytes.size()));
      t = Clock::now();
      bool got = false;
      if (!(st = run.dec->decode(au.bytes.data(), au.bytes.size(), &decoded, &got)).is_ok() || !got) {
        r["error"] = "decode of frame " + std::to_string(i) + ": " + (got ? st.to_string() : "no picture");
        return r;
      }
      run.dec_ms.push_back(ms_since(t));
      ++run.pictures;
      run.psnr.push_back(psnr(enhanced.cview(), decoded.cview()));
    }
    t = Clock::now();
    const double cpu = process_cpu_ms();
    if (!(st = jenc.encode(enhanced.cview(), set.jpeg_quality, jpeg)).is_ok()) {
      r["error"] = st.to_string();
      return r;
    }
    jenc_ms.push_back(ms_since(t));
    jenc_cpu_ms.push_back(process_cpu_ms() - cpu);
    jpeg_bytes += jpeg.size();
    if (!jdec.decode(jpeg.data(), jpeg.size(), 3, jdecoded).is_ok()) {
      r["error"] = "JPEG decode";
      return r;
    }
    psnr_jpeg.push_back(psnr(enhanced.cview(), jdecoded.cview()));
  }
  const double seconds = set.frames / 30.0;
  const double jpeg_mbps = jpeg_bytes * 8 / seconds / 1e6;
  r["frames"] = set.frames;
  for (const Run& run : runs) {
    const double mbps = run.bytes * 8 / seconds / 1e6;
    r["h264"].push_back({{"bitrate_kbps", run.es.bitrate_kbps},
                         {"vbv_buffer_kbit", run.es.vbv_buffer_kbit},
                         {"refresh_frames", run.es.refresh_frames},
                         {"threads", run.es.threads},
                         {"mbit_per_s", mbps},
                         {"jpeg_to_h264_bitrate", jpeg_mbps / mbps},
                         {"mean_frame_kB", run.bytes / set.frames / 1e3},
                         {"max_frame_kB", run.max_frame / 1e3},
                         {"max_frame_after_first_kB", run.max_p / 1e3},
                         {"psnr_mean_db", mean(run.psnr)},
                         {"psnr_min_db", *std::min_element(run.psnr.begin(), run.psnr.end())},
                         {"encode_p50_ms", percentile(run.enc_ms, 50)},
                         {"encode_p99_ms", percentile(run.enc_ms, 99)},
                         {"encode_max_ms", percentile(run.enc_ms, 100)},
                         {"encode_cpu_p50_ms", percentile(run.enc_cpu_ms, 50)},
                         {"encode_cpu_p99_ms", percentile(run.enc_cpu_ms, 99)},
                         // The stream's one IDR frame (and x264's first call) apart: what every later frame costs.
                         {"encode_first_ms", run.enc_ms.front()},
                         {"encode_first_cpu_ms", run.enc_cpu_ms.front()},
                         {"encode_after_first_p99_ms", percentile({run.enc_ms.begin() + 1, run.enc_ms.end()}, 99)},
                         {"encode_after_first_cpu_p99_ms",
                          percentile({run.enc_cpu_ms.begin() + 1, run.enc_cpu_ms.end()}, 99)},
                         {"decode_p50_ms", percentile(run.dec_ms, 50)},
                         {"decode_p99_ms", percentile(run.dec_ms, 99)},
                         {"pictures", run.pictures}});
  }
  r["jpeg"] = {{"quality", set.jpeg_quality},
               {"mbit_per_s", jpeg_mbps},
               {"mean_frame_kB", jpeg_bytes / set.frames / 1e3},
               {"psnr_mean_db", mean(psnr_jpeg)},
               {"encode_p50_ms", percentile(jenc_ms, 50)},
               {"encode_p99_ms", percentile(jenc_ms, 99)},
               {"encode_cpu_p50_ms", percentile(jenc_cpu_ms, 50)}};
  r["pipeline_p50_ms"] = percentile(pipe_ms, 50);
  r["load_average"] = {{"before", load_before}, {"after", load_average()}};
  return r;
}

json g2g_run(int w, int h, const Settings& set) {
  json r;
  r["size"] = std::to_string(w) + "x" + std::to_string(h);
  device::ServiceOptions o;
  o.listen = "tcp://127.0.0.1:0";
  o.source = "synthetic";
  o.source_options.width = w;
  o.source_options.height = h;
  o.source_options.fps = 30;
  o.discovery_port = -1;
  o.backend = Backend::kCpu;
  // No depth-cue processor: every frame is the plain picture (see the top).
  o.wrap_processors = [](device::ProcessorFactory f) {
    f.make = nullptr;
    return f;
  };
  Status st;
  auto svc = device::Service::create(o, nullptr, &st);
  if (!svc || !(st = svc->start()).is_ok()) {
    r["error"] = st.to_string();
    return r;
  }
  host::ConnectOptions co;
  co.client_name = "bench-h264";
  auto dev = host::Device::connect(svc->endpoint().uri(), co, &st);
  if (!dev) {
    r["error"] = st.to_string();
    return r;
  }
  protocol::SubscribeOptions so;
  so.codec = protocol::Codec::kH264;
  so.h264_bitrate_kbps = set.bitrates_kbps.front();
  so.h264_vbv_buffer_kbit = set.vbv_kbit;
  so.h264_refresh_frames = set.refresh;
  so.queue_depth = 2;
  auto sub = dev->subscribe(so, &st, 2);
  if (!sub) {
    r["error"] = st.to_string();
    svc->stop();
    return r;
  }
  std::vector<double> g2g, age, dec_ms, encode_ms, join_ms;
  std::vector<int> join_frames;
  std::uint64_t frames = 0, lost = 0, last_seq = 0;
  double bytes = 0;
  host::FrameDecoder decoder;
  ImageU8 rgb;
  host::Frame f;
  // The joining clients, each on its own thread: subscribe, decode until the first picture.
  std::thread joiner([&] {
    const auto until = Clock::now() + std::chrono::duration<double>(set.g2g_seconds);
    std::this_thread::sleep_for(milliseconds(1000));
    while (Clock::now() + milliseconds(1500) < until) {
      Status js;
      auto d2 = host::Device::connect(svc->endpoint().uri(), co, &js);
      if (!d2) break;
      const auto t0 = Clock::now();
      auto s2 = d2->subscribe(so, &js, 16);
      if (!s2) break;
      host::FrameDecoder d;
      host::Frame g;
      ImageU8 img;
      int n = 0;
      while (ms_since(t0) < 5000 && s2->next(&g, milliseconds(2000))) {
        ++n;
        bool got = false;
        if (d.decode(g, &img, &got).is_ok() && got) {
          join_ms.push_back(ms_since(t0));
          join_frames.push_back(n);
          break;
        }
      }
      s2.reset();
      d2.reset();
      std::this_thread::sleep_for(milliseconds(1500));
    }
  });
  const auto t_end = Clock::now() + std::chrono::duration<double>(set.g2g_seconds);
  const auto t_warm = Clock::now() + milliseconds(1000);  // the start and the IDR
  while (Clock::now() < t_end) {
    if (!sub->next(&f, milliseconds(5000))) break;
    const auto t = Clock::now();
    bool got = false;
    const Status ds = decoder.decode(f, &rgb, &got);
    const double d_ms = ms_since(t);
    const auto now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                            std::chrono::system_clock::now().time_since_epoch())
                            .count();
    if (frames > 0 && f.meta.output_sequence > last_seq + 1) lost += f.meta.output_sequence - last_seq - 1;
    last_seq = f.meta.output_sequence;
    ++frames;
    bytes += f.payload.size();
    if (!ds.is_ok() || !got || Clock::now() < t_warm) continue;
    g2g.push_back((now_ns - f.meta.capture_time_unix_ns) / 1e6);
    age.push_back(f.age_ms());
    dec_ms.push_back(d_ms);
    encode_ms.push_back(f.stage_ms("encode"));
  }
  joiner.join();
  protocol::Statistics stats;
  (void)dev->get_statistics(&stats);
  sub.reset();
  dev.reset();
  svc->stop();
  r["frames"] = frames;
  r["lost"] = lost;
  r["mbit_per_s"] = bytes * 8 / set.g2g_seconds / 1e6;
  r["capture_fps"] = stats.capture_fps;
  r["glass_to_glass_p50_ms"] = percentile(g2g, 50);
  r["glass_to_glass_p99_ms"] = percentile(g2g, 99);
  r["arrival_age_p50_ms"] = percentile(age, 50);
  r["decode_p50_ms"] = percentile(dec_ms, 50);
  r["device_encode_p50_ms"] = percentile(encode_ms, 50);
  r["device_encode_p99_ms"] = percentile(encode_ms, 99);
  r["joins"] = join_ms.size();
  r["join_to_picture_p50_ms"] = percentile(join_ms, 50);
  r["join_to_picture_max_ms"] = percentile(join_ms, 100);
  r["join_frames_max"] = join_frames.empty() ? 0 : *std::max_element(join_frames.begin(), join_frames.end());
  r["load_average_after"] = load_average();
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string sizes = "1920x1080,1280x720";
  Settings set;
  bool json_only = false, no_g2g = false;
  CLI::App app{"depthcue-bench-h264: the H.264 stream codec on the synthetic street"};
  app.add_option("--sizes", sizes, "comma-separated WxH")->capture_default_str();
  app.add_option("--frames", set.frames, "frames of the codec run, 30 fps of scene time")->capture_default_str();
  app.add_option("--bitrate-kbps", set.bitrates_kbps,
                 "H.264 bitrate caps (each frame is encoded at each; the first is the glass-to-glass run's)")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--vbv-kbit", set.vbv_kbit, "the VBV buffer; 0 = bitrate / 15")->capture_default_str();
  app.add_option("--refresh-frames", set.refresh, "intra-refresh period")->capture_default_str();
  app.add_option("--threads", set.threads, "x264 threads; 0 = one per core")->capture_default_str();
  app.add_option("--jpeg-quality", set.jpeg_quality, "the JPEG compared with")->capture_default_str();
  app.add_option("--g2g-seconds", set.g2g_seconds, "length of each glass-to-glass run")->capture_default_str();
  app.add_flag("--no-g2g", no_g2g, "the codec part only");
  app.add_flag("--json", json_only, "one JSON object, nothing else");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);  // the service's connection log would bury the numbers
  json out;
  out["cores"] = std::thread::hardware_concurrency();
  std::size_t pos = 0;
  while (pos < sizes.size()) {
    const std::size_t comma = sizes.find(',', pos);
    const std::string one = sizes.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    pos = comma == std::string::npos ? sizes.size() : comma + 1;
    int w = 0, h = 0;
    if (std::sscanf(one.c_str(), "%dx%d", &w, &h) != 2) {
      std::fprintf(stderr, "depthcue-bench-h264: --sizes: '%s' is not WxH\n", one.c_str());
      return 2;
    }
    json c = codec_run(w, h, set);
    if (!json_only) std::printf("codec %s\n", c.dump().c_str());
    std::fflush(stdout);
    out["codec"].push_back(c);
    if (!no_g2g) {
      json g = g2g_run(w, h, set);
      if (!json_only) std::printf("glass-to-glass %s\n", g.dump().c_str());
      std::fflush(stdout);
      out["glass_to_glass"].push_back(g);
    }
  }
  std::printf("%s\n", out.dump(json_only ? -1 : 2).c_str());
  return 0;
}
