#include "save_kill.h"

#include <dirent.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "child_process.h"
#include "depthcue/host/device.h"
#include "depthcue/protocol/adapter.h"
#include "store_saver_protocol.h"

namespace depthcue::soak {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
  return v[std::min(v.size() - 1, rank > 0 ? rank - 1 : 0)];
}

// The temporary files of saves in `dir` (".config.json.<hex>.tmp" and the like).
std::vector<std::string> temporaries(const std::string& dir) {
  std::vector<std::string> names;
  if (DIR* d = ::opendir(dir.c_str())) {
    while (const dirent* e = ::readdir(d)) {
      const std::string name = e->d_name;
      if (name.size() > 4 && name[0] == '.' && name.compare(name.size() - 4, 4, ".tmp") == 0) names.push_back(name);
    }
    ::closedir(d);
  }
  return names;
}

bool lexists(const std::string& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0;
}

// A saver of one try: started on a config folder, it loads it and then changes
// and saves the configuration without pause, until it is killed.
class Saver {
 public:
  virtual ~Saver() = default;
  /// Starts on `cfg` (`dir`: for its own files); returns once it has loaded
  /// (*origin: what it says it loaded) and has completed one save while the
  /// changes go on. *start_ms: process start to loaded.
  virtual Status start_saving(const std::string& cfg, const std::string& dir, std::string* origin,
                              double* start_ms) = 0;
  /// kill -9, and what it completed (where it can tell).
  virtual void kill(std::uint64_t* saves, std::uint64_t* sets) = 0;
  /// One set (focus 2.5 m) and one save, then a clean stop.
  virtual Status seed(const std::string& cfg, const std::string& dir) = 0;
};

// depthcued, changed and saved by two SDK clients.
class DaemonSaver final : public Saver {
 public:
  explicit DaemonSaver(std::string exe) : exe_(std::move(exe)) {}
  ~DaemonSaver() override { stop_threads(); }

  Status start_saving(const std::string& cfg, const std::string& dir, std::string* origin,
                      double* start_ms) override {
    std::string uri;
    if (Status s = start(cfg, dir, &uri, start_ms); !s.is_ok()) return s;
    Status s;
    setter_ = connect(uri, &s);
    saver_ = setter_ ? connect(uri, &s) : nullptr;
    if (!saver_) return {s.code(), "cannot connect: " + s.message()};
    *origin = saver_->info().config_origin;
    set_thread_ = std::thread([this] {
      for (std::uint64_t i = 0; !done_; ++i) {
        if (!setter_->set({"focus.distance_m=" + std::to_string(store_saver::focus_value(i)),
                           std::string("dof.aperture_mm=") + (i % 2 ? "6" : "9")})
                 .is_ok())
          return;
        ++sets_;
      }
    });
    save_thread_ = std::thread([this] {
      while (!done_) {
        if (!saver_->save().is_ok()) return;
        std::lock_guard<std::mutex> lock(mu_);
        ++saves_;
        cv_.notify_all();
      }
    });
    std::unique_lock<std::mutex> lock(mu_);
    if (!cv_.wait_for(lock, milliseconds(10000), [&] { return saves_ > 0; }))
      return {StatusCode::kTimeout, "no save completed within 10 s"};
    return Status::ok();
  }

  void kill(std::uint64_t* saves, std::uint64_t* sets) override {
    p_.kill_hard();
    stop_threads();
    std::lock_guard<std::mutex> lock(mu_);
    *saves = saves_;
    *sets = sets_;
  }

  Status seed(const std::string& cfg, const std::string& dir) override {
    std::string uri;
    double ms = 0;
    Status s = start(cfg, dir, &uri, &ms);
    if (!s.is_ok()) return s;
    auto dev = connect(uri, &s);
    if (dev) s = dev->set({"focus.distance_m=2.5"});
    if (s.is_ok() && dev) s = dev->save();
    dev.reset();
    if (!s.is_ok()) return s;
    p_.signal(SIGTERM);
    if (p_.wait(milliseconds(15000)) != 0) return {StatusCode::kInternal, "depthcued did not stop cleanly"};
    return Status::ok();
  }

 private:
  Status start(const std::string& cfg, const std::string& dir, std::string* uri, double* start_ms) {
    const std::string ready = dir + "/ready.json";
    ::unlink(ready.c_str());
    const auto t = Clock::now();
    Status s = p_.start({exe_, "--source", "test-pattern", "--size", "64x48", "--fps", "5", "--stereo", "none",
                         "--backend", "cpu", "--listen", "tcp://127.0.0.1:0", "--discovery-port", "off",
                         "--config-dir", cfg, "--ready-file", ready, "--log-level", "warn", "--name",
                         "soak-save-kill"},
                        dir + "/depthcued.log");
    if (!s.is_ok()) return s;
    ReadyFile rf;
    if (s = wait_ready(ready, p_, milliseconds(30000), std::chrono::microseconds(500), &rf); !s.is_ok()) return s;
    *start_ms = ms_since(t);
    *uri = rf.control_uris.front();
    return Status::ok();
  }

