#include "depthcue/capture/aravis/frame_timing.h"

#include <algorithm>

namespace depthcue::capture {

FrameIdUnwrapper::Result FrameIdUnwrapper::next(std::uint64_t raw) {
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
