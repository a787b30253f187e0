#include "depthcue/device/statistics.h"

#include <algorithm>

namespace depthcue::device {

StatisticsCollector::StatisticsCollector(std::chrono::milliseconds window) : window_(window) {}

void StatisticsCollector::trim(Clock::time_point now) const {
  const auto cut = now - window_;
  while (!captured_.empty() && captured_.front() < cut) captured_.pop_front();
  while (!processed_.empty() && processed_.front() < cut) processed_.pop_front();
  while (!latency_.empty() && latency_.front().t < cut) latency_.pop_front();
  while (!sent_.empty() && sent_.front().t < cut) sent_.pop_front();
  for (auto& s : stages_)
    while (!s.samples.empty() && s.samples.front().t < cut) s.samples.pop_front();
}

void StatisticsCollector::frame_captured() {
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = Clock::now();
  captured_.push_back(now);
  ++frames_captured_;
  trim(now);
}

void StatisticsCollector::frames_dropped_before_processing(std::uint64_t n) {
  std::lock_guard<std::mutex> lock(mu_);
  dropped_ += n;
}

void StatisticsCollector::frame_processed(const std::vector<protocol::StageTiming>& stages, double latency_ms,
                                          bool plain) {
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = Clock::now();
  processed_.push_back(now);
  ++frames_processed_;
  if (plain) ++frames_plain_;
  latency_.push_back({now, latency_ms});
  for (const auto& st : stages) {
    auto it = std::find_if(stages_.begin(), stages_.end(), [&](const Stage& s) { return s.name == st.name; });
    if (it == stages_.end()) {
      stages_.push_back({st.name, {}, 0});
      it = stages_.end() - 1;
    }
    const double ms = st.duration_us / 1000.0;
    it->samples.push_back({now, ms});
    it->last_ms = ms;
  }
  trim(now);
}

void StatisticsCollector::frame_sent(double ms) {
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = Clock::now();
  sent_.push_back({now, ms});
  trim(now);
}

void StatisticsCollector::processing_fault(bool gpu) {
  std::lock_guard<std::mutex> lock(mu_);
  if (gpu) ++gpu_faults_;
  last_fault_gpu_ = gpu;
}

void StatisticsCollector::frame_deadline_missed() {
  std::lock_guard<std::mutex> lock(mu_);
  ++frames_deadline_missed_;
}

void StatisticsCollector::processing_recovered() {
  std::lock_guard<std::mutex> lock(mu_);
  if (last_fault_gpu_) ++gpu_recoveries_;
}

void StatisticsCollector::set_enhanced_ready(bool ready) {
  std::lock_guard<std::mutex> lock(mu_);
  enhanced_ready_ = ready;
}

void StatisticsCollector::set_rectifying(bool on) {
  std::lock_guard<std::mutex> lock(mu_);
  rectifying_ = on;
}

void StatisticsCollector::set_matcher(const std::string& name) {
  std::lock_guard<std::mutex> lock(mu_);
  matcher_ = name;
}

void StatisticsCollector::set_disparity_quality(double bad2_percent) {
  std::lock_guard<std::mutex> lock(mu_);
  bad2_percent_ = bad2_percent;
}

void StatisticsCollector::frame_failed() {
  std::lock_guard<std::mutex> lock(mu_);
  ++failed_;
}

void StatisticsCollector::set_camera_connected(bool c) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!camera_known_) {
    if (!c) ++camera_lost_;
  } else if (c != camera_connected_) {
    ++(c ? camera_returned_ : camera_lost_);
  }
  camera_known_ = true;
  camera_connected_ = c;
}

void StatisticsCollector::set_capture_source(const capture::FrameSource* source, const std::string& kind) {
  std::lock_guard<std::mutex> lock(mu_);
  capture_source_ = source;
  capture_kind_ = source ? kind : std::string();
}

void StatisticsCollector::set_disparity_source(protocol::DisparitySource s) {
  std::lock_guard<std::mutex> lock(mu_);
  disparity_source_ = s;
}