  static std::unique_ptr<host::Device> connect(const std::string& uri, Status* s) {
    host::ConnectOptions c;
    c.client_name = "depthcue-soak save-kill";
    c.reconnect = false;
    c.request_timeout = milliseconds(5000);
    return host::Device::connect(uri, c, s);
  }

  void stop_threads() {
    done_ = true;
    if (set_thread_.joinable()) set_thread_.join();
    if (save_thread_.joinable()) save_thread_.join();
    setter_.reset();
    saver_.reset();
  }

  std::string exe_;
  ChildProcess p_;
  std::unique_ptr<host::Device> setter_, saver_;
  std::thread set_thread_, save_thread_;
  std::atomic<bool> done_{false};
  std::mutex mu_;
  std::condition_variable cv_;
  std::uint64_t saves_ = 0;
  std::atomic<std::uint64_t> sets_{0};
};

// depthcue-soak-store-saver: the configuration store alone.
class StoreSaver final : public Saver {
 public:
  explicit StoreSaver(std::string exe) : exe_(std::move(exe)) {}

  Status start_saving(const std::string& cfg, const std::string& dir, std::string* origin,
                      double* start_ms) override {
    const std::string marker = dir + "/saving";
    ::unlink(marker.c_str());
    const auto t = Clock::now();
    if (Status s = p_.start({exe_, cfg, marker}, dir + "/store-saver.log"); !s.is_ok()) return s;
    // It writes the marker (its load() origin) once its first save has completed.
    const auto end = t + milliseconds(10000);
    while (::access(marker.c_str(), F_OK) != 0) {
      if (!p_.running()) return {StatusCode::kUnavailable, "the store saver exited before its first save"};
      if (Clock::now() > end) return {StatusCode::kTimeout, "no save completed within 10 s"};
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    *start_ms = ms_since(t);
    *origin = read_file(marker);
    while (!origin->empty() && origin->back() == '\n') origin->pop_back();
    return Status::ok();
  }

  void kill(std::uint64_t* saves, std::uint64_t* sets) override {
    p_.kill_hard();
    *saves = *sets = 0;  // not known: it was killed
  }

  Status seed(const std::string& cfg, const std::string& dir) override {
    if (Status s = p_.start({exe_, cfg, dir + "/saving", "--once"}, dir + "/store-saver.log"); !s.is_ok()) return s;
    return p_.wait(milliseconds(15000)) == 0 ? Status::ok()
                                              : Status(StatusCode::kInternal, "the store saver's seed save failed");
  }

 private:
  std::string exe_;
  ChildProcess p_;
};

// One loop of tries with one kind of saver, in a folder of its own. Every try is
// claimed from `claimed` first, so that the loops of a kind together make `tries`.
class Loop {
 public:
  Loop(const SaveKillOptions& o, bool daemon, int index, int tries, std::atomic<int>& claimed,
       Clock::time_point deadline, const std::atomic<bool>& stop)
      : o_(o),
        daemon_(daemon),
        tries_(tries),
        claimed_(claimed),
        deadline_(deadline),
        stop_(stop),
        rng_(o.seed * 1000 + index + (daemon ? 500 : 0)) {
    dir_ = o.dir + (daemon ? "/depthcued" : "/store") + std::to_string(index);
    cfg_ = dir_ + "/config";
    config_json_ = cfg_ + "/config.json";
  }

  void run() {
    const auto t0 = Clock::now();
    if (Status s = make_dirs(cfg_); !s.is_ok()) {
      fail(s.message());
      return;
    }
    if (Status s = make_saver()->seed(cfg_, dir_); !s.is_ok()) {
      fail("seeding the configuration: " + s.message());
      return;
    }
    std::string expect = "saved";
    while (Clock::now() < deadline_ && !stop_ && claimed_.fetch_add(1) < tries_) {
      const auto t_try = Clock::now();
      if (!one_try(&expect)) break;
      tries_ms_.push_back(ms_since(t_try));
    }
    // The last kill's file, read by a start of the saver.
    if (r_.tries > 0) final_start(expect);
    r_.elapsed_s = ms_since(t0) / 1000;
  }

  const SaveKillCounts& result() const { return r_; }
  const std::vector<double>& tries_ms() const { return tries_ms_; }
  const std::vector<double>& start_ms() const { return start_ms_; }

