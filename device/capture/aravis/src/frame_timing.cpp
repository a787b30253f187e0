#include "depthcue/capture/aravis/frame_timing.h"

#include <algorithm>

namespace depthcue::capture {

std::uint64_t FrameIdUnwrapper::forward_steps(std::uint64_t from, std::uint64_t to) const {
  if (wide_ || to > 0xFFFFu || from > 0xFFFFu) return to > from && to - from < 0x8000u ? to - from : 0;
  const std::uint64_t delta = (to - from) & 0xFFFFu;
  return delta != 0 && delta < 0x8000u ? delta : 0;
}

FrameIdUnwrapper::Result FrameIdUnwrapper::next(std::uint64_t raw) {
  Result r = next_in_count(raw);
  if (!r.stale) {
    stale_run_ = 0;
    r.missing -= std::min(r.missing, incomplete_);
    incomplete_ = 0;
    return r;
  }
  // A run of stale ids that count up among themselves (up to three frames lost
  // between two of them, and the incomplete ones received) is a new count: follow it.
  const std::uint64_t step = stale_run_ > 0 ? forward_steps(stale_raw_, raw) : 0;
  stale_run_ = step >= 1 && step <= 4 + incomplete_ ? stale_run_ + 1 : 1;
  stale_raw_ = raw;
  if (stale_run_ < kRestartRun) return r;
  stale_run_ = 0;
  ++restarts_;
  if (raw > 0xFFFFu) wide_ = true;
  if (raw == 0) zero_used_ = true;
  last_raw_ = raw;
  ++last_id_;
  r.id = last_id_;
  r.missing = 0;  // unknown across a restart
  incomplete_ = 0;
  r.stale = false;
  r.restarted = true;
  return r;
}

FrameIdUnwrapper::Result FrameIdUnwrapper::next_in_count(std::uint64_t raw) {
  Result r;
  if (!started_) {
    started_ = true;
    wide_ = raw > 0xFFFFu;
    zero_used_ = raw == 0;
    last_raw_ = raw;
    last_id_ = raw;
    r.id = raw;
    return r;
  }
  std::uint64_t steps = 0;
  if (wide_ || raw > 0xFFFFu) {
    // 64-bit ids (or 16-bit ones that turned out wider): no wrapping.
    wide_ = true;
    if (raw <= last_raw_) {
      r.stale = true;
      r.id = last_id_;
      return r;
    }
    steps = raw - last_raw_;
  } else {
    if (raw == 0) zero_used_ = true;  // a camera that does not reserve id 0
    const std::uint64_t delta = (raw - last_raw_) & 0xFFFFu;
    if (delta == 0 || delta >= 0x8000u) {  // repeated, or older than the last one
      r.stale = true;
      r.id = last_id_;
      return r;
    }
    steps = delta;
    // GigE Vision 1.x reserves block id 0: 65535 is followed by 1.
    if (!zero_used_ && raw < last_raw_) steps -= 1;
    if (steps == 0) {  // cannot happen with id 0 reserved; be safe
      r.stale = true;
      r.id = last_id_;
      return r;
    }
  }
  last_raw_ = raw;
  last_id_ += steps;
  r.id = last_id_;
  r.missing = steps - 1;
  return r;
}

DeviceClockMapper::DeviceClockMapper(std::size_t window, std::int64_t jump_ns)
    : window_(std::max<std::size_t>(1, window)), jump_ns_(jump_ns), mins_(window_ + 1) {}

void DeviceClockMapper::reset() {
  mins_.clear();
  have_last_ = false;
  index_ = 0;
}

std::int64_t DeviceClockMapper::map(std::uint64_t device_ns, std::int64_t host_ns) {
  if (device_ns == 0) {  // a camera without a clock
    device_clock_ = false;
    return host_ns;
  }
  device_clock_ = true;
  if (have_last_ && device_ns < last_device_) {  // the camera's clock went back (a reset)
    ++restarts_;
    mins_.clear();
  }
  have_last_ = true;
  last_device_ = device_ns;
  const std::int64_t d = host_ns - static_cast<std::int64_t>(device_ns);
  if (!mins_.empty() && d - mins_.front().second > jump_ns_) {  // jumped by more than jump_ns
    ++restarts_;
    mins_.clear();
  }
  while (!mins_.empty() && mins_.back().second >= d) mins_.pop_back();
  mins_.push_back({index_, d});  // at most window_ entries were left: it fits
  while (mins_.front().first + window_ <= index_) mins_.pop_front();
  ++index_;
  return static_cast<std::int64_t>(device_ns) + mins_.front().second;
}

}  // namespace depthcue::capture
