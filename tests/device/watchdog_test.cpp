// The service manager's notify protocol and watchdog (systemd_notifier.h) against
// a real notify socket: the real depthcued started with NOTIFY_SOCKET and
// WATCHDOG_USEC as systemd starts a Type=notify unit with WatchdogSec, and the
// in-process service with its notifier. Times below are hang guards or windows
// inside a stall that lasts far longer; none is a claim about speed.
#include <gtest/gtest.h>

#include <signal.h>
#include <stdlib.h>

#include <string>
#include <vector>

#include "depthcue/device/systemd_notifier.h"
#include "notify_socket.h"
#include "process.h"

namespace depthcue::testing {
namespace {

using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;
using Messages = std::vector<NotifySocket::Message>;

const std::string kDaemon = DEPTHCUED_PATH;

int count_with(const Messages& m, const std::string& assignment) {
  int n = 0;
  for (const auto& x : m) n += x.has(assignment);
  return n;
}
// The index of the first message with `assignment` (or KEY= containing `part`), or -1.
int first_with(const Messages& m, const std::string& assignment, std::size_t from = 0) {
  for (std::size_t i = from; i < m.size(); ++i)
    if (m[i].has(assignment)) return static_cast<int>(i);
  return -1;
}
int first_status_containing(const Messages& m, const std::string& part) {
  for (std::size_t i = 0; i < m.size(); ++i)
    if (m[i].value("STATUS").find(part) != std::string::npos) return static_cast<int>(i);
  return -1;
}
std::string dump(const Messages& m) {
  std::string s;
  for (const auto& x : m) s += "[" + std::to_string(x.pid) + "] " + x.text + "\n---\n";
  return s;
}

// depthcued as systemd starts it: NOTIFY_SOCKET and WATCHDOG_USEC in its environment.
struct NotifiedDaemon {
  TempDir dir;
  NotifySocket socket{dir.file("notify")};
  ChildProcess p;
  bool start(const std::string& source, long watchdog_usec) {
    if (!socket.ok()) return false;
    return p.start({kDaemon, "--source", source, "--size", "160x120", "--fps", "20", "--listen", "tcp://127.0.0.1:0",
                    "--discovery-port", "off", "--backend", "cpu", "--no-config"},
                   dir.file("out"), dir.file("log"),
                   {"NOTIFY_SOCKET=" + socket.path(), "WATCHDOG_USEC=" + std::to_string(watchdog_usec)});
  }
  std::string log() const { return read_text(dir.file("log")); }
  bool wait_for(const std::function<bool(const Messages&)>& pred, milliseconds limit) {
    return eventually([&] { return pred(socket.messages()) || !running(); }, limit) && pred(socket.messages());
  }
  bool running() { return p.wait(milliseconds(0)) < 0; }
};

TEST(Watchdog, ReadyOnceFramesFlowThenPingsAtHalfTheTimeoutThenStopping) {
  NotifiedDaemon d;
  const long usec = 2000000;  // pings every second
  ASSERT_TRUE(d.start("test-pattern", usec));
  ASSERT_TRUE(d.wait_for([](const Messages& m) { return count_with(m, "WATCHDOG=1") >= 4; }, milliseconds(90000)))
      << dump(d.socket.messages()) << d.log();
  Messages m = d.socket.messages();
  const int ready = first_with(m, "READY=1");
  ASSERT_GE(ready, 0) << dump(m);
  EXPECT_EQ(1, count_with(m, "READY=1")) << dump(m);
  EXPECT_LT(ready, first_with(m, "WATCHDOG=1")) << "pings start once it is ready\n" << dump(m);
  EXPECT_NE(std::string::npos, m[ready].value("STATUS").find("serving tcp://127.0.0.1:")) << dump(m);
  for (const auto& x : m) EXPECT_EQ(d.p.pid(), x.pid) << "every notification from the main process (NotifyAccess=main)";
  // The cadence is paced, not one ping a frame: the notifier waits half of
  // WATCHDOG_USEC (1 s) after each turn, so two pings closer than half of that
  // (500 ms) would mean it pings without waiting. The margin is the receiving
  // side's (its reader polls every 50 ms and may be scheduled late), not a speed
  // the machine must reach: a slow machine only makes the gaps longer.
  const Clock::time_point* last = nullptr;
  for (const auto& x : m) {
    if (!x.has("WATCHDOG=1")) continue;
    if (last) {
      EXPECT_GE(std::chrono::duration_cast<milliseconds>(x.at - *last).count(), usec / 4000)
          << "two pings closer than half the ping interval: the pinger does not wait\n" << dump(m);
    }
    last = &x.at;
  }
  // The operator's status line says what the camera does.
  EXPECT_GE(first_status_containing(m, "camera streaming"), 0) << dump(m);
  EXPECT_NE(std::string::npos, d.log().find("a ping every 1000 ms while the frame loop turns")) << d.log();

  d.p.signal(SIGTERM);
  EXPECT_EQ(0, d.p.wait(milliseconds(30000))) << d.log();
  m = d.socket.messages();
  const int stopping = first_with(m, "STOPPING=1");
  ASSERT_GE(stopping, 0) << dump(m);
  EXPECT_EQ(-1, first_with(m, "WATCHDOG=1", static_cast<std::size_t>(stopping) + 1)) << "a ping after STOPPING=1\n"
                                                                                        << dump(m);
  EXPECT_NE(std::string::npos, m[stopping].value("STATUS").find("stopping (SIGTERM)")) << dump(m);
}

TEST(Watchdog, PingsStopWhenTheCaptureThreadHangsAndItStillStopsOnSigterm) {
  NotifiedDaemon d;
  const long usec = 2000000;
  // 40 frames (2 s at 20 fps), then the source's next() never returns: the capture
  // thread is stuck, as in a camera driver that hangs in its dequeue.
  ASSERT_TRUE(d.start("test-pattern:hang-after=40", usec));
  // The capture thread's hang, whatever came before it: on a loaded machine under a
  // sanitizer one enhancement can outlast the 1 s a step may take, and the
  // watchdog then rightly reports the processing thread for a while (the pings
  // resume when that step ends); the capture hang never ends.
  const std::string capture_stuck = "frame loop stuck: the capture thread has been in one step";
  ASSERT_TRUE(d.wait_for([&](const Messages& m) { return first_status_containing(m, capture_stuck) >= 0; },
                         milliseconds(90000)))
      << dump(d.socket.messages()) << d.log();
  Messages m = d.socket.messages();
  ASSERT_GE(first_with(m, "READY=1"), 0) << dump(m);
  EXPECT_GE(count_with(m, "WATCHDOG=1"), 1) << "it pinged while the frames flowed\n" << dump(m);
  const int stuck = first_status_containing(m, capture_stuck);
  EXPECT_FALSE(m[stuck].has("WATCHDOG=1")) << dump(m);
  // The hang lasts for ever: no ping comes after it was seen, however long one waits
  // (four intervals here; the manager would have killed it after two).
  std::this_thread::sleep_for(milliseconds(4000));
  m = d.socket.messages();
  EXPECT_EQ(-1, first_with(m, "WATCHDOG=1", static_cast<std::size_t>(stuck))) << "a ping while the loop is stuck\n"
                                                                               << dump(m);
  EXPECT_NE(std::string::npos, d.log().find("the frame loop's capture thread has been in one step")) << d.log();
  // SIGTERM still stops it (stop() interrupts the source), STOPPING=1 said.
  d.p.signal(SIGTERM);
  EXPECT_EQ(0, d.p.wait(milliseconds(30000))) << d.log();
  EXPECT_GE(first_with(d.socket.messages(), "STOPPING=1"), 0) << dump(d.socket.messages());
}

TEST(Watchdog, AFrameLoopThatHangsBeforeItsFirstFrameNeverSaysReady) {
  // Without a first frame and with the camera still "connected" (the capture thread
  // that would find it lost is the one stuck), READY=1 never comes: the manager's
  // start timeout (TimeoutStartSec) restarts the service.
  NotifiedDaemon d;
  ASSERT_TRUE(d.start("test-pattern:hang-after=0", 2000000));
  ASSERT_TRUE(d.wait_for([](const Messages& m) { return first_status_containing(m, "waiting for the first frame") >= 0; },
                         milliseconds(90000)))
      << dump(d.socket.messages()) << d.log();
  // It can never become ready: whatever the wait, no READY=1 and no ping.
  std::this_thread::sleep_for(milliseconds(3000));
  const Messages m = d.socket.messages();
  EXPECT_EQ(-1, first_with(m, "READY=1")) << dump(m);
  EXPECT_EQ(0, count_with(m, "WATCHDOG=1")) << dump(m);
  EXPECT_TRUE(d.running()) << d.log();
  d.p.signal(SIGTERM);
  EXPECT_EQ(0, d.p.wait(milliseconds(30000))) << d.log();
}

TEST(Watchdog, ABadHangArgumentIsAStartError) {
  TempDir dir;
  const RunResult r = run({kDaemon, "--source", "test-pattern:hang-after=soon", "--no-config", "--listen",
                           "tcp://127.0.0.1:0", "--discovery-port", "off"},
                          dir);
  EXPECT_EQ(1, r.status) << r.err;
  EXPECT_NE(std::string::npos, r.err.find("'hang-after=soon' is not hang-after=N")) << r.err;
}

// The in-process service with its notifier: a stalled enhancement (the pipeline
// stall of the frame-deadline tests) stops the pings while the fail-safe keeps
// sending the plain picture.
TEST(ServiceWatchdog, AStalledEnhancementStopsThePingsWhileThePlainPictureFlows) {
  TempDir dir;
  NotifySocket socket(dir.file("notify"));
  ASSERT_TRUE(socket.ok());
  // sd_notify() reads NOTIFY_SOCKET at every call: set for the whole test.
  ::setenv("NOTIFY_SOCKET", socket.path().c_str(), 1);
  ::setenv("WATCHDOG_USEC", "1000000", 1);
  ::setenv("WATCHDOG_PID", std::to_string(::getpid()).c_str(), 1);
  struct Unset {
    ~Unset() {
      ::unsetenv("NOTIFY_SOCKET");
      ::unsetenv("WATCHDOG_USEC");
      ::unsetenv("WATCHDOG_PID");
    }
  } unset;
  device::SystemdNotifier notifier;
  ASSERT_TRUE(notifier.enabled());
  ASSERT_EQ(std::chrono::microseconds(1000000), notifier.watchdog_timeout());

  ServiceConfig c;
  c.adjust = [](device::ServiceOptions& o) { o.frame_loop.deadline = milliseconds(500); };
  auto t = TestService::start(std::move(c));
  ASSERT_TRUE(t);
  device::Service* svc = t->svc.get();
  notifier.start_watchdog([svc] { return svc->frame_loop_progress(); }, "in-process test");
  ASSERT_TRUE(eventually([&] { return notifier.pings_sent() >= 3; }, milliseconds(60000)));
  ASSERT_TRUE(eventually([&] { return count_with(socket.messages(), "WATCHDOG=1") >= 3; }, milliseconds(60000)));

  // Every enhancement from the next frame on waits 60 s (longer than the test):
  // the processing thread is stuck in one step. Only what comes after this counts:
  // on a loaded machine under a sanitizer one enhancement before it can outlast the
  // 0.5 s a step may take here, which the watchdog reports until that step ends.
  // A slow step still running at the injection is reported too, and the pings come
  // back when it ends, before the injected one is reported: the stall's report is the
  // first after the last ping, once a second has passed with no ping after it.
  const std::size_t before = socket.messages().size();
  svc->inject_delays(milliseconds(60000), milliseconds(0));
  const auto stuck_after_last_ping = [&](const Messages& m) {
    std::size_t from = before;
    for (std::size_t i = before; i < m.size(); ++i)
      if (m[i].has("WATCHDOG=1")) from = i + 1;
    for (std::size_t i = from; i < m.size(); ++i)
      if (m[i].value("STATUS").find("frame loop stuck") != std::string::npos) return static_cast<int>(i);
    return -1;
  };
  ASSERT_TRUE(eventually(
      [&] {
        const Messages now = socket.messages();
        const int s = stuck_after_last_ping(now);
        return s >= 0 && Clock::now() - now[static_cast<std::size_t>(s)].at > milliseconds(1000);
      },
      milliseconds(60000)))
      << dump(socket.messages());
  Messages m = socket.messages();
  const int stuck = stuck_after_last_ping(m);
  EXPECT_NE(std::string::npos, m[stuck].value("STATUS").find("the processing thread")) << dump(m);
  const std::uint64_t frames_at_stuck = svc->frame_loop_progress().frames_published;
  const std::uint64_t pings_at_stuck = notifier.pings_sent();
  std::this_thread::sleep_for(milliseconds(3000));
  m = socket.messages();
  EXPECT_EQ(-1, first_with(m, "WATCHDOG=1", static_cast<std::size_t>(stuck))) << dump(m);
  EXPECT_EQ(pings_at_stuck, notifier.pings_sent());
  // Meanwhile the fail-safe sent the plain picture: the frames went on.
  EXPECT_GT(svc->frame_loop_progress().frames_published, frames_at_stuck);
  notifier.stopping("stopping (test)");
  // The datagram is read by the socket's own thread.
  EXPECT_TRUE(eventually([&] { return first_with(socket.messages(), "STOPPING=1") >= 0; })) << dump(socket.messages());
  m = socket.messages();
  EXPECT_TRUE(m.back().has("STOPPING=1")) << "the last one\n" << dump(m);
  for (const auto& x : m) EXPECT_EQ(::getpid(), x.pid);
  t.reset();  // stop() wakes the injected wait
}

TEST(ServiceWatchdog, WithoutNotifySocketItSendsNothingAndStartsNoThread) {
  ::unsetenv("NOTIFY_SOCKET");
  device::SystemdNotifier notifier;
  EXPECT_FALSE(notifier.enabled());
  EXPECT_EQ(0, notifier.watchdog_timeout().count());
  notifier.start_watchdog([] { return device::FrameLoopProgress{}; }, "x");
  notifier.ready("ready");
  EXPECT_EQ(0u, notifier.pings_sent());
}

TEST(ServiceWatchdog, AWatchdogForAnotherProcessIsNotOurs) {
  // WATCHDOG_PID names the process the manager watches; a child that inherited the
  // variables must not ping for it (sd_watchdog_enabled).
  TempDir dir;
  NotifySocket socket(dir.file("notify"));
  ::setenv("NOTIFY_SOCKET", socket.path().c_str(), 1);
  ::setenv("WATCHDOG_USEC", "1000000", 1);
  ::setenv("WATCHDOG_PID", std::to_string(::getpid() + 1).c_str(), 1);
  device::SystemdNotifier notifier;
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("WATCHDOG_USEC");
  ::unsetenv("WATCHDOG_PID");
  EXPECT_TRUE(notifier.enabled());
  EXPECT_EQ(0, notifier.watchdog_timeout().count());
}

}  // namespace
}  // namespace depthcue::testing
