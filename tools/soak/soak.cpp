#include "soak.h"

#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <thread>
#include <vector>

#include "child_process.h"
#include "depthcue/host/device.h"
#include "depthcue/protocol/adapter.h"
#include "growth.h"
#include "loopback_namespace.h"
#include "proc_stats.h"
#include "raw_client.h"
#include "save_kill.h"
#include "sequence_check.h"
#include "soak_report.h"

namespace depthcue::soak {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;
using std::chrono::seconds;

// The soak's own connections to the device under test, all on its first listener
// (127.0.0.1): the monitor, the configuration changer and the two clients that
// keep up. Quiet points wait for exactly these.
constexpr int kFixedConnections = 4;
// The camera's serial; the device's source names it.
const char* const kCameraSerial = "SOAK01";

// A short error list: the first few of each kind, and how many in all.
class Errors {
 public:
  void add(const std::string& what) {
    std::lock_guard<std::mutex> lock(mu_);
    ++count_;
    if (first_.size() < 12) first_.push_back(what);
  }
  int count() const {
    std::lock_guard<std::mutex> lock(mu_);
    return count_;
  }
  std::vector<std::string> first() const {
    std::lock_guard<std::mutex> lock(mu_);
    return first_;
  }

 private:
  mutable std::mutex mu_;
  int count_ = 0;
  std::vector<std::string> first_;
};

// Counts by name (thread-safe).
class Tally {
 public:
  void add(const std::string& name, int n = 1) {
    std::lock_guard<std::mutex> lock(mu_);
    counts_[name] += n;
  }
  std::map<std::string, long> counts() const {
    std::lock_guard<std::mutex> lock(mu_);
    return counts_;
  }

 private:
  mutable std::mutex mu_;
  std::map<std::string, long> counts_;
};

// The run's clock and its phases, shared by every actor.
struct Run {
  Clock::time_point t0;
  double duration_s = 0;
  std::atomic<bool> stop{false};   // the end: every actor finishes its action and returns
  std::atomic<bool> quiet{false};  // a quiet point: the churning actors wait, disconnected
  double now_s() const { return std::chrono::duration<double>(Clock::now() - t0).count(); }
  // Sleeps `d`, returning early (false) when the run stops.
  bool sleep(milliseconds d) const {
    const auto end = Clock::now() + d;
    while (Clock::now() < end) {
      if (stop) return false;
      std::this_thread::sleep_for(std::min<Clock::duration>(milliseconds(50), end - Clock::now()));
    }
    return !stop;
  }
  // Waits while a quiet point holds; false when the run stops.
  bool wait_not_quiet() const {
    while (quiet && !stop) std::this_thread::sleep_for(milliseconds(50));
    return !stop;
  }
};

std::unique_ptr<host::Device> connect(const std::string& uri, const std::string& name, bool reconnect, Status* s) {
  host::ConnectOptions c;
  c.client_name = name;
  c.reconnect = reconnect;
  c.connect_timeout = milliseconds(5000);
  c.request_timeout = milliseconds(10000);
  return host::Device::connect(uri, c, s);
}

// --- the clients that keep up ------------------------------------------------

class KeepingUpClient {
 public:
  KeepingUpClient(std::string name, protocol::StreamKind stream, protocol::Codec codec)
      : name_(std::move(name)), stream_(stream), codec_(codec) {}

  Status start(const std::string& uri, Run& run) {
    Status s;
    dev_ = connect(uri, "depthcue-soak " + name_, false, &s);
    if (!dev_) return s;
    protocol::SubscribeOptions o;
    o.stream = stream_;
    o.codec = codec_;
    o.queue_depth = protocol::kMaxQueueDepth;
    sub_ = dev_->subscribe(o, &s, 64);
    if (!sub_) return s;
    thread_ = std::thread([this, &run] { loop(run); });
    return Status::ok();
  }

  void finish() {
    if (thread_.joinable()) thread_.join();
    r_.host_dropped = sub_ ? sub_->dropped_on_host() : 0;
    r_.ended_early = sub_ && sub_->ended();
    r_.connection_lost = dev_ && dev_->state() != host::ConnectionState::kConnected;
    sub_.reset();
    dev_.reset();
    r_.frames = check_.frames();
    r_.stale = check_.stale();
    r_.gaps = check_.gaps();
    r_.lost = check_.lost();
    r_.out_of_order = check_.out_of_order();
    r_.stale_out_of_place = check_.stale_out_of_place();
    r_.first_sequence = check_.first();
    r_.last_sequence = check_.last();
  }

