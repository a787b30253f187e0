// depthcue: the device's running statistics: frame rates and per-stage latencies
// over a sliding window, and counters since start.
//
// Thread-safety: thread-safe (the frame loop writes, control requests read).
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

#include "depthcue/protocol/types.h"

namespace depthcue::device {

class StatisticsCollector {
 public:
  explicit StatisticsCollector(std::chrono::milliseconds window = std::chrono::milliseconds(2000));

  void frame_captured();
  void frames_dropped_before_processing(std::uint64_t n);
  /// One processed frame: its stages (in order) and capture-to-ready latency.
  void frame_processed(const std::vector<protocol::StageTiming>& stages, double device_latency_ms);
  void frame_failed();
  void set_camera_connected(bool connected);
  void set_disparity_source(protocol::DisparitySource s);
  void set_backend(const std::string& name);

  /// The device-wide fields of Statistics (the caller adds connections and queues).
  void snapshot(protocol::Statistics* out) const;

 private:
  using Clock = std::chrono::steady_clock;
  struct Sample {
    Clock::time_point t;
    double ms;
  };
  struct Stage {
    std::string name;
    std::deque<Sample> samples;
    double last_ms = 0;
  };
  void trim(Clock::time_point now) const;

  const Clock::duration window_;
  const Clock::time_point start_ = Clock::now();
  mutable std::mutex mu_;
  mutable std::deque<Clock::time_point> captured_, processed_;
  mutable std::vector<Stage> stages_;
  mutable std::deque<Sample> latency_;
  std::uint64_t frames_captured_ = 0, frames_processed_ = 0, dropped_ = 0, failed_ = 0;
  bool camera_connected_ = false;
  protocol::DisparitySource disparity_source_ = protocol::DisparitySource::kNone;
  std::string backend_;
};

}  // namespace depthcue::device
