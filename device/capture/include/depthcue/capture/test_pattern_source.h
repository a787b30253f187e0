// depthcue: the test-pattern source ("test-pattern"): a tiny moving pattern with
// exact disparity, for tests and for builds without the simulated street scene.
// It says that it is a test source (SourceInfo::is_test, and in its description).
//
// The picture: a textured background plane at 6 px of disparity and a textured
// box at 24 px that moves left and right (unless `still`); the right view is the
// left one shifted by the disparity, so the ground truth is exact (the box's
// occlusion shadow in the right view is filled with background).
//
// A fault for tests of the service's supervision: with `hang_after_frames` set,
// next() delivers that many frames and then hangs (as a camera driver whose
// dequeue never returns: it ignores its timeout) until interrupt().
//
// Thread-safety: as FrameSource (thread-bound; interrupt() from any thread).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>

#include "depthcue/capture/frame_source.h"
#include "depthcue/capture/paced_source.h"

namespace depthcue::capture {

struct TestPatternConfig {
  int width = 320;          ///< [16, 8192] px
  int height = 240;         ///< [16, 8192] px
  double fps = 30.0;        ///< (0, 1000]; pacing of next()
  bool still = false;       ///< every frame identical
  float focal_length_px = 500.0f;
  float baseline_m = 0.1f;
  /// >= 0: next() hangs after this many frames (until interrupt(), then kAborted); < 0: never.
  std::int64_t hang_after_frames = -1;
};

class TestPatternSource final : public PacedSource {
 public:
  /// Throws Error(kInvalidArgument) naming the bad field.
  explicit TestPatternSource(const TestPatternConfig& config);
  SourceInfo info() const override;

 private:
  Status make(std::uint64_t index, CapturedFrame& f) override;
  void interrupted() override;
  TestPatternConfig cfg_;
  std::mutex hang_mu_;
  std::condition_variable hang_cv_;
  bool hang_woken_ = false;  // guarded by hang_mu_
  std::int64_t made_ = 0;    // frames delivered (next()'s thread only)
};

}  // namespace depthcue::capture