  const KeepingUpResult& result() const { return r_; }

 private:
  void loop(Run& run) {
    r_.name = name_;
    r_.stream = protocol::to_string(stream_);
    r_.codec = protocol::to_string(codec_);
    host::Frame f;
    auto last = Clock::now();
    while (!run.stop) {
      if (!sub_->next(&f, milliseconds(200))) {
        if (sub_->ended()) return;
        continue;
      }
      const auto now = Clock::now();
      if (check_.frames() > 0 && !f.meta.stale)
        r_.longest_wait_s = std::max(r_.longest_wait_s, std::chrono::duration<double>(now - last).count());
      if (!f.meta.stale) last = now;
      const std::uint64_t gaps_before = check_.gaps(), last_before = check_.last();
      check_.add(f.meta.output_sequence, f.meta.stale);
      if (check_.gaps() > gaps_before && r_.first_gap.empty())
        r_.first_gap = "output_sequence " + std::to_string(f.meta.output_sequence) + " after " +
                       std::to_string(last_before) + ", at " + std::to_string(run.now_s()) + " s";
      r_.device_dropped = f.meta.subscription_dropped_frames;
      r_.plain += f.meta.plain;
    }
  }

  std::string name_;
  protocol::StreamKind stream_;
  protocol::Codec codec_;
  std::unique_ptr<host::Device> dev_;
  std::unique_ptr<host::Subscription> sub_;
  std::thread thread_;
  SequenceCheck check_;
  KeepingUpResult r_;
};

// --- the configuration changer ------------------------------------------------

class ConfigChanger {
 public:
  Status start(const std::string& uri, Run& run, unsigned seed) {
    Status s;
    dev_ = connect(uri, "depthcue-soak config", false, &s);
    if (!dev_) return s;
    rng_.seed(seed);
    thread_ = std::thread([this, &run] { loop(run); });
    return Status::ok();
  }
  void finish() {
    if (thread_.joinable()) thread_.join();
    dev_.reset();
  }
  ConfigCounts counts() const {
    ConfigCounts c = counts_;
    c.unexpected = errors_.count();
    c.errors = errors_.first();
    return c;
  }

 private:
  void expect_ok(const Status& s, const std::string& what, long* counter) {
    if (s.is_ok()) ++*counter;
    else errors_.add(what + ": " + s.to_string());
  }

