// depthcue: what every source that makes its own frames shares (the test pattern,
// the synthetic street scene, the replay): start(), stop() and interrupt() around a
// FramePacer, and a next() that waits for the frame that is due, stamps its capture
// times, lets the source make it (make()), times that (CapturedFrame::source_ms) and
// numbers it (CapturedFrame::sequence = the pacer's index).
//
// Thread-safety: as FrameSource: start(), next() and stop() from the capture
// thread; interrupt() from any.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

#include "depthcue/capture/frame_pacer.h"
#include "depthcue/capture/frame_source.h"

namespace depthcue::capture {

class PacedSource : public FrameSource {
 public:
  /// kFailedPrecondition when already started.
  Status start() final;
  void stop() final;
  void interrupt() final;
  /// kFailedPrecondition when not started; kTimeout ("no FRAME_NAME due yet") and
  /// kAborted as FramePacer::wait(); else make()'s status.
  Status next(CapturedFrame& frame, std::chrono::milliseconds timeout) final;

 protected:
  /// `name` says which source in the state errors ("replay source is not
  /// started"), `frame_name` what is waited for ("no pair due yet"). fps > 0.
  PacedSource(std::string name, std::string frame_name, double fps, FramePacer::Lateness lateness);
  /// Makes frame `index` into `frame`, reusing its buffers. On an error next()
  /// returns it and the same index is due again.
  virtual Status make(std::uint64_t index, CapturedFrame& frame) = 0;
  /// Called by interrupt() (from any thread) after the pacer is woken: a make()
  /// that waits on something of its own wakes it here. Default: nothing.
  virtual void interrupted() {}

 private:
  const std::string name_;
  const std::string frame_name_;
  bool started_ = false;
  FramePacer pacer_;
};

}  // namespace depthcue::capture