void StatisticsCollector::set_focus(const protocol::FocusStatus& focus) {
  std::lock_guard<std::mutex> lock(mu_);
  focus_ = focus;
}

void StatisticsCollector::set_backend(const std::string& name) {
  std::lock_guard<std::mutex> lock(mu_);
  backend_ = name;
}

void StatisticsCollector::snapshot(protocol::Statistics* out) const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = Clock::now();
  trim(now);
  const double win_s = std::chrono::duration<double>(window_).count();
  const double up_s = std::chrono::duration<double>(now - start_).count();
  const double span = std::min(win_s, up_s);
  out->uptime_s = up_s;
  out->capture_fps = span > 0 ? captured_.size() / span : 0;
  out->processed_fps = span > 0 ? processed_.size() / span : 0;
  out->frames_captured = frames_captured_;
  out->frames_processed = frames_processed_;
  out->frames_dropped_before_processing = dropped_;
  out->frames_failed = failed_;
  out->stages.clear();
  for (const auto& s : stages_) {
    protocol::StageStatistics st;
    st.name = s.name;
    st.last_ms = s.last_ms;
    double sum = 0, mx = 0;
    for (const auto& x : s.samples) {
      sum += x.ms;
      mx = std::max(mx, x.ms);
    }
    st.mean_ms = s.samples.empty() ? s.last_ms : sum / s.samples.size();
    st.max_ms = s.samples.empty() ? s.last_ms : mx;
    out->stages.push_back(st);
  }
  double lsum = 0;
  for (const auto& x : latency_) lsum += x.ms;
  out->device_latency_mean_ms = latency_.empty() ? 0 : lsum / latency_.size();
  out->camera_connected = camera_connected_;
  out->capture = protocol::CaptureStatistics();
  out->capture.source_kind = capture_kind_;
  out->capture.camera_lost = camera_lost_;
  out->capture.camera_returned = camera_returned_;
  capture::CaptureStatistics cs;
  if (capture_source_ && capture_source_->statistics(&cs)) {
    for (const auto& c : cs.streams) {
      protocol::CaptureStreamStatistics p;
      p.role = c.role;
      p.name = c.name;
      p.frames_received = c.frames_received;
      p.frames_failed = c.frames_failed;
      p.frames_missing = c.frames_missing;
      p.frames_underrun = c.frames_underrun;
      p.frames_rejected = c.frames_rejected;
      p.frames_unpaired = c.frames_unpaired;
      p.packets_missing = c.packets_missing;
      p.packets_resent = c.packets_resent;
      p.resend_requests = c.resend_requests;
      out->capture.streams.push_back(std::move(p));
    }
    out->capture.pairs = cs.pairs;
    out->capture.unpaired_left = cs.unpaired_left;
    out->capture.unpaired_right = cs.unpaired_right;
    out->capture.out_of_order = cs.out_of_order;
    out->capture.max_pair_skew_us = cs.max_pair_skew_us;
  }
  out->disparity_source = disparity_source_;
  out->backend = backend_;
  out->frames_plain = frames_plain_;
  out->frames_deadline_missed = frames_deadline_missed_;
  out->gpu_faults = gpu_faults_;
  out->gpu_recoveries = gpu_recoveries_;
  std::vector<double> sent;
  sent.reserve(sent_.size());
  for (const auto& x : sent_) sent.push_back(x.ms);
  std::sort(sent.begin(), sent.end());
  auto pct = [&sent](double q) {
    return sent.empty() ? 0.0 : sent[std::min(sent.size() - 1, static_cast<std::size_t>(q * (sent.size() - 1) + 0.5))];
  };
  out->exposure_to_sent_p50_ms = pct(0.50);
  out->exposure_to_sent_p99_ms = pct(0.99);
  out->matcher = matcher_;
  out->disparity_bad2_percent = bad2_percent_;
  out->rectifying = rectifying_;
  out->enhanced_ready = enhanced_ready_;
  out->focus = focus_;
}

}  // namespace depthcue::device
