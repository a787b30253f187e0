#include "depthcue/device/systemd_notifier.h"

#include <spdlog/spdlog.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>

#if defined(DEPTHCUE_WITH_SYSTEMD)
#include <systemd/sd-daemon.h>
#endif

namespace depthcue::device {

SystemdNotifier::SystemdNotifier() {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  const bool wanted = socket != nullptr && *socket != '\0';
#if defined(DEPTHCUE_WITH_SYSTEMD)
  enabled_ = wanted;
  std::uint64_t usec = 0;
  // > 0 only when WATCHDOG_USEC is set and WATCHDOG_PID, if set, is this process.
  if (enabled_ && sd_watchdog_enabled(0, &usec) > 0) watchdog_ = std::chrono::microseconds(usec);
#else
  unavailable_ = wanted;
#endif
}

SystemdNotifier::~SystemdNotifier() { stop_watchdog(); }

bool SystemdNotifier::send(const std::string& text) {
#if defined(DEPTHCUE_WITH_SYSTEMD)
  if (!enabled_) return false;
  const int r = sd_notify(0, text.c_str());
  if (r < 0) spdlog::warn("service manager notification failed: {}", std::strerror(-r));
  return r > 0;
#else
  (void)text;
  return false;
#endif
}

void SystemdNotifier::ready(const std::string& status) { send("READY=1\nSTATUS=" + status); }

void SystemdNotifier::status(const std::string& status) { send("STATUS=" + status); }

void SystemdNotifier::stopping(const std::string& status) {
  stop_watchdog();
  send("STOPPING=1\nSTATUS=" + status);
}

std::uint64_t SystemdNotifier::pings_sent() const {
  std::lock_guard<std::mutex> lock(mu_);
  return pings_;
}

std::string SystemdNotifier::describe(const FrameLoopProgress& p, std::chrono::nanoseconds stuck_after) {
  char buf[256];
  if (!p.running) return "frame loop not running";
  if (p.stuck_for >= stuck_after) {
    std::snprintf(buf, sizeof buf, "frame loop stuck: the %s thread has been in one step for %.1f s (watchdog pings stopped)",
                  p.stuck_thread, std::chrono::duration<double>(p.stuck_for).count());
    return buf;
  }
  std::snprintf(buf, sizeof buf, "%s, %s, %llu frames sent",
                p.camera_connected ? "camera streaming" : "camera lost (retrying)",
                p.enhanced_ready ? "enhanced frames" : "plain pictures (the depth-cue processing is starting)",
                static_cast<unsigned long long>(p.frames_published));
  return buf;
}

void SystemdNotifier::start_watchdog(Probe probe, std::string prefix) {
  if (!enabled_ || thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = false;
  }
  thread_ = std::thread([this, probe = std::move(probe), prefix = std::move(prefix)] { watchdog_main(probe, prefix); });
}

void SystemdNotifier::stop_watchdog() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void SystemdNotifier::watchdog_main(Probe probe, std::string prefix) {
  using Clock = std::chrono::steady_clock;
  // Half the timeout, as sd_notify(3) advises; a thread that has not turned for as
  // long gets no ping, so a stuck one is killed between one and two halves after
  // its last ping.
  const std::chrono::nanoseconds interval =
      watchdog_.count() > 0 ? std::chrono::nanoseconds(watchdog_) / 2 : std::chrono::nanoseconds(std::chrono::seconds(5));
  if (watchdog_.count() > 0)
    spdlog::info("watchdog: WATCHDOG_USEC {} ms: a ping every {} ms while the frame loop turns",
                 static_cast<long long>(watchdog_.count() / 1000),
                 static_cast<long long>(std::chrono::duration_cast<std::chrono::milliseconds>(interval).count()));
  std::string last_status;
  bool stuck = false;
  std::string stuck_thread;  // the thread the last "stuck" log named
  auto next = Clock::now();
  std::unique_lock<std::mutex> lock(mu_);
  while (!stop_) {
    lock.unlock();
    const FrameLoopProgress p = probe();
    const bool now_stuck = p.running && p.stuck_for >= interval;
    std::string text;
    if (watchdog_.count() > 0 && !now_stuck) text = "WATCHDOG=1\n";
    // Logged when the loop gets stuck, and again when another thread becomes the one
    // stuck longest (a slow enhancement first, then a capture that hangs for good).
    if (now_stuck && (!stuck || p.stuck_thread != stuck_thread)) {
      spdlog::error("watchdog: the frame loop's {} thread has been in one step for {:.1f} s: no more pings, the "
                    "service manager restarts the service when WatchdogSec runs out",
                    p.stuck_thread, std::chrono::duration<double>(p.stuck_for).count());
      stuck_thread = p.stuck_thread;
    } else if (!now_stuck && stuck)
      spdlog::warn("watchdog: the frame loop turns again: pings resume");
    stuck = now_stuck;
    const std::string status = prefix + "; " + describe(p, interval);
    if (status != last_status) {
      text += "STATUS=" + status + "\n";
      last_status = status;
    }
    if (!text.empty() && send(text) && text.rfind("WATCHDOG=1", 0) == 0) {
      std::lock_guard<std::mutex> g(mu_);
      ++pings_;
    }
    lock.lock();
    // The next turn one interval after this one's end (a spurious wake-up waits
    // again): no two pings closer than the interval, however late a turn ran.
    next = Clock::now() + interval;
    cv_.wait_until(lock, next, [this] { return stop_; });
  }
}

}  // namespace depthcue::device
