// Camera loss and return over the real protocol: the camera dies mid-stream
// (the in-process fake camera is destroyed, or the arv-fake-gv-camera process
// is SIGKILLed), the loss is reported, and when a camera answers again at the
// same address the backend writes the same settings and streams on. Also: a
// client that died holding the control privilege is waited for.
#include <arv.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <memory>
#include <mutex>
#include <vector>

#include "depthcue/capture/aravis/aravis_source.h"
#include "fake_camera.h"
#include "loopback_env.h"
#include "loopback_util.h"

extern char** environ;

namespace depthcue::capture {
namespace {

using namespace testing_util;

struct Events {
  std::mutex mu;
  std::vector<AravisEvent> all;
  void add(const AravisEvent& e) {
    std::lock_guard<std::mutex> lock(mu);
    all.push_back(e);
  }
  int count(AravisEvent::Kind k) {
    std::lock_guard<std::mutex> lock(mu);
    int n = 0;
    for (const auto& e : all) n += e.kind == k;
    return n;
  }
  std::string last_message(AravisEvent::Kind k) {
    std::lock_guard<std::mutex> lock(mu);
    for (auto it = all.rbegin(); it != all.rend(); ++it)
      if (it->kind == k) return it->message;
    return "";
  }
};

// A child process (it inherits the test's network namespace).
struct Child {
  pid_t pid = -1;
  bool spawn(const std::vector<std::string>& args) {
    std::vector<std::string> copy = args;
    std::vector<char*> argv;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    return posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) == 0;
  }
  int wait() {
    int status = 0;
    if (pid <= 0 || waitpid(pid, &status, 0) != pid) return -1;
    pid = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  void kill_now() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      wait();
    }
  }
  ~Child() { kill_now(); }
};

class Recovery : public ::testing::Test {
 protected:
  void SetUp() override { DEPTHCUE_REQUIRE_LOOPBACK_NAMESPACE(); }

  static AravisConfig side_by_side(const std::string& camera) {
    AravisConfig c;
    c.camera = camera;
    c.pixel_format = AravisPixelFormat::kRgb8;
    c.width_px = middlebury().left[0].width();
    c.height_px = middlebury().left[0].height();
    c.frame_rate_hz = 20;
    c.loss_timeout_ms = 700;
    c.reconnect_interval_ms = 200;
    return c;
  }
};

int exact_frames(AravisStereoSource& src, int want, std::chrono::seconds limit, int* bad) {
  return collect(src, limit, [&](const AravisStereoFrame& f) {
    const int sl = which_scene(f.left, true, AravisPixelFormat::kRgb8);
    if (sl < 0 || sl != which_scene(f.right, false, AravisPixelFormat::kRgb8)) ++*bad;
    return --want > 0;
  });
}

