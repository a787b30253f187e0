// depthcue-demo: the main job, the whole camera on one machine. Starts depthcued
// with the synthetic street-scene camera in its unrectified mode (lens distortion,
// a relative rotation and a vertical offset, with the calibration that undoes
// them) on loopback and the stereo matcher `--stereo auto` picks (cuda where a GPU
// is usable, else opencv, else reference): capture -> rectify -> SGM -> depth cues
// -> encode -> SDK. A host-SDK client subscribes to the enhanced and the raw
// stream, saves enhanced frames and a before/after image into the output folder,
// prints live statistics (fps, each stage's latency, drops) once a second, moves
// the focus half-way through, and stops by itself. It then says which matcher ran
// and its bad-2.0 against the scene's ground truth, how long the first picture and
// the first enhanced picture took from the daemon's start, and writes one frame's
// matched disparity beside the ground truth (the same matcher, rectification and
// search range as the device, run here on the same camera's first frame).
//
//   depthcue-demo [--out out] [--duration-s 12] [--size 960x540] [--fps 30] [--stereo auto] ...
//
// Exit status 0 on success; otherwise one line "depthcue-demo: reason" and 1.
#include <fcntl.h>
#include <ftw.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "depthcue/device/frame_processor.h"
#include "depthcue/capture/frame_source.h"
#include "depthcue/host/device.h"
#include "depthcue/host/frame_file.h"
#include "depthcue/io/file.h"
#include "depthcue/io/pfm.h"
#include "depthcue/protocol/adapter.h"
#include "depthcue/stereo/calibration_file.h"
#include "depthcue/stereo/metrics.h"
#include "depthcue/stereo/stereo_matcher.h"
#if defined(DEPTHCUE_DEMO_PREVIEW)
#include "depthcue/io/cv/disparity_preview.h"
#endif

extern char** environ;

namespace {

using namespace depthcue;
using Clock = std::chrono::steady_clock;

std::atomic<bool> g_interrupted{false};
void on_signal(int) { g_interrupted.store(true); }

int fail(const std::string& why) {
  std::fprintf(stderr, "depthcue-demo: %s\n", why.c_str());
  return 1;
}

bool make_dir(const std::string& d) { return ::mkdir(d.c_str(), 0755) == 0 || errno == EEXIST; }

std::string self_dir() {
  char buf[4096];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return ".";
  std::string p(buf, static_cast<std::size_t>(n));
  return p.substr(0, p.rfind('/'));
}

// Removes a folder and what is in it (the demo's own temporary folder only).
void remove_tree(const std::string& dir) {
  ::nftw(dir.c_str(), [](const char* p, const struct stat*, int, struct FTW*) { return ::remove(p); }, 16,
         FTW_DEPTH | FTW_PHYS);
}

bool file_exists(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0;
}

// The daemon as a child process.
class Daemon {
 public:
  ~Daemon() { stop(); }
  Status start(const std::vector<std::string>& args, const std::string& log_path) {
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 2, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
    const int rc = posix_spawn(&pid_, args[0].c_str(), &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) return {StatusCode::kUnavailable, "cannot start " + args[0] + ": " + std::strerror(rc)};
    return Status::ok();
  }
  bool running() {
    if (pid_ <= 0) return false;
    int st = 0;
    if (::waitpid(pid_, &st, WNOHANG) == pid_) {
      pid_ = -1;
      exit_status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      return false;
    }
    return true;
  }
  // SIGTERM, then up to 5 s for a clean stop, then SIGKILL.
  int stop() {
    if (pid_ <= 0) return exit_status_;
    ::kill(pid_, SIGTERM);
    const auto deadline = Clock::now() + std::chrono::seconds(5);
    while (running() && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      int st = 0;
      ::waitpid(pid_, &st, 0);
      pid_ = -1;
      exit_status_ = 137;
    }
    return exit_status_;
  }
  int exit_status() const { return exit_status_; }