  void loop(Run& run) {
    std::uniform_real_distribution<float> u(0, 1);
    double next_save = 10, next_reconfig = 15, next_reset = 60;
    int levels = 5, disparities = 64;
    bool paper = false, temporal = true;
    while (run.wait_not_quiet() && run.sleep(milliseconds(200))) {
      if (run.quiet) continue;
      const double t = run.now_s();
      if (t >= next_save) {
        next_save = t + 10;
        expect_ok(dev_->save(), "save", &counts_.saves);
        continue;
      }
      if (t >= next_reset) {
        next_reset = t + 60;
        expect_ok(dev_->reset(), "reset", &counts_.resets);
        levels = 5;
        continue;
      }
      if (t >= next_reconfig) {
        next_reconfig = t + 15;
        levels = levels == 5 ? 3 : levels + 1;  // 3, 4, 5, 3, ...
        disparities = disparities == 64 ? 32 : disparities + 16;
        expect_ok(dev_->set({"decomposition.levels=" + std::to_string(levels),
                             "stereo.max_disparity_px=" + std::to_string(disparities)}),
                  "reconfiguration", &counts_.reconfigurations);
        continue;
      }
      switch (rng_() % 10) {
        case 0:
          expect_ok(dev_->set_focus_distance_m(1 + 19 * u(rng_)), "focus", &counts_.sets);
          break;
        case 1: {
          static const char* const effects[] = {"dof", "contrast", "usm", "desat"};
          expect_ok(dev_->set_effect(effects[rng_() % 4], rng_() % 2), "effect", &counts_.sets);
          break;
        }
        case 2:
          expect_ok(dev_->set({"dof.aperture_mm=" + std::to_string(20 * u(rng_)),
                               "contrast.gamma=" + std::to_string(1 + u(rng_)) + "," + std::to_string(1 + u(rng_))}),
                    "aperture and gains", &counts_.sets);
          break;
        case 3:
          expect_ok(dev_->set({"usm.rho_l_per_px=" + std::to_string(10 * u(rng_)),
                               "desat.xi=" + std::to_string(0.5 + 5 * u(rng_))}),
                    "usm and desat", &counts_.sets);
          break;
        case 4:
          paper = !paper;
          expect_ok(dev_->set_refinement(paper ? Refinement::kPaper : Refinement::kFillMedian), "refinement",
                    &counts_.sets);
          break;
        case 5:
          temporal = !temporal;
          expect_ok(dev_->set_temporal_filter(temporal), "temporal filter", &counts_.sets);
          break;
        case 6: {
          // A bad value: refused naming the field, and nothing changes.
          std::uint64_t before = 0, after = 0;
          protocol::DeviceConfig c;
          Status g = dev_->get_config(&c, &before);
          const Status s = dev_->set({"dof.aperture_mm=-1"});
          Status g2 = dev_->get_config(&c, &after);
          if (g.is_ok() && g2.is_ok() && s.code() == StatusCode::kInvalidArgument &&
              s.message().find("dof.aperture_mm") != std::string::npos && after == before)
            ++counts_.refused_as_expected;
          else
            errors_.add("a refused value: " + s.to_string());
          break;
        }
        case 7: {
          // A conditional set made against an old generation: kAborted.
          std::uint64_t gen = 0;
          protocol::DeviceConfig c;
          if (!dev_->get_config(&c, &gen).is_ok() || gen < 2) break;
          protocol::ConfigUpdate up;
          up.focus_distance_m(5.0f);
          up.if_generation = gen - 1;
          const Status s = dev_->set_config(up);
          if (s.code() == StatusCode::kAborted) ++counts_.aborted_as_expected;
          else errors_.add("a stale conditional set: " + s.to_string());
          break;
        }
        default: {
          protocol::Statistics st;
          expect_ok(dev_->get_statistics(&st), "statistics", &counts_.reads);
          break;
        }
      }
    }
  }

  std::unique_ptr<host::Device> dev_;
  std::thread thread_;
  std::mt19937 rng_;
  ConfigCounts counts_;
  Errors errors_;
};

// --- churning SDK clients -----------------------------------------------------

class ChurnWorker {
 public:
  ChurnWorker(std::string uri, unsigned seed, Tally& tally, Errors& errors)
      : uri_(std::move(uri)), rng_(seed), tally_(tally), errors_(errors) {}
  void start(Run& run) {
    thread_ = std::thread([this, &run] { loop(run); });
  }
  void finish() {
    if (thread_.joinable()) thread_.join();
  }

 private:
  milliseconds random_ms(int lo, int hi) { return milliseconds(lo + static_cast<int>(rng_() % (hi - lo + 1))); }

  protocol::SubscribeOptions random_options() {
    protocol::SubscribeOptions o;
    switch (rng_() % 5) {
      case 0: o.stream = protocol::StreamKind::kEnhanced; o.codec = protocol::Codec::kRaw; break;
      case 1: o.stream = protocol::StreamKind::kEnhanced; o.codec = protocol::Codec::kJpeg; o.jpeg_quality = 70; break;
      case 2: o.stream = protocol::StreamKind::kRawLeft; o.codec = protocol::Codec::kRaw; break;
      case 3: o.stream = protocol::StreamKind::kRawLeft; o.codec = protocol::Codec::kJpeg; o.jpeg_quality = 70; break;
      default: o.stream = protocol::StreamKind::kDisparity; o.codec = protocol::Codec::kRaw; break;
    }
    static const float rates[] = {0, 0, 2, 5};
    o.max_rate_fps = rates[rng_() % 4];
    o.queue_depth = 1 + static_cast<int>(rng_() % 4);
    if (rng_() % 8 == 0) o.max_frames = 1 + rng_() % 5;
    return o;
  }

