#include "exposure_clock.h"

#include <algorithm>
#include <limits>

namespace depthcue::gst {

namespace {
constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
std::int64_t add_saturated(std::int64_t a, std::int64_t b) {
  std::int64_t r;
  return __builtin_add_overflow(a, b, &r) ? (b > 0 ? kMax : kMin) : r;
}
std::int64_t sub_saturated(std::int64_t a, std::int64_t b) {
  std::int64_t r;
  return __builtin_sub_overflow(a, b, &r) ? (b < 0 ? kMax : kMin) : r;
}
}  // namespace

std::int64_t exposure_host_unix_ns(std::int64_t device_stamp_ns, std::int64_t offset_ns) {
  return add_saturated(device_stamp_ns, offset_ns);
}

std::int64_t frame_age_ns(const ClockPair& now, std::int64_t exposure_host_unix_ns) {
  return std::max<std::int64_t>(0, sub_saturated(now.host_unix_ns, exposure_host_unix_ns));
}

std::int64_t exposure_pipeline_ns(const ClockPair& now, std::int64_t exposure_host_unix_ns) {
  return sub_saturated(now.pipeline_ns, frame_age_ns(now, exposure_host_unix_ns));
}

bool ExposureTimestamps::pts(std::int64_t exposure_pipeline_ns, std::int64_t base_time_ns, std::int64_t* pts_ns) {
  if (exposure_pipeline_ns < base_time_ns) return false;
  std::int64_t t = exposure_pipeline_ns - base_time_ns;
  if (have_last_ && t <= last_) {
    t = last_ + 1;
    ++adjusted_;
  }
  have_last_ = true;
  last_ = t;
  *pts_ns = t;
  return true;
}

}  // namespace depthcue::gst
