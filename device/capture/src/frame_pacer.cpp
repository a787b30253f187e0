#include "depthcue/capture/frame_pacer.h"

namespace depthcue::capture {

FramePacer::FramePacer(double fps, Lateness lateness)
    : period_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(1.0 / fps))),
      lateness_(lateness) {}

void FramePacer::start() {
  index_ = 0;
  t0_ = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(mu_);
  interrupted_ = false;
}

void FramePacer::interrupt() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    interrupted_ = true;
  }
  cv_.notify_all();
}

Status FramePacer::wait(std::chrono::milliseconds timeout, const char* what, std::uint64_t* index) {
  const auto now = std::chrono::steady_clock::now();
  if (lateness_ == Lateness::kSkipMissed) {
    const auto elapsed = static_cast<std::uint64_t>((now - t0_) / period_);
    if (elapsed > index_ + 1) index_ = elapsed;
  }
  const auto due = t0_ + period_ * static_cast<std::int64_t>(index_);
  const bool in_time = due <= now + timeout;
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait_until(lock, in_time ? due : now + timeout, [&] { return interrupted_; });
  if (interrupted_) {
    interrupted_ = false;
    return {StatusCode::kAborted, "interrupted"};
  }
  if (!in_time) return {StatusCode::kTimeout, std::string("no ") + what + " due yet"};
  *index = index_;
  return Status::ok();
}

}  // namespace depthcue::capture
