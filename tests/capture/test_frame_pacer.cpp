// FramePacer: the clock of the sources that make their own frames (test pattern,
// synthetic, replay). No wall-clock time is asserted beyond "due / not yet due".
#include "depthcue/capture/frame_pacer.h"

#include <gtest/gtest.h>

#include <thread>

namespace depthcue::capture {
namespace {

using std::chrono::milliseconds;

TEST(FramePacer, FramesComeInOrderAndNotBeforeTheyAreDue) {
  FramePacer p(2.0, FramePacer::Lateness::kKeepEvery);  // one frame per 500 ms
  p.start();
  std::uint64_t i = 99;
  ASSERT_TRUE(p.wait(milliseconds(0), "frame", &i).is_ok()) << "frame 0 is due at start";
  EXPECT_EQ(i, 0u);
  p.advance();
  const Status s = p.wait(milliseconds(1), "frame", &i);
  EXPECT_EQ(s.code(), StatusCode::kTimeout);
  EXPECT_NE(s.message().find("no frame due yet"), std::string::npos) << s.message();
  ASSERT_TRUE(p.wait(milliseconds(5000), "frame", &i).is_ok());
  EXPECT_EQ(i, 1u);
  // Not advanced (the frame could not be made): the same index again.
  ASSERT_TRUE(p.wait(milliseconds(0), "frame", &i).is_ok());
  EXPECT_EQ(i, 1u);
}

TEST(FramePacer, ALateReaderSkipsOrKeepsEveryFrame) {
  FramePacer skip(200.0, FramePacer::Lateness::kSkipMissed), keep(200.0, FramePacer::Lateness::kKeepEvery);
  skip.start();
  keep.start();
  std::this_thread::sleep_for(milliseconds(60));  // >= 12 frames due
  std::uint64_t a = 0, b = 0;
  ASSERT_TRUE(skip.wait(milliseconds(1000), "frame", &a).is_ok());
  ASSERT_TRUE(keep.wait(milliseconds(1000), "frame", &b).is_ok());
  EXPECT_GE(a, 10u) << "a camera-like source moves on to the frame due now";
  EXPECT_EQ(b, 0u) << "a replay gives every pair in turn";
}

TEST(FramePacer, InterruptEndsAWaitAndIsClearedByStart) {
  FramePacer p(0.1, FramePacer::Lateness::kSkipMissed);  // one frame per 10 s
  p.start();
  std::uint64_t i = 0;
  ASSERT_TRUE(p.wait(milliseconds(0), "frame", &i).is_ok());
  p.advance();
  std::thread t([&] {
    std::this_thread::sleep_for(milliseconds(50));
    p.interrupt();
  });
  EXPECT_EQ(p.wait(milliseconds(20000), "frame", &i).code(), StatusCode::kAborted);
  t.join();
  p.interrupt();
  p.start();  // a pending interrupt does not survive a restart
  EXPECT_TRUE(p.wait(milliseconds(0), "frame", &i).is_ok());
  EXPECT_EQ(i, 0u);
}

}  // namespace
}  // namespace depthcue::capture
