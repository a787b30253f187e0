// depthcue: the device service's side of the service manager's notify protocol
// (sd_notify(3), through libsystemd): readiness, status lines for the operator
// (`systemctl status depthcued`), stopping, and watchdog pings that are sent only
// while the frame loop progresses (systemd.service(5): Type=notify, WatchdogSec).
//
// Enabled when the service manager set NOTIFY_SOCKET; otherwise, and in a build
// without libsystemd, every call does nothing. The watchdog runs when the manager
// set WATCHDOG_USEC for this process (WATCHDOG_PID, where set, names it).
//
// The watchdog thread wakes every half of WATCHDOG_USEC (the interval sd_notify(3)
// advises) and sends WATCHDOG=1 only when the probe says that every thread of the
// frame loop turned within that half (FrameLoopProgress::stuck_for). A thread stuck
// in one step (a camera driver whose dequeue never returns, an enhancement that
// never ends, a hung encoder) stops the pings: after WatchdogSec the manager kills
// the service and Restart=on-failure starts it afresh (a hung GPU context needs a
// new process anyway). The log and the status line say which thread is stuck; the
// pings resume if it turns again before that. Waiting for a camera that is lost is
// progress: a restart would not bring it back.
//
// Thread-safety: thread-safe; start_watchdog()/stop_watchdog() from one thread.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "depthcue/device/frame_loop.h"

namespace depthcue::device {

class SystemdNotifier {
 public:
  using Probe = std::function<FrameLoopProgress()>;

  /// Reads NOTIFY_SOCKET, WATCHDOG_USEC and WATCHDOG_PID (and leaves them set).
  SystemdNotifier();
  ~SystemdNotifier();  ///< stops the watchdog thread
  SystemdNotifier(const SystemdNotifier&) = delete;
  SystemdNotifier& operator=(const SystemdNotifier&) = delete;

  /// Whether a service manager listens (NOTIFY_SOCKET set, and this build has libsystemd).
  bool enabled() const { return enabled_; }
  /// Whether the environment asks for notifications this build cannot send
  /// (NOTIFY_SOCKET set, no libsystemd): the caller logs it.
  bool wanted_but_unavailable() const { return unavailable_; }
  /// WATCHDOG_USEC for this process; 0 when the manager asked for no watchdog.
  std::chrono::microseconds watchdog_timeout() const { return watchdog_; }

  /// READY=1 with a STATUS line.
  void ready(const std::string& status);
  /// A STATUS line.
  void status(const std::string& status);
  /// STOPPING=1 with a STATUS line; stops the watchdog first (no ping after it).
  void stopping(const std::string& status);

  /// Starts the thread that, every half of watchdog_timeout() (every 5 s without a
  /// watchdog), asks `probe` and sends WATCHDOG=1 when the loop progresses (with a
  /// watchdog), and a STATUS line "`prefix`; " + describe(progress) when it
  /// changed. Does nothing when not enabled().
  void start_watchdog(Probe probe, std::string prefix);
  void stop_watchdog();

  /// WATCHDOG=1 datagrams sent so far.
  std::uint64_t pings_sent() const;

  /// The status text of a progress report: "camera streaming, enhanced frames,
  /// 1234 frames sent", "camera lost (retrying), ...", "frame loop stuck: the
  /// capture thread has been in one step for 6.2 s (watchdog pings stopped)".
  static std::string describe(const FrameLoopProgress& p, std::chrono::nanoseconds stuck_after);

 private:
  bool send(const std::string& text);
  void watchdog_main(Probe probe, std::string prefix);

  bool enabled_ = false;
  bool unavailable_ = false;
  std::chrono::microseconds watchdog_{0};
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;               // guarded by mu_
  std::uint64_t pings_ = 0;         // guarded by mu_
  std::thread thread_;
};

}  // namespace depthcue::device