  void loop(Run& run) {
    while (run.wait_not_quiet() && !run.stop) {
      one(run);
      run.sleep(random_ms(0, 400));
    }
  }

  void one(Run& run) {
    Status s;
    auto dev = connect(uri_, "depthcue-soak churn", false, &s);
    if (!dev) {
      errors_.add("connect: " + s.to_string());
      tally_.add("connect_failed");
      return;
    }
    tally_.add("connections");
    host::Frame f;
    const int action = static_cast<int>(rng_() % 6);
    auto subscribe = [&](const protocol::SubscribeOptions& o, int host_depth) {
      auto sub = dev->subscribe(o, &s, host_depth);
      if (!sub) {
        errors_.add("subscribe " + std::string(protocol::to_string(o.stream)) + ": " + s.to_string());
        tally_.add("subscribe_failed");
      }
      return sub;
    };
    auto read_for = [&](host::Subscription& sub, milliseconds d) {
      const auto end = Clock::now() + d;
      while (Clock::now() < end && !run.stop && !run.quiet)
        if (sub.next(&f, milliseconds(100))) tally_.add("frames");
    };
    switch (action) {
      case 0: {  // watch, then drop
        tally_.add("watch");
        if (auto sub = subscribe(random_options(), 4)) read_for(*sub, random_ms(1000, 4000));
        break;
      }
      case 1: {  // stall: subscribe, read nothing for seconds, then a little, then drop
        tally_.add("stall");
        protocol::SubscribeOptions o = random_options();
        o.queue_depth = 1;
        o.max_frames = 0;
        if (auto sub = subscribe(o, 1)) {
          run.sleep(random_ms(2000, 5000));
          read_for(*sub, milliseconds(500));
          if (sub->dropped_on_host() > 0) tally_.add("stall_dropped_on_host", static_cast<int>(sub->dropped_on_host()));
        }
        break;
      }
      case 2: {  // snapshots and statistics
        tally_.add("snapshot");
        static const protocol::StreamKind streams[] = {protocol::StreamKind::kEnhanced, protocol::StreamKind::kRawLeft,
                                                    protocol::StreamKind::kDisparity};
        const Status r = dev->snapshot(streams[rng_() % 3], protocol::Codec::kRaw, &f, milliseconds(5000));
        // A snapshot while the camera is lost is the stale frame; one the device has
        // none for yet times out: both are answers, not errors.
        if (r.is_ok()) tally_.add("snapshot_frames");
        else if (r.code() != StatusCode::kTimeout && r.code() != StatusCode::kUnavailable)
          errors_.add("snapshot: " + r.to_string());
        protocol::Statistics st;
        if (const Status g = dev->get_statistics(&st); !g.is_ok()) errors_.add("statistics: " + g.to_string());
        break;
      }
      case 3: {  // several subscriptions at once, cancelled one by one
        tally_.add("multi");
        std::vector<std::unique_ptr<host::Subscription>> subs;
        for (int i = 0; i < 3; ++i)
          if (auto sub = subscribe(random_options(), 2)) subs.push_back(std::move(sub));
        for (auto& sub : subs) read_for(*sub, random_ms(300, 1000));
        while (!subs.empty()) subs.pop_back();
        break;
      }
      case 4: {  // a slow callback (its own thread; it loses frames, nothing else does)
        tally_.add("slow_callback");
        std::atomic<int> got{0};
        auto sub = dev->subscribe(
            random_options(),
            [&got](const host::Frame&) {
              ++got;
              std::this_thread::sleep_for(milliseconds(300));
            },
            &s);
        if (!sub) {
          errors_.add("subscribe (callback): " + s.to_string());
          tally_.add("subscribe_failed");
          break;
        }
        run.sleep(random_ms(1000, 3000));
        sub.reset();
        tally_.add("frames", got.load());
        break;
      }
      default: {  // subscribe and cancel in quick succession
        tally_.add("resubscribe");
        for (int i = 0; i < 5 && !run.stop; ++i) {
          auto sub = subscribe(random_options(), 2);
          if (sub && sub->next(&f, milliseconds(300))) tally_.add("frames");
        }
        break;
      }
    }
    // Dropped, whatever is still on its way to it.
    dev.reset();
  }

