// depthcue: the clock of a source that makes its own frames (test pattern,
// synthetic street scene, replay): frame i is due at t0 + i / fps, and the wait
// for it is interruptible, as FrameSource::next() must be.
//
// Lateness: a camera keeps its own pace, so a reader that is late has missed
// frames (kSkipMissed: the next index is the one due now); a replay of a
// recording gives every pair in turn (kKeepEvery).
//
// Thread-safety: start() and wait() from the source's thread; interrupt() from any.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>

#include "depthcue/status.h"

namespace depthcue::capture {

class FramePacer {
 public:
  enum class Lateness { kSkipMissed, kKeepEvery };
  /// fps > 0 (the sources check their configuration first).
  FramePacer(double fps, Lateness lateness);
  /// Frame 0 due now; a pending interrupt is cleared.
  void start();
  /// Makes a wait() in progress (or the next one) return kAborted.
  void interrupt();
  /// Waits until the next frame is due and returns its index in *index: kTimeout
  /// ("no WHAT due yet") when it is not due within `timeout`, kAborted when
  /// interrupted. The index moves on only with advance().
  Status wait(std::chrono::milliseconds timeout, const char* what, std::uint64_t* index);
  /// The frame wait() returned was made: the next one is index + 1.
  void advance() { ++index_; }

 private:
  const std::chrono::steady_clock::duration period_;
  const Lateness lateness_;
  std::uint64_t index_ = 0;
  std::chrono::steady_clock::time_point t0_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool interrupted_ = false;
};

}  // namespace depthcue::capture