TEST_F(Recovery, ACameraThatDiesMidStreamIsReportedAndPickedUpAgainWithItsSettings) {
  auto cam = std::make_unique<FakeCamera>("127.0.0.1", "DIE01");
  ASSERT_TRUE(cam->running());
  serve_side_by_side(*cam, AravisPixelFormat::kRgb8);
  auto src = make_source(side_by_side("DIE01"));
  Events events;
  src->set_event_handler([&](const AravisEvent& e) { events.add(e); });
  ASSERT_TRUE(src->start().is_ok());
  int bad = 0;
  ASSERT_GE(exact_frames(*src, 5, seconds(15), &bad), 5);
  const std::uint64_t seq_before = src->statistics().frames_formed;

  // The camera dies mid-stream.
  const auto t_kill = TestClock::now();
  cam.reset();
  AravisStereoFrame f;
  Status st;
  ASSERT_TRUE(wait_for(seconds(10), [&] {
    st = src->next_frame(&f, milliseconds(100));
    return st.code() == StatusCode::kUnavailable;
  })) << "the loss was not reported: " << st.to_string();
  const double detect_ms = std::chrono::duration<double, std::milli>(TestClock::now() - t_kill).count();
  EXPECT_NE(st.message().find("camera lost"), std::string::npos) << st.message();
  EXPECT_EQ(src->state(), AravisState::kLost);
  EXPECT_TRUE(wait_for(seconds(2), [&] { return events.count(AravisEvent::Kind::kLost) == 1; }));
  EXPECT_NE(events.last_message(AravisEvent::Kind::kLost).find("DIE01"), std::string::npos);
  const AravisStatistics lost = src->statistics();
  EXPECT_EQ(lost.losses, 1u);
  EXPECT_FALSE(lost.cameras[0].connected);
  // While lost: no frame, never a stale one passed off as new.
  EXPECT_EQ(src->next_frame(&f, milliseconds(300)).code(), StatusCode::kUnavailable);

  // A camera answers again at the same address, with its registers at their
  // defaults (512 x 512 Mono8): the backend must write every setting again.
  std::this_thread::sleep_for(milliseconds(500));
  const auto t_back = TestClock::now();
  cam = std::make_unique<FakeCamera>("127.0.0.1", "DIE01");
  ASSERT_TRUE(cam->running());
  serve_side_by_side(*cam, AravisPixelFormat::kRgb8);
  ASSERT_TRUE(wait_for(seconds(20), [&] { return src->state() == AravisState::kStreaming; }))
      << "not picked up again: " << src->statistics().last_loss_reason;
  bad = 0;
  ASSERT_GE(exact_frames(*src, 5, seconds(15), &bad), 5);
  const double recover_ms = std::chrono::duration<double, std::milli>(TestClock::now() - t_back).count();
  EXPECT_EQ(bad, 0) << "frames after the recovery are not the configured RGB8 450x375 pairs";
  EXPECT_EQ(cam->mismatches(), 0);
  const AravisStatistics s = src->statistics();
  EXPECT_EQ(s.losses, 1u);
  EXPECT_EQ(s.recoveries, 1u);
  EXPECT_EQ(events.count(AravisEvent::Kind::kBack), 1);
  EXPECT_GT(s.frames_formed, seq_before);
  EXPECT_TRUE(s.cameras[0].connected);
  std::printf("[ recovery ] loss reported %.0f ms after the kill (loss timeout 700 ms); 5 exact frames %.0f ms "
              "after the camera returned; loss to streaming %.0f ms\n",
              detect_ms, recover_ms, s.last_recovery_ms);
}

TEST_F(Recovery, ACameraProcessKilledWithSigkillIsPickedUpAgain) {
  const std::string tool = DEPTHCUE_ARV_FAKE_GV_CAMERA;
  if (tool.empty() || access(tool.c_str(), X_OK) != 0)
    GTEST_SKIP() << "arv-fake-gv-camera-0.8 (aravis-tools) is not installed";
  Child proc;
  ASSERT_TRUE(proc.spawn({tool, "-i", "127.0.0.1", "-s", "PROC01"}));
  AravisConfig c = side_by_side("PROC01");
  c.pixel_format = AravisPixelFormat::kMono8;
  c.width_px = 320;
  c.height_px = 240;
  auto src = make_source(c);
  Status st;
  ASSERT_TRUE(wait_for(seconds(15), [&] { return (st = src->start()).is_ok(); })) << st.to_string();
  auto frames_ok = [&](int want) {
    return collect(*src, seconds(15), [&](const AravisStereoFrame& f) {
      EXPECT_EQ(f.left.width(), 320);
      EXPECT_EQ(f.left.height(), 240);
      EXPECT_EQ(f.right.width(), 320);
      return --want > 0;
    });
  };
  ASSERT_GE(frames_ok(3), 3);
  proc.kill_now();
  ASSERT_TRUE(wait_for(seconds(10), [&] { return src->state() == AravisState::kLost; }));
  std::this_thread::sleep_for(milliseconds(300));
  const auto t_back = TestClock::now();
  ASSERT_TRUE(proc.spawn({tool, "-i", "127.0.0.1", "-s", "PROC01"}));  // a fresh process: 512x512 Mono8 defaults
  ASSERT_TRUE(wait_for(seconds(20), [&] { return src->state() == AravisState::kStreaming; }));
  ASSERT_GE(frames_ok(3), 3) << "no 320x240 frames after the camera came back";
  std::printf("[ recovery ] process restart to streaming: %.0f ms\n",
              std::chrono::duration<double, std::milli>(TestClock::now() - t_back).count());
  EXPECT_EQ(src->statistics().recoveries, 1u);
  src->stop();
}

