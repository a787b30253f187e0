#include "source_settings.h"

#include <algorithm>
#include <cmath>
#include <set>

namespace depthcue::gst {

Status effects_assignments(const std::string& text, std::vector<std::string>* out) {
  out->clear();
  std::vector<std::string> names;
  std::string cur;
  for (char c : text + ",") {
    if (c == ',' || c == ' ' || c == '\t') {
      if (!cur.empty()) names.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (names.empty()) return Status::ok();
  const auto& known = protocol::effect_names();
  std::string list;
  for (const auto& k : known) list += k + ", ";
  std::set<std::string> on;
  bool none = false;
  for (const auto& n : names) {
    if (n == "none") {
      none = true;
      continue;
    }
    if (std::find(known.begin(), known.end(), n) == known.end()) {
      std::string shown = n.size() > 32 ? n.substr(0, 32) + "..." : n;  // a bounded echo of the input
      for (char& ch : shown)
        if (static_cast<unsigned char>(ch) < 0x20 || static_cast<unsigned char>(ch) >= 0x7f) ch = '?';
      return {StatusCode::kInvalidArgument, "effects: '" + shown + "' is not an effect (" + list + "or none)"};
    }
    on.insert(n);
  }
  if (none && !on.empty())
    return {StatusCode::kInvalidArgument, "effects: 'none' cannot be combined with effects to switch on"};
  for (const auto& k : known) out->push_back(k + ".enabled=" + (on.count(k) ? "on" : "off"));
  return Status::ok();
}

namespace {
std::uint64_t ms_to_ns(double ms) { return static_cast<std::uint64_t>(std::ceil(ms)) * 1000000ull; }
}  // namespace

void LatencyTracker::reset(const protocol::Statistics& device, double fps, int queued_frames) {
  period_ns_ = fps > 0 && std::isfinite(fps) ? static_cast<std::uint64_t>(1e9 / fps) : 0;
  queued_frames_ = queued_frames;
  if (device.exposure_to_sent_p99_ms > 0) min_ns_ = ms_to_ns(device.exposure_to_sent_p99_ms);
  else if (device.device_latency_mean_ms > 0) min_ns_ = ms_to_ns(device.device_latency_mean_ms);
  else min_ns_ = period_ns_;
  max_ns_ = min_ns_ + period_ns_ * static_cast<std::uint64_t>(std::max(0, queued_frames_));
}

bool LatencyTracker::observe(std::int64_t age_ns) {
  if (age_ns <= 0 || age_ns > kMaxAgeNs || static_cast<std::uint64_t>(age_ns) <= min_ns_) return false;
  min_ns_ = ms_to_ns(1.25 * static_cast<double>(age_ns) / 1e6);
  max_ns_ = min_ns_ + period_ns_ * static_cast<std::uint64_t>(std::max(0, queued_frames_));
  return true;
}

}  // namespace depthcue::gst