  std::string uri_;
  std::mt19937 rng_;
  Tally& tally_;
  Errors& errors_;
  std::thread thread_;
};

// --- misbehaving raw clients ----------------------------------------------------

class RawWorker {
 public:
  RawWorker(std::string uri, unsigned seed, Tally& tally, Errors& errors)
      : uri_(std::move(uri)), rng_(seed), tally_(tally), errors_(errors) {}
  void start(Run& run) {
    thread_ = std::thread([this, &run] { loop(run); });
  }
  void finish() {
    if (thread_.joinable()) thread_.join();
  }

 private:
  void loop(Run& run) {
    while (run.wait_not_quiet() && !run.stop) {
      const auto b = static_cast<RawBehaviour>(rng_() % kRawBehaviours);
      const milliseconds hold(500 + rng_() % 3500);
      const Status s = run_raw_client(uri_, b, hold, rng_);
      tally_.add(to_string(b));
      if (!s.is_ok()) errors_.add(std::string(to_string(b)) + ": " + s.to_string());
      run.sleep(milliseconds(rng_() % 300));
    }
  }
  std::string uri_;
  std::mt19937 rng_;
  Tally& tally_;
  Errors& errors_;
  std::thread thread_;
};

// --- the monitor: /proc and the device's statistics, every second ---------------

class Monitor {
 public:
  Status start(const std::string& uri, pid_t pid, Run& run) {
    Status s;
    dev_ = connect(uri, "depthcue-soak monitor", false, &s);
    if (!dev_) return s;
    pid_ = pid;
    thread_ = std::thread([this, &run] { loop(run); });
    return Status::ok();
  }
  void finish() {
    if (thread_.joinable()) thread_.join();
  }
  host::Device& device() { return *dev_; }
  void close() { dev_.reset(); }

  std::vector<SampleRow> rows() const {
    std::lock_guard<std::mutex> lock(mu_);
    return rows_;
  }
  bool daemon_died() const { return died_; }
  // The last statistics read.
  protocol::Statistics last() const {
    std::lock_guard<std::mutex> lock(mu_);
    return last_;
  }
  // Reads the statistics now (any thread).
  bool statistics(protocol::Statistics* out) {
    if (!dev_->get_statistics(out).is_ok()) return false;
    std::lock_guard<std::mutex> lock(mu_);
    last_ = *out;
    return true;
  }

 private:
  void loop(Run& run) {
    auto next = Clock::now();
    while (!run.stop) {
      next += seconds(1);
      SampleRow row;
      if (!sample_process(pid_, run.now_s(), &row.resources)) {
        died_ = true;
        return;
      }
      protocol::Statistics st;
      if (statistics(&st)) {
        row.connections = static_cast<int>(st.connections.size());
        row.frames_processed = st.frames_processed;
        row.camera_connected = st.camera_connected;
        row.frame_queue_bytes = st.frame_queue_bytes;
        row.processed_fps = st.processed_fps;
        row.statistics = true;
      }
      row.quiet = run.quiet;
      {
        std::lock_guard<std::mutex> lock(mu_);
        rows_.push_back(row);
      }
      std::this_thread::sleep_until(next);
    }
  }