TEST_F(Recovery, ThePairReportsWhichCameraWasLostAndRecoversBoth) {
  FakeCamera left("127.0.0.2", "LEFT01");
  auto right = std::make_unique<FakeCamera>("127.0.0.3", "RIGHT01");
  serve_view(left, true, AravisPixelFormat::kMono8);
  serve_view(*right, false, AravisPixelFormat::kMono8);
  AravisConfig c;
  c.layout = AravisLayout::kPair;
  c.left = "LEFT01";
  c.right = "RIGHT01";
  c.pixel_format = AravisPixelFormat::kMono8;
  c.width_px = middlebury().left[0].width();
  c.height_px = middlebury().left[0].height();
  c.frame_rate_hz = 10;
  c.pair_tolerance_us = 20000;
  c.loss_timeout_ms = 700;
  c.reconnect_interval_ms = 200;
  auto src = make_source(c);
  ASSERT_TRUE(src->start().is_ok());
  ASSERT_GE(collect(*src, seconds(15), [](const AravisStereoFrame& f) { return f.sequence < 3; }), 1);
  right.reset();
  ASSERT_TRUE(wait_for(seconds(10), [&] { return src->state() == AravisState::kLost; }));
  const std::string reason = src->statistics().last_loss_reason;
  EXPECT_NE(reason.find("right camera"), std::string::npos) << reason;
  right = std::make_unique<FakeCamera>("127.0.0.3", "RIGHT01");
  serve_view(*right, false, AravisPixelFormat::kMono8);
  ASSERT_TRUE(wait_for(seconds(20), [&] { return src->state() == AravisState::kStreaming; }));
  int bad = 0;
  const int n = collect(*src, seconds(15), [&](const AravisStereoFrame& f) {
    if (which_scene(f.left, true, AravisPixelFormat::kMono8) < 0 ||
        which_scene(f.right, false, AravisPixelFormat::kMono8) < 0)
      ++bad;
    return f.sequence < 8;
  });
  EXPECT_GE(n, 2);
  EXPECT_EQ(bad, 0);
  EXPECT_EQ(src->statistics().recoveries, 1u);
}

TEST_F(Recovery, AControlPrivilegeLeftByADeadClientIsWaitedFor) {
  FakeCamera cam("127.0.0.1", "PRIV01");
  ASSERT_TRUE(cam.running());
  serve_side_by_side(cam, AravisPixelFormat::kMono8);
  // A client takes control and dies without giving it back: the camera keeps
  // the privilege for its heartbeat timeout, set to 9 s here. (Aravis repeats
  // an unanswered GVCP write for a few seconds inside arv_camera_new(), which
  // covers the fake camera's default 3 s; a real camera answers "access
  // denied" at once, and then only the backend's own retries wait.) Part 1
  // ends about 3.5 s after the grab, part 2's own arv_camera_new() about 7 s
  // after it: the privilege is still held, so the backend has to ask again.
  const auto t_grab = TestClock::now();
  {
    Child holder;
    ASSERT_TRUE(holder.spawn({DEPTHCUE_PRIVILEGE_HOLDER, "127.0.0.1", "9000"}));
    ASSERT_EQ(holder.wait(), 0) << "the holder did not get the privilege";
  }
  AravisConfig c = side_by_side("PRIV01");
  c.pixel_format = AravisPixelFormat::kMono8;
  {
    // 1. Not waited for: refused, saying why.
    c.privilege_wait_ms = 0;
    auto src = make_source(c);
    const Status st = src->start();
    EXPECT_EQ(st.code(), StatusCode::kUnavailable) << st.to_string();
    EXPECT_NE(st.message().find("control privilege"), std::string::npos) << st.message();
  }
  // 2. Waited for: start() asks again until the camera lets the dead client go.
  c.privilege_wait_ms = 15000;
  auto src = make_source(c);
  const Status st = src->start();
  ASSERT_TRUE(st.is_ok()) << st.to_string();
  const double since_grab_ms = std::chrono::duration<double, std::milli>(TestClock::now() - t_grab).count();
  const auto s = src->statistics().cameras[0];
  // The camera refused the backend while the dead client's lease ran (every refusal
  // is a retry) and granted it afterwards: the camera, not a clock here, says when.
  EXPECT_GT(s.privilege_retries, 0u) << "got control while the dead client still held it?";
  std::printf("[ privilege] control %.0f ms after the dead client took it (its lease: 9000 ms), %llu retries\n",
              since_grab_ms, static_cast<unsigned long long>(s.privilege_retries));
  EXPECT_GE(collect(*src, seconds(10), [](const AravisStereoFrame& f) { return f.sequence < 2; }), 1);
  src->stop();
  // Given back on stop(): the next client gets it at once.
  GError* e = nullptr;
  ArvCamera* other = arv_camera_new("127.0.0.1", &e);
  ASSERT_NE(other, nullptr);
  EXPECT_TRUE(arv_gv_device_is_controller(ARV_GV_DEVICE(arv_camera_get_device(other))));
  g_object_unref(other);
}

}  // namespace
}  // namespace depthcue::capture