 private:
  std::unique_ptr<Saver> make_saver() const {
    if (daemon_) return std::make_unique<DaemonSaver>(o_.depthcued);
    return std::make_unique<StoreSaver>(o_.store_saver);
  }

  void fail(const std::string& what) {
    ++r_.failure_count;
    if (r_.failures.size() < 20) r_.failures.push_back(std::string(daemon_ ? "depthcued" : "store") + ": " + what);
  }

  // What a start said it loaded, against what it should have: after a kill,
  // config.json ("saved (...)"); after a corrupt file, the last-good copy, saying
  // why, with the bad file kept. `after_kill`: the start checks a kill's file (not
  // the seed's).
  void check_origin(const std::string& origin, const std::string& expect, bool after_kill) {
    if (expect == "saved") {
      const bool ok = origin.rfind("saved (", 0) == 0;
      if (after_kill) {
        ++r_.restarts_checked;
        r_.restarts_saved += ok;
      }
      if (!ok) fail("after try " + std::to_string(r_.tries) + ": the start did not load config.json: " + origin);
      return;
    }
    // (The start has saved since: config.json is back, written anew.)
    if (origin.rfind("last-good (", 0) == 0 && origin.find("unusable") != std::string::npos &&
        lexists(config_json_ + ".corrupt"))
      ++r_.corrupt_recovered;
    else
      fail("corrupt config.json (" + expect + "): the start said '" + origin + "'" +
           (lexists(config_json_ + ".corrupt") ? "" : ", no config.json.corrupt"));
  }

  // Starts a saver; counts the temporaries of earlier kills that its load() did not
  // remove (those present before it started: its own saves make new ones).
  Status start(Saver& saver, std::string* origin, double* start_ms) {
    const std::vector<std::string> stale = temporaries(cfg_);
    Status s = saver.start_saving(cfg_, dir_, origin, start_ms);
    if (s.is_ok())
      for (const auto& name : stale)
        if (lexists(cfg_ + "/" + name)) ++r_.temporaries_left_at_start;
    return s;
  }

  bool one_try(std::string* expect) {
    auto saver = make_saver();
    std::string origin;
    double start_ms = 0;
    Status s = start(*saver, &origin, &start_ms);
    if (!s.is_ok()) {
      std::uint64_t a = 0, b = 0;
      saver->kill(&a, &b);
      fail("try " + std::to_string(r_.tries + 1) + ": " + s.message());
      return false;
    }
    start_ms_.push_back(start_ms);
    check_origin(origin, *expect, r_.tries > 0);
    *expect = "saved";
    std::uniform_int_distribution<int> delay(0, o_.max_kill_delay_us);
    std::this_thread::sleep_for(std::chrono::microseconds(delay(rng_)));
    std::uint64_t saves = 0, sets = 0;
    saver->kill(&saves, &sets);
    ++r_.tries;
    r_.saves_completed += saves;
    r_.sets_completed += sets;
    if (!temporaries(cfg_).empty()) ++r_.kills_inside_write;

    protocol::DeviceConfig c;
    s = protocol::persisted_config_from_json(read_file(config_json_), &c);
    if (!s.is_ok())
      fail("try " + std::to_string(r_.tries) + ": config.json does not load: " + s.message());
    else if (!store_saver::is_focus_value(c.params.focus_distance_m))
      fail("try " + std::to_string(r_.tries) + ": config.json loads but holds focus " +
           std::to_string(c.params.focus_distance_m) + ", a value never set");
    else
      ++r_.loadable;

    const int every = daemon_ ? o_.daemon_corrupt_every : o_.store_corrupt_every;
    if (every > 0 && r_.tries % every == 0) {
      *expect = write_corrupt(r_.corrupt_written++);
      r_.corrupt_kinds.push_back(*expect);
    }
    return true;
  }

  void put(const std::string& path, const std::string& bytes) {
    if (Status s = write_file(path, bytes); !s.is_ok()) fail(s.message());
  }