  std::unique_ptr<host::Device> dev_;
  pid_t pid_ = -1;
  std::thread thread_;
  mutable std::mutex mu_;
  std::vector<SampleRow> rows_;
  protocol::Statistics last_;
  std::atomic<bool> died_{false};
};

// Waits (bounded) until `pred` holds, polling every 100 ms.
bool wait_for(milliseconds limit, const std::function<bool()>& pred) {
  const auto end = Clock::now() + limit;
  while (Clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(milliseconds(100));
  }
  return pred();
}

std::vector<std::string> camera_args(const SoakOptions& o) {
  return {o.fake_camera, "-i", "127.0.0.1", "-s", kCameraSerial};
}

// One loss of the camera and its return; the cycle's record.
CameraCycle lose_camera(Run& run, ChildProcess& camera, const SoakOptions& o, Monitor& mon) {
  CameraCycle c;
  c.killed_at_s = run.now_s();
  protocol::Statistics st;
  mon.statistics(&st);
  const std::uint64_t processed_before = st.frames_processed;
  camera.kill_hard();
  const auto t_kill = Clock::now();
  if (!wait_for(seconds(20), [&] { return mon.statistics(&st) && !st.camera_connected; })) {
    c.error = "the device did not report the camera lost within 20 s";
  }
  c.lost_after_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_kill).count();
  c.lost_reported = c.error.empty();
  run.sleep(milliseconds(1000));
  const auto t_back = Clock::now();
  if (Status s = camera.start(camera_args(o), o.out_dir + "/camera.log"); !s.is_ok()) {
    c.error = s.message();
    return c;
  }
  if (!wait_for(seconds(30), [&] { return mon.statistics(&st) && st.camera_connected; })) {
    if (c.error.empty()) c.error = "the device did not report the camera back within 30 s";
    return c;
  }
  c.back_after_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_back).count();
  const std::uint64_t processed_back = st.frames_processed;
  c.frames_after = wait_for(seconds(15), [&] {
    return mon.statistics(&st) && st.frames_processed > std::max(processed_back, processed_before) + 2;
  });
  if (!c.frames_after && c.error.empty()) c.error = "no frame processed within 15 s of the camera's return";
  c.recovered = c.error.empty();
  return c;
}

