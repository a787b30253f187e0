#include "depthcue/capture/paced_source.h"

#include <utility>

namespace depthcue::capture {

PacedSource::PacedSource(std::string name, std::string frame_name, double fps, FramePacer::Lateness lateness)
    : name_(std::move(name)), frame_name_(std::move(frame_name)), pacer_(fps, lateness) {}

Status PacedSource::start() {
  if (started_) return {StatusCode::kFailedPrecondition, name_ + " source is already started"};
  started_ = true;
  pacer_.start();
  return Status::ok();
}

void PacedSource::stop() { started_ = false; }

void PacedSource::interrupt() {
  pacer_.interrupt();
  interrupted();
}

Status PacedSource::next(CapturedFrame& f, std::chrono::milliseconds timeout) {
  if (!started_) return {StatusCode::kFailedPrecondition, name_ + " source is not started"};
  std::uint64_t index = 0;
  if (Status w = pacer_.wait(timeout, frame_name_.c_str(), &index); !w) return w;
  f.capture_time_unix_ns = unix_now_ns();
  f.capture_steady_ns = steady_now_ns();
  const auto t = std::chrono::steady_clock::now();
  if (Status s = make(index, f); !s) return s;
  f.source_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
  f.sequence = index;
  pacer_.advance();
  return Status::ok();
}

}  // namespace depthcue::capture