  // Replaces config.json (nothing runs) by a bad one of kind `n % 7`; its name.
  std::string write_corrupt(int n) {
    const std::string good = read_file(config_json_);
    ::unlink(config_json_.c_str());
    ::unlink((config_json_ + ".corrupt").c_str());  // the next start must make it anew
    switch (n % 7) {
      case 0:
        put(config_json_, good.substr(0, good.size() / 2));
        return "cut short";
      case 1: {
        std::string junk(512, '\0');
        for (auto& ch : junk) ch = static_cast<char>(rng_());
        put(config_json_, junk);
        return "random bytes";
      }
      case 2:
        put(config_json_, "\xff\xfe{\"config\": {\"focus\": {\"distance_m\": 3}}}\n");
        return "not UTF-8";
      case 3:
        put(config_json_, "");
        return "empty";
      case 4: {
        auto j = nlohmann::json::parse(good, nullptr, false);
        if (!j.is_discarded() && j.contains("config") && j["config"].contains("dof")) {
          j["config"]["dof"]["aperture_mm"] = -1;
          put(config_json_, j.dump(2));
        } else {
          put(config_json_, "{\"config\": {\"dof\": {\"aperture_mm\": -1}}}\n");
        }
        return "value out of range";
      }
      case 5:
        if (::mkfifo(config_json_.c_str(), 0644) != 0) put(config_json_, "");
        return "a FIFO";
      default:
        put(cfg_ + "/elsewhere.json", good);
        if (::symlink("elsewhere.json", config_json_.c_str()) != 0) put(config_json_, "");
        return "a symbolic link";
    }
  }

  // A last start: what the last kill left (and its temporaries removed).
  void final_start(const std::string& expect) {
    auto saver = make_saver();
    std::string origin;
    double start_ms = 0;
    const Status s = start(*saver, &origin, &start_ms);
    std::uint64_t saves = 0, sets = 0;
    saver->kill(&saves, &sets);
    if (!s.is_ok()) {
      fail("the final start: " + s.message());
      return;
    }
    check_origin(origin, expect, true);
  }

  const SaveKillOptions& o_;
  const bool daemon_;
  const int tries_;
  std::atomic<int>& claimed_;
  const Clock::time_point deadline_;
  const std::atomic<bool>& stop_;
  std::mt19937 rng_;
  std::string dir_, cfg_, config_json_;
  SaveKillCounts r_;
  std::vector<double> tries_ms_, start_ms_;
};

SaveKillCounts merge(const std::vector<std::unique_ptr<Loop>>& loops) {
  SaveKillCounts all;
  std::vector<double> tries_ms, start_ms;
  for (const auto& loop : loops) {
    const SaveKillCounts& r = loop->result();
    all.tries += r.tries;
    all.loadable += r.loadable;
    all.restarts_checked += r.restarts_checked;
    all.restarts_saved += r.restarts_saved;
    all.kills_inside_write += r.kills_inside_write;
    all.temporaries_left_at_start += r.temporaries_left_at_start;
    all.saves_completed += r.saves_completed;
    all.sets_completed += r.sets_completed;
    all.corrupt_written += r.corrupt_written;
    all.corrupt_recovered += r.corrupt_recovered;
    all.corrupt_kinds.insert(all.corrupt_kinds.end(), r.corrupt_kinds.begin(), r.corrupt_kinds.end());
    all.failure_count += r.failure_count;
    for (const auto& f : r.failures)
      if (all.failures.size() < 20) all.failures.push_back(f);
    all.elapsed_s = std::max(all.elapsed_s, r.elapsed_s);
    tries_ms.insert(tries_ms.end(), loop->tries_ms().begin(), loop->tries_ms().end());
    start_ms.insert(start_ms.end(), loop->start_ms().begin(), loop->start_ms().end());
  }
  all.loops = static_cast<int>(loops.size());
  all.try_ms_p50 = percentile(tries_ms, 0.5);
  all.try_ms_p95 = percentile(tries_ms, 0.95);
  all.try_ms_max = tries_ms.empty() ? 0 : *std::max_element(tries_ms.begin(), tries_ms.end());
  all.start_ms_p50 = percentile(start_ms, 0.5);
  return all;
}

}  // namespace

SaveKillResult run_save_kill(const SaveKillOptions& opts, const std::atomic<bool>& stop) {
  const auto deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(opts.time_limit_s));
  SaveKillResult out;
  // Loops of one kind side by side, `tries` between them.
  auto run_loops = [&](bool daemon, int n, int tries) {
    std::atomic<int> claimed{0};
    std::vector<std::unique_ptr<Loop>> loops;
    for (int i = 0; i < n; ++i) loops.push_back(std::make_unique<Loop>(opts, daemon, i, tries, claimed, deadline, stop));
    std::vector<std::thread> threads;
    for (auto& l : loops) threads.emplace_back([&l] { l->run(); });
    for (auto& t : threads) t.join();
    return merge(loops);
  };
  // Both kinds side by side from the start: the store's loops end at their count,
  // depthcued's at the time limit.
  std::thread store;
  if (opts.store_tries > 0)
    store = std::thread([&] { out.store = run_loops(false, std::max(1, opts.store_loops), opts.store_tries); });
  if (opts.daemon_loops > 0) out.daemon = run_loops(true, opts.daemon_loops, 1 << 30);
  if (store.joinable()) store.join();
  return out;
}

}  // namespace depthcue::soak