// A quiet point: the churning actors stop and disconnect; once the device has only
// the soak's fixed connections (and the camera streams), 3 s of samples; the
// minimum of each (a leak raises the floor).
QuietPoint quiet_point(Run& run, Monitor& mon, pid_t pid, const char* name) {
  QuietPoint q;
  q.name = name;
  run.quiet = true;
  protocol::Statistics st;
  q.reached = wait_for(seconds(30), [&] {
    return mon.statistics(&st) && static_cast<int>(st.connections.size()) == kFixedConnections && st.camera_connected;
  });
  q.t_s = run.now_s();
  if (q.reached) {
    std::this_thread::sleep_for(milliseconds(1000));  // the last connections' threads end
    bool first = true;
    for (int i = 0; i < 4; ++i) {
      ResourceSample s;
      if (sample_process(pid, run.now_s(), &s)) {
        q.rss_kib = first ? s.rss_kib : std::min(q.rss_kib, s.rss_kib);
        q.fds = first ? s.fds : std::min(q.fds, s.fds);
        q.threads = first ? s.threads : std::min(q.threads, s.threads);
        first = false;
      }
      std::this_thread::sleep_for(milliseconds(1000));
    }
    mon.statistics(&st);
    q.connections = static_cast<int>(st.connections.size());
  }
  run.quiet = false;
  return q;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

int run_soak(const SoakOptions& o) {
  SoakResult r;
  r.options = o;
  r.started_utc = utc_now();
  if (::access(o.depthcued.c_str(), X_OK) != 0) {
    std::fprintf(stderr, "depthcue-soak: %s is not an executable\n", o.depthcued.c_str());
    return 77;
  }
  if (::access(o.fake_camera.c_str(), X_OK) != 0) {
    std::fprintf(stderr, "depthcue-soak: skipped: %s (aravis-tools) is not installed\n", o.fake_camera.c_str());
    return 77;
  }
  // Before any thread: the network namespace (127.0.0.1-3 of its own).
  if (o.use_namespace) {
    std::string why;
    if (!enter_loopback_namespace(2, &why)) {
      std::fprintf(stderr, "depthcue-soak: skipped: no network namespace of its own: %s\n", why.c_str());
      return 77;
    }
  }
  signal(SIGPIPE, SIG_IGN);
  if (Status s = make_dirs(o.out_dir + "/device/config"); !s.is_ok()) {
    std::fprintf(stderr, "depthcue-soak: %s\n", s.message().c_str());
    return 1;
  }
  {
    char host[256] = {0};
    ::gethostname(host, sizeof host - 1);
    r.host = host;
    r.cores = static_cast<int>(std::thread::hardware_concurrency());
    double load[3] = {0, 0, 0};
    if (FILE* f = std::fopen("/proc/loadavg", "r")) {
      if (std::fscanf(f, "%lf %lf %lf", &load[0], &load[1], &load[2]) != 3) load[0] = -1;
      std::fclose(f);
    }
    r.load_at_start = load[0];
  }

  // A corrupt configuration, written while the device is stopped (before its start).
  const std::string cfg = o.out_dir + "/device/config";
  ::unlink((cfg + "/config.json.corrupt").c_str());
  ::unlink((cfg + "/config.last-good.json").c_str());
  if (Status s = write_file(cfg + "/config.json", "{\"config\": {\"focus\": {\"distance_m\": "); !s.is_ok()) {
    std::fprintf(stderr, "depthcue-soak: %s\n", s.message().c_str());
    return 1;
  }

  ChildProcess camera;
  if (Status s = camera.start(camera_args(o), o.out_dir + "/camera.log"); !s.is_ok()) {
    std::fprintf(stderr, "depthcue-soak: %s\n", s.message().c_str());
    return 1;
  }
  const std::string ready = o.out_dir + "/device/ready.json";
  ::unlink(ready.c_str());
  ChildProcess daemon;
  const std::string source = "aravis:camera=" + std::string(kCameraSerial) + ",format=mono8,width=" +
                             std::to_string(o.width) + ",height=" + std::to_string(o.height) +
                             ",fps=" + std::to_string(o.fps) + ",loss_timeout_ms=1000,reconnect_ms=200";
  r.daemon_command = {o.depthcued, "--source", source, "--listen", "tcp://127.0.0.1:0", "--listen", "tcp://127.0.0.2:0",
                      "--listen", "tcp://127.0.0.3:0", "--discovery-port", "off", "--config-dir", cfg,
                      "--ready-file", ready, "--backend", "cpu", "--stereo", "opencv"};
  ::unlink((o.out_dir + "/device/depthcued.log").c_str());
  std::vector<std::string> daemon_env;
  if (!o.daemon_preload.empty()) daemon_env.push_back("LD_PRELOAD=" + o.daemon_preload);
  if (Status s = daemon.start(r.daemon_command, o.out_dir + "/device/depthcued.log", daemon_env); !s.is_ok()) {
    std::fprintf(stderr, "depthcue-soak: %s\n", s.message().c_str());
    return 1;
  }
  ReadyFile rf;
  if (Status s = wait_ready(ready, daemon, milliseconds(60000), std::chrono::microseconds(10000), &rf);
      !s.is_ok() || rf.control_uris.size() < 3) {
    std::fprintf(stderr, "depthcue-soak: %s (log: %s/device/depthcued.log)\n", s.message().c_str(),
                 o.out_dir.c_str());
    return 1;
  }
  Run run;
  run.t0 = Clock::now();
  run.duration_s = o.duration_s;

  Monitor mon;
  if (Status s = mon.start(rf.control_uris[0], daemon.pid(), run); !s.is_ok()) {
    std::fprintf(stderr, "depthcue-soak: the monitor cannot connect: %s\n", s.to_string().c_str());
    return 1;
  }
  r.startup_origin = mon.device().info().config_origin;
  r.startup_corrupt_said = r.startup_origin.rfind("defaults (", 0) == 0 &&
                           r.startup_origin.find("unusable") != std::string::npos;
  protocol::Statistics st;
  r.first_frame = wait_for(seconds(60), [&] { return mon.statistics(&st) && st.frames_processed > 0; });

  KeepingUpClient keep_a("keeps-up enhanced raw", protocol::StreamKind::kEnhanced, protocol::Codec::kRaw);
  KeepingUpClient keep_b("keeps-up raw-left jpeg", protocol::StreamKind::kRawLeft, protocol::Codec::kJpeg);
  ConfigChanger changer;
  Errors setup_errors;
  for (const Status& s : {keep_a.start(rf.control_uris[0], run), keep_b.start(rf.control_uris[0], run),
                          changer.start(rf.control_uris[0], run, o.seed)})
    if (!s.is_ok()) setup_errors.add(s.to_string());
  Tally churn_tally, raw_tally;
  Errors churn_errors, raw_errors;
  std::vector<std::unique_ptr<ChurnWorker>> churn;
  for (int i = 0; i < 3; ++i)
    churn.push_back(std::make_unique<ChurnWorker>(rf.control_uris[1], o.seed * 31 + i, churn_tally, churn_errors));
  RawWorker raw(rf.control_uris[2], o.seed * 37, raw_tally, raw_errors);
  for (auto& w : churn) w->start(run);
  raw.start(run);

  SaveKillResult save_kill;
  std::atomic<bool> save_kill_stop{false};
  std::thread save_kill_thread;
  if (o.save_kills > 0 || o.daemon_kill_loops > 0) {
    SaveKillOptions sk;
    sk.depthcued = o.depthcued;
    sk.store_saver = o.store_saver;
    sk.dir = o.out_dir + "/save-kill";
    sk.store_tries = o.save_kills;
    sk.daemon_loops = o.daemon_kill_loops;
    sk.time_limit_s = std::max(1.0, o.duration_s - 5);
    sk.seed = o.seed;
    save_kill_thread = std::thread([sk, &save_kill, &save_kill_stop] { save_kill = run_save_kill(sk, save_kill_stop); });
  }

  // The schedule: a quiet point after the warm-up and one at the end; the camera is
  // lost in the middle of the reference window, every 90 s after, and, where the
  // final window is long enough for it (40 s), in its middle too.
  const Windows w = windows_for(o.duration_s);
  std::vector<double> losses;
  const double ref_mid = (w.reference_begin_s + w.reference_end_s) / 2;
  const double final_mid = (w.final_begin_s + w.final_end_s) / 2 - 2;
  for (double t = ref_mid; t < w.final_begin_s; t += 90) losses.push_back(t);
  if (w.final_end_s - w.final_begin_s >= 40) losses.push_back(final_mid);
  auto until = [&](double t_s) {
    while (run.now_s() < t_s && !mon.daemon_died()) std::this_thread::sleep_for(milliseconds(100));
  };
  until(w.warmup_s);
  r.quiet.push_back(quiet_point(run, mon, daemon.pid(), "after the warm-up"));
  for (double t : losses) {
    until(t);
    if (mon.daemon_died()) break;
    r.cameras.push_back(lose_camera(run, camera, o, mon));
  }
  until(o.duration_s - 7);
  if (!mon.daemon_died()) r.quiet.push_back(quiet_point(run, mon, daemon.pid(), "at the end"));
  until(o.duration_s);
  r.elapsed_s = run.now_s();

  run.stop = true;
  save_kill_stop = true;
  for (auto& wk : churn) wk->finish();
  raw.finish();
  changer.finish();
  keep_a.finish();
  keep_b.finish();
  mon.finish();
  if (save_kill_thread.joinable()) save_kill_thread.join();
  r.daemon_died = mon.daemon_died();
  if (!r.daemon_died) {
    mon.statistics(&r.final_statistics);
    r.final_statistics_read = true;
  }
  mon.close();
  double load[3] = {0, 0, 0};
  if (FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(f, "%lf %lf %lf", &load[0], &load[1], &load[2]) != 3) load[0] = -1;
    std::fclose(f);
  }
  r.load_at_end = load[0];
  r.load_15min_at_end = load[2];

  // A clean stop: SIGTERM, exit 0, the ready file gone; then its saved file loads.
  daemon.signal(SIGTERM);
  r.daemon_exit_status = daemon.wait(milliseconds(20000));
  if (r.daemon_exit_status < 0) r.daemon_exit_status = daemon.kill_hard() + 1000;  // 1000 + : it had to be killed
  r.ready_file_removed = ::access(ready.c_str(), F_OK) != 0;
  {
    protocol::DeviceConfig c;
    const Status s = protocol::persisted_config_from_json(read_file(cfg + "/config.json"), &c);
    r.final_config_loads = s.is_ok();
    r.final_config_error = s.is_ok() ? "" : s.message();
  }
  camera.kill_hard();

  r.samples = mon.rows();
  r.keeping_up = {keep_a.result(), keep_b.result()};
  r.config = changer.counts();
  r.churn_counts = churn_tally.counts();
  r.churn_errors = churn_errors.first();
  r.churn_error_count = churn_errors.count();
  r.raw_counts = raw_tally.counts();
  r.raw_errors = raw_errors.first();
  r.raw_error_count = raw_errors.count();
  r.setup_errors = setup_errors.first();
  r.save_kill = save_kill;
  r.finished_utc = utc_now();
  return write_report(r);
}

}  // namespace depthcue::soak
