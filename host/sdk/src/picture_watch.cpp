#include "depthcue/host/picture_watch.h"

#include <algorithm>
#include <cstdio>

namespace depthcue::host {


const char* to_string(DeviceClock c) { return c == DeviceClock::kEstimated ? "estimated" : "synchronised"; }

namespace {
Status out_of_range(const char* field, long long v, const char* range) {
  return {StatusCode::kInvalidArgument,
          std::string("picture_watch.") + field + " = " + std::to_string(v) + " is out of range " + range};
}
std::string ms_text(double ms) {
  char b[32];
  std::snprintf(b, sizeof b, "%.0f ms", ms);
  return b;
}
}  // namespace

Status validate(const PictureWatchOptions& o) {
  if (o.frozen_frames != 0 && (o.frozen_frames < 2 || o.frozen_frames > 10000))
    return out_of_range("frozen_frames", o.frozen_frames, "[2, 10000] (0 = off)");
  if (o.frozen_after.count() < 0 || o.frozen_after.count() > 600000)
    return out_of_range("frozen_after_ms", o.frozen_after.count(), "[0, 600000]");
  if (o.late_after.count() < 0 || o.late_after.count() > 600000)
    return out_of_range("late_after_ms", o.late_after.count(), "[1, 600000] (0 = off)");
  if (o.late_clear_frames < 1 || o.late_clear_frames > 1000)
    return out_of_range("late_clear_frames", o.late_clear_frames, "[1, 1000]");
  if (o.stalled_after.count() < 0 || o.stalled_after.count() > 600000)
    return out_of_range("stalled_after_ms", o.stalled_after.count(), "[1, 600000] (0 = off)");
  if (o.clock != DeviceClock::kEstimated && o.clock != DeviceClock::kSynchronised)
    return {StatusCode::kInvalidArgument, "picture_watch.clock is neither estimated nor synchronised"};
  return Status::ok();
}

// ---------------------------------------------------------------------------
void DeviceClockEstimator::sample(std::int64_t device_unix_ns, std::int64_t host_unix_ns, std::int64_t steady_ns) {
  if (device_unix_ns <= 0) return;  // a device that does not stamp
  if (!have_current_ && !have_previous_) bucket_start_ns_ = steady_ns;
  if (steady_ns - bucket_start_ns_ >= kWindowNs) {
    // Two buckets of kWindowNs: the estimate forgets what is older than 2 windows.
    previous_ = current_;
    have_previous_ = have_current_ && steady_ns - bucket_start_ns_ < 2 * kWindowNs;
    have_current_ = false;
    bucket_start_ns_ = steady_ns;
  }
  const std::int64_t d = host_unix_ns - device_unix_ns;
  if (!have_current_ || d < current_) current_ = d;
  have_current_ = true;
}

std::int64_t DeviceClockEstimator::offset_ns() const {
  if (have_current_ && have_previous_) return std::min(current_, previous_);
  if (have_current_) return current_;
  if (have_previous_) return previous_;
  return 0;
}

void DeviceClockEstimator::reset() { *this = DeviceClockEstimator(); }

// ---------------------------------------------------------------------------
PictureWatch::PictureWatch(const PictureWatchOptions& options, std::uint32_t subscription_id,
                           protocol::StreamKind stream, float max_rate_fps, std::int64_t start_steady_ns)
    : o_(options), id_(subscription_id), stream_(stream), last_live_steady_ns_(start_steady_ns) {
  stall_limit_ns_ = std::chrono::duration_cast<std::chrono::nanoseconds>(o_.stalled_after).count();
  if (max_rate_fps > 0 && stall_limit_ns_ > 0)
    stall_limit_ns_ = std::max(stall_limit_ns_, static_cast<std::int64_t>(3e9 / max_rate_fps));
}

protocol::Event PictureWatch::event(protocol::Event::Kind kind, bool raised, double ms, std::int64_t host_unix_ns,
                                 std::string text) const {
  protocol::Event e;
  e.kind = kind;
  e.raised = raised;
  e.duration_ms = ms;
  e.time_unix_ns = host_unix_ns;
  e.subscription_id = id_;
  e.stream = stream_;
  e.text = std::move(text);
  return e;
}

void PictureWatch::on_frame(const protocol::FrameMeta& m, std::int64_t age_ns, std::int64_t host_unix_ns,
                            std::int64_t steady_ns, std::vector<protocol::Event>* out) {
  if (m.stale) return;  // not live: the camera is lost (the device said so); see the class comment
  using Kind = protocol::Event::Kind;
  // stalled
  const double gap_ms = (steady_ns - last_live_steady_ns_) / 1e6;
  last_live_steady_ns_ = steady_ns;
  if (stalled_) {
    stalled_ = false;
    out->push_back(event(Kind::kStalled, false, gap_ms, host_unix_ns, "a frame after " + ms_text(gap_ms)));
  }
  // frozen
  if (o_.frozen_frames > 0) {
    if (m.content_hash == 0) {
      have_hash_ = false;  // a device that does not say: nothing to compare
      run_frames_ = 0;
    } else if (have_hash_ && m.content_hash == hash_) {
      ++run_frames_;
      const double span_ms = (m.capture_time_unix_ns - run_start_ns_) / 1e6;
      if (!frozen_ && run_frames_ >= o_.frozen_frames && span_ms >= static_cast<double>(o_.frozen_after.count())) {
        frozen_ = true;
        out->push_back(event(Kind::kFrozen, true, span_ms, host_unix_ns,
                             "the camera image has not changed for " + std::to_string(run_frames_) + " frames (" +
                                 ms_text(span_ms) + " of exposure time) while frames keep coming"));
      }
    } else {
      if (frozen_) {
        frozen_ = false;
        const double span_ms = (m.capture_time_unix_ns - run_start_ns_) / 1e6;
        out->push_back(event(Kind::kFrozen, false, span_ms, host_unix_ns,
                             "the camera image changes again (after " + ms_text(span_ms) + ")"));
      }
      have_hash_ = true;
      hash_ = m.content_hash;
      run_frames_ = 1;
      run_start_ns_ = m.capture_time_unix_ns;
    }
  }
  // late
  if (o_.late_after.count() > 0) {
    const double age_ms = age_ns / 1e6;
    if (age_ms > static_cast<double>(o_.late_after.count())) {
      on_time_run_ = 0;
      if (!late_) {
        late_ = true;
        out->push_back(event(Kind::kLate, true, age_ms, host_unix_ns,
                             "frame " + std::to_string(m.capture_sequence) + " arrived " + ms_text(age_ms) +
                                 " after its exposure (limit " + ms_text(static_cast<double>(o_.late_after.count())) +
                                 ")"));
      }
    } else if (late_ && ++on_time_run_ >= o_.late_clear_frames) {
      late_ = false;
      out->push_back(event(Kind::kLate, false, age_ms, host_unix_ns,
                           std::to_string(on_time_run_) + " frames in a row within the limit (the last " +
                               ms_text(age_ms) + " old)"));
    }
  }
}

void PictureWatch::check(std::int64_t host_unix_ns, std::int64_t steady_ns, const std::string& why,
                         std::vector<protocol::Event>* out) {
  if (stall_limit_ns_ <= 0 || stalled_) return;
  const std::int64_t gap = steady_ns - last_live_steady_ns_;
  if (gap <= stall_limit_ns_) return;
  stalled_ = true;
  const double gap_ms = gap / 1e6;
  out->push_back(event(protocol::Event::Kind::kStalled, true, gap_ms, host_unix_ns,
                       "no frame for " + ms_text(gap_ms) + " (limit " + ms_text(stall_limit_ns_ / 1e6) + ")" +
                           (why.empty() ? "" : ": " + why)));
}

}  // namespace depthcue::host
