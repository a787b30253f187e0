#include "exposure_clock.h"

#include <algorithm>

namespace depthcue::gst {

std::int64_t exposure_pipeline_ns(const ClockPair& now, std::int64_t exposure_host_unix_ns) {
  const std::int64_t age = std::max<std::int64_t>(0, now.host_unix_ns - exposure_host_unix_ns);
  return now.pipeline_ns - age;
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