 private:
  pid_t pid_ = -1;
  int exit_status_ = -1;
};

std::string read_text(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Host-side view of the stream, for the live line.
struct HostStats {
  std::mutex mu;
  std::uint64_t enhanced = 0, raw = 0;
  double transport_ms_sum = 0, e2e_ms_sum = 0;
  std::uint64_t samples = 0;
  std::uint64_t device_drops = 0;
};

// One frame of the same camera, rectified and matched here as the device does
// (its calibration file, its alpha, the same matcher and search range), written
// beside the scene's ground truth: out/matched_disparity.pfm, out/ground_truth.pfm
// and, with OpenCV, out/matched_vs_truth.png (both in one colour scale). Returns
// that frame's bad-2.0 in *bad2.
Status matched_beside_truth(const std::string& out, const capture::SourceOptions& so, const std::string& matcher,
                            int disparities, double* bad2) {
  Status s;
  auto src = capture::FrameSourceRegistry::instance().create("synthetic", so, &s);
  if (!src) return s;
  const capture::SourceInfo info = src->info();
  if (!(s = src->start())) return s;
  capture::CapturedFrame f;
  s = src->next(f, std::chrono::milliseconds(30000));
  src->stop();
  if (!s) return s;
  ImageU8 left = ImageU8::copy_of(f.left.cview()), right = ImageU8::copy_of(f.right.cview());
  if (!info.rectified) {
    stereo::StereoCalibration calib;
    if (!(s = stereo::read_calibration_file(info.calibration_file, &calib))) return s;
    std::shared_ptr<const stereo::RectificationMaps> maps;
    CameraModel cam;
    if (!(s = device::compute_device_maps(calib, &maps, &cam))) return s;
    if (maps) {
      if (!(s = device::remap_rgb_cpu(f.left.cview(), maps->left_x, maps->left_y, &left))) return s;
      if (!(s = device::remap_rgb_cpu(f.right.cview(), maps->right_x, maps->right_y, &right))) return s;
    }
  }
  auto m = stereo::make_stereo_matcher(matcher, device::device_sgm_params(matcher, disparities), &s);
  if (!m) return s;
  ImageF matched;
  if (!(s = m->compute(stereo::StereoImage::from(left.cview()), stereo::StereoImage::from(right.cview()), &matched)))
    return s;
  const double bad = stereo::bad_rate(matched, f.ground_truth, 2.0f);
  *bad2 = bad < 0 ? -1.0 : 100.0 * bad;
  if (!(s = io::write_pfm(out + "/matched_disparity.pfm", matched.cview()))) return s;
  if (!(s = io::write_pfm(out + "/ground_truth.pfm", f.ground_truth.cview()))) return s;
#if defined(DEPTHCUE_DEMO_PREVIEW)
  ImageU8 a, b;
  io::DisparityPreviewRange range;
  if (!(s = io::make_disparity_preview(f.ground_truth.cview(), &b, &range))) return s;
  if (!(s = io::make_disparity_preview(matched.cview(), &a, nullptr, &range))) return s;
  if (!(s = host::write_side_by_side(a, b, out + "/matched_vs_truth.png"))) return s;
#endif
  return Status::ok();
}

}  // namespace

int main(int argc, char** argv) {
  std::string out = "out";
  double duration_s = 12;
  std::string size = "960x540";
  double fps = 30;
  std::string backend = "auto";
  std::string stereo = "auto";
  bool rectified_camera = false;
  std::string daemon_path;
  int max_saved = 40;
  // Longer than depthcued's 150 ms: the 2-core CPU path needs about 180 ms a frame at
  // 960x540 and would send mostly plain pictures (docs/DEVICE.md, "Frame deadline");
  // the GPU path makes 150 ms with every frame.
  int deadline_ms = 1000;
  CLI::App app{"depthcue-demo: depthcued with the synthetic camera on loopback, a host-SDK client, live statistics"};
  app.add_option("--out", out, "output folder")->capture_default_str();
  app.add_option("--duration-s", duration_s, "how long to stream, (1, 600]")->capture_default_str()->check(CLI::Range(1.0, 600.0));
  app.add_option("--size", size, "frame size WxH")->capture_default_str();
  app.add_option("--fps", fps, "camera frame rate")->capture_default_str();
  app.add_option("--backend", backend, "cpu, cuda or auto")->capture_default_str();
  app.add_option("--stereo", stereo, "stereo matcher: auto, cuda, opencv, reference or none")->capture_default_str();
  app.add_flag("--rectified-camera", rectified_camera,
               "the synthetic camera's ideal rectified pair instead of its raw, unrectified one");
  app.add_option("--max-saved", max_saved, "enhanced frames to keep in the output folder at most")->capture_default_str();
  app.add_option("--frame-deadline-ms", deadline_ms,
                 "depthcued's per-frame deadline of the enhancement (its own default is 150 ms; 0 = none)")
      ->capture_default_str()
      ->check(CLI::Range(0, 10000));
  app.add_option("--daemon", daemon_path, "the depthcued to start (default: the one built beside this program)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  signal(SIGPIPE, SIG_IGN);

  if (daemon_path.empty()) {
    daemon_path = DEPTHCUE_DEMO_DAEMON;  // the build's depthcued
    if (!file_exists(daemon_path)) daemon_path = self_dir() + "/../../device/daemon/depthcued";
  }
  if (!file_exists(daemon_path)) return fail("no depthcued at " + daemon_path + " (build it, or give --daemon)");
  if (!make_dir(out)) return fail("cannot create " + out + ": " + std::strerror(errno));
  char tmpl[] = "/tmp/depthcue-demo.XXXXXX";
  const char* tmp = ::mkdtemp(tmpl);
  if (!tmp) return fail(std::string("mkdtemp: ") + std::strerror(errno));
  const std::string work = tmp;
  const std::string ready = work + "/ready.json";

  // 1. The device service, on loopback, on a free port, with a fresh config folder.
  Daemon daemon;
  std::printf("demo: starting %s (synthetic street scene %s @ %.3g fps, %s camera, backend %s, stereo %s)\n",
              daemon_path.c_str(), size.c_str(), fps, rectified_camera ? "rectified" : "unrectified", backend.c_str(),
              stereo.c_str());
  std::vector<std::string> args = {daemon_path, "--source", "synthetic", "--size", size, "--fps", std::to_string(fps),
                                   "--backend", backend, "--stereo", stereo, "--listen", "tcp://127.0.0.1:0",
                                   "--discovery-port", "off", "--config-dir", work + "/config", "--ready-file", ready,
                                   "--frame-deadline-ms", std::to_string(deadline_ms)};
  if (!rectified_camera) args.push_back("--unrectified");
  const std::int64_t t_spawn_ns = capture::unix_now_ns();
  Status s = daemon.start(args, out + "/depthcued.log");
  if (!s.is_ok()) return fail(s.message());
  const auto t_ready = Clock::now() + std::chrono::seconds(20);
  while (!file_exists(ready)) {
    if (!daemon.running())
      return fail("depthcued exited (status " + std::to_string(daemon.exit_status()) + "); see " + out + "/depthcued.log");
    if (Clock::now() > t_ready || g_interrupted.load()) return fail("depthcued did not come up within 20 s");
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::string uri;
  try {
    uri = nlohmann::json::parse(read_text(ready)).at("control_uri").get<std::string>();
  } catch (const std::exception& e) {
    return fail(std::string("bad ready file: ") + e.what());
  }

  // 2. The host-SDK client.
  host::ConnectOptions co;
  co.client_name = "depthcue-demo";
  auto dev = host::Device::connect(uri, co, &s);
  if (!dev) return fail(s.to_string());
  const auto info = dev->info();
  std::printf("demo: connected to %s: %s %s, %s, backend %s\n", uri.c_str(), info.identity.model.c_str(),
              info.identity.serial.c_str(), info.source.c_str(), info.backend.c_str());
  dev->set_event_callback([](const protocol::Event& e) {
    if (e.kind != protocol::Event::Kind::kStreamState) std::printf("demo: event: %s\n", e.describe().c_str());
  });
  // The ball rolls 10 to 20 m away: focus on it first, on the near kerb later.
  if (Status f = dev->set_focus_distance_m(15.0f); !f.is_ok()) return fail("set focus: " + f.to_string());

  const bool jpeg = info.capabilities.has_codec(protocol::Codec::kJpeg);
  const std::string ext = jpeg ? ".jpg" : ".ppm";
  HostStats hs;
  std::mutex pair_mu;
  std::map<std::uint64_t, host::Frame> raw_by_seq;  // the latest few raw frames, by output sequence
  host::Frame last_enhanced, last_raw_match;
  bool have_pair = false;
  int saved = 0;
  std::string save_error;

  protocol::SubscribeOptions eo;
  eo.stream = protocol::StreamKind::kEnhanced;
  eo.codec = jpeg ? protocol::Codec::kJpeg : protocol::Codec::kRaw;
  eo.queue_depth = 4;
  protocol::SubscribeOptions ro = eo;
  ro.stream = protocol::StreamKind::kRawLeft;
  auto on_raw = [&](const host::Frame& f) {
    std::lock_guard<std::mutex> lock(pair_mu);
    raw_by_seq[f.meta.output_sequence] = f;
    while (raw_by_seq.size() > 8) raw_by_seq.erase(raw_by_seq.begin());
    std::lock_guard<std::mutex> l2(hs.mu);
    ++hs.raw;
  };
  std::atomic<std::int64_t> first_frame_ns{0}, first_enhanced_ns{0};
  auto on_enhanced = [&](const host::Frame& f) {
    std::int64_t none = 0;
    first_frame_ns.compare_exchange_strong(none, f.receive_time_unix_ns);
    none = 0;
    if (!f.meta.plain) first_enhanced_ns.compare_exchange_strong(none, f.receive_time_unix_ns);
    {
      std::lock_guard<std::mutex> lock(hs.mu);
      ++hs.enhanced;
      hs.transport_ms_sum += f.transport_ms();
      hs.e2e_ms_sum += f.end_to_end_ms();
      ++hs.samples;
      hs.device_drops = f.meta.subscription_dropped_frames;
    }
    std::lock_guard<std::mutex> lock(pair_mu);
    if (saved < max_saved && !f.meta.plain) {
      char name[64];
      std::snprintf(name, sizeof name, "/enhanced_%04d%s", saved, ext.c_str());
      Status w = host::write_frame(f, out + name);
      if (!w.is_ok()) save_error = w.message();
      else ++saved;
    }
    if (f.meta.plain) return;  // the cold-start picture: not for the before/after
    last_enhanced = f;
    auto it = raw_by_seq.find(f.meta.output_sequence);
    if (it != raw_by_seq.end()) {
      last_raw_match = it->second;
      have_pair = true;
    }
  };
  auto raw_sub = dev->subscribe(ro, on_raw, &s);
  if (!raw_sub) return fail("subscribe raw: " + s.to_string());
  auto enh_sub = dev->subscribe(eo, on_enhanced, &s);
  if (!enh_sub) return fail("subscribe enhanced: " + s.to_string());

  // 3. Live statistics once a second; the focus moves half-way through.
  const auto t0 = Clock::now();
  bool moved = false;
  std::uint64_t last_enh = 0;
  auto t_last = t0;
  protocol::Statistics st;
  while (!g_interrupted.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
    const double t = std::chrono::duration<double>(Clock::now() - t0).count();
    if (!daemon.running()) return fail("depthcued stopped unexpectedly; see " + out + "/depthcued.log");
    if (!moved && t >= duration_s / 2) {
      moved = true;
      std::uint64_t gen = 0;
      protocol::ConfigUpdate u;
      u.focus_distance_m(6.0f);
      if (Status f = dev->set_config(u, nullptr, &gen); f.is_ok())
        std::printf("demo: focus -> 6 m (configuration generation %llu)\n", static_cast<unsigned long long>(gen));
    }
    if (Status g = dev->get_statistics(&st); !g.is_ok()) {
      std::printf("demo: statistics: %s\n", g.to_string().c_str());
      continue;
    }
    std::uint64_t enh;
    double tr = 0, e2e = 0, drops;
    {
      std::lock_guard<std::mutex> lock(hs.mu);
      enh = hs.enhanced;
      if (hs.samples) {
        tr = hs.transport_ms_sum / hs.samples;
        e2e = hs.e2e_ms_sum / hs.samples;
      }
      hs.transport_ms_sum = hs.e2e_ms_sum = 0;
      hs.samples = 0;
      drops = static_cast<double>(hs.device_drops);
    }
    const double dt = std::chrono::duration<double>(Clock::now() - t_last).count();
    t_last = Clock::now();
    const double host_fps = (enh - last_enh) / dt;
    last_enh = enh;
    std::string stages;
    for (const auto& x : st.stages) {
      char b[64];
      std::snprintf(b, sizeof b, " %s %.1f", x.name.c_str(), x.mean_ms);
      stages += b;
    }
    std::printf("[%4.1f s] camera %.1f fps, processed %.1f fps, received %.1f fps | device %.0f ms, transport %.2f ms, "
                "capture->host %.0f ms | drops: before processing %llu, slow client %.0f | stages ms:%s\n",
                t, st.capture_fps, st.processed_fps, host_fps, st.device_latency_mean_ms, tr, e2e,
                static_cast<unsigned long long>(st.frames_dropped_before_processing), drops, stages.c_str());
    std::fflush(stdout);
    if (t >= duration_s) break;
  }

  // 4. The before/after image, the refined disparity, a summary; then stop.
  enh_sub->cancel();
  raw_sub->cancel();
  int rc = 0;
  {
    std::lock_guard<std::mutex> lock(pair_mu);
    if (!have_pair) {
      rc = fail("no enhanced frame arrived with its raw frame (is the machine very busy? see " + out + "/depthcued.log)");
    } else {
      ImageU8 before, after;
      Status a = last_raw_match.to_rgb(&before);
      if (a.is_ok()) a = last_enhanced.to_rgb(&after);
      if (a.is_ok()) a = host::write_side_by_side(before, after, out + "/before_after" + ext);
      if (!a.is_ok()) rc = fail("before/after: " + a.message());
      else
        std::printf("demo: wrote %s/before_after%s (left: camera, right: depthcue; frame %llu, generation %llu)\n",
                    out.c_str(), ext.c_str(), static_cast<unsigned long long>(last_enhanced.meta.output_sequence),
                    static_cast<unsigned long long>(last_enhanced.meta.config_generation));
    }
  }
  host::Frame disp;
  if (rc == 0 && dev->snapshot(protocol::StreamKind::kDisparity, protocol::Codec::kRaw, &disp).is_ok() &&
      host::write_frame(disp, out + "/disparity.pfm").is_ok())
    std::printf("demo: wrote %s/disparity.pfm (refined disparity, px)\n", out.c_str());
  if (!save_error.empty()) std::printf("demo: saving frames: %s\n", save_error.c_str());
  // What ran, how good its depth is, and how fast the first pictures came.
  if (dev->get_statistics(&st).is_ok()) {
    std::printf("demo: stereo matcher %s%s, disparity from %s, bad-2.0 against the ground truth %s\n",
                st.matcher.empty() ? "none" : st.matcher.c_str(),
                st.rectifying ? " on the rectified pair" : " (frames not rectified)",
                protocol::to_string(st.disparity_source),
                st.disparity_bad2_percent < 0 ? "unknown" : (std::to_string(st.disparity_bad2_percent).substr(0, 5) + " %").c_str());
  }
  if (first_frame_ns.load() > 0)
    std::printf("demo: cold start: daemon start -> first picture %.2f s, -> first enhanced picture %s\n",
                (first_frame_ns.load() - t_spawn_ns) / 1e9,
                first_enhanced_ns.load() > 0 ? (std::to_string((first_enhanced_ns.load() - t_spawn_ns) / 1e9).substr(0, 4) + " s").c_str() : "none");
  if (!st.matcher.empty()) {
    capture::SourceOptions so;
    if (std::sscanf(size.c_str(), "%dx%d", &so.width, &so.height) == 2) {
      so.fps = 1000;
      so.unrectified = !rectified_camera;
      so.calibration_out = work + "/demo-calibration.yaml";
      double bad2 = -1;
      Status m = matched_beside_truth(out, so, st.matcher, protocol::StereoSettings{}.max_disparity_px, &bad2);
      if (m)
        std::printf("demo: wrote %s/matched_disparity.pfm beside %s/ground_truth.pfm%s (first frame, %s matcher "
                    "here: bad-2.0 %.1f %%)\n",
                    out.c_str(), out.c_str(), file_exists(out + "/matched_vs_truth.png") ? " and matched_vs_truth.png" : "",
                    st.matcher.c_str(), bad2);
      else
        std::printf("demo: matched disparity beside the ground truth: %s\n", m.to_string().c_str());
    }
  }
  std::printf("demo: wrote %d enhanced frames (%s/enhanced_*%s)\n", saved, out.c_str(), ext.c_str());
  {
    nlohmann::json summary = nlohmann::json::parse(protocol::to_json(st));
    summary["demo"] = {{"uri", uri},
                       {"size", size},
                       {"duration_s", duration_s},
                       {"enhanced_saved", saved},
                       {"frames_received", hs.enhanced},
                       {"unrectified_camera", !rectified_camera},
                       {"first_frame_s", first_frame_ns.load() > 0 ? (first_frame_ns.load() - t_spawn_ns) / 1e9 : -1.0},
                       {"first_enhanced_s",
                        first_enhanced_ns.load() > 0 ? (first_enhanced_ns.load() - t_spawn_ns) / 1e9 : -1.0}};
    const std::string text = summary.dump(1) + "\n";
    (void)io::write_file_atomically(out + "/demo_stats.json", text.data(), text.size());
  }
  dev.reset();
  const int drc = daemon.stop();
  std::printf("demo: depthcued stopped (status %d); done\n", drc);
  if (drc != 0 && rc == 0) rc = fail("depthcued did not stop cleanly (status " + std::to_string(drc) + ")");
  // The daemon's config folder is temporary.
  remove_tree(work);
  return rc;
}
