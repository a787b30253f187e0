// depthcue: the device's running statistics: frame rates and per-stage latencies
// over a sliding window, and counters since start; the capture backend's own
// counters (FrameSource::statistics()) and the camera-lost / camera-back events.
//
// Thread-safety: thread-safe (the frame loop writes, control requests read).
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

#include "depthcue/capture/frame_source.h"
#include "depthcue/protocol/types.h"

namespace depthcue::device {

class StatisticsCollector {
 public:
  explicit StatisticsCollector(std::chrono::milliseconds window = std::chrono::milliseconds(2000));

  void frame_captured();
  void frames_dropped_before_processing(std::uint64_t n);
  /// One processed frame: its stages (in order), capture-to-published latency,
  /// and whether it went out as the plain picture.
  void frame_processed(const std::vector<protocol::StageTiming>& stages, double device_latency_ms,
                       bool plain = false);
  /// The last byte of a frame was written to a client, `ms` after its exposure.
  void frame_sent(double exposure_to_sent_ms);
  /// A processing fault (on the GPU: counted in gpu_faults) and a recovery from one.
  void processing_fault(bool gpu);
  void processing_recovered();
  /// A frame sent as the plain picture because its enhancement missed the deadline.
  void frame_deadline_missed();
  void set_enhanced_ready(bool ready);
  void set_rectifying(bool on);
  void set_matcher(const std::string& name);
  /// The matcher's bad-2.0 in percent on the last sampled frame (-1 unknown).
  void set_disparity_quality(double bad2_percent);
  void frame_failed();
  /// Also counts the camera events: the first call with false (the source did not
  /// start) and every change to false is one camera_lost, every change to true
  /// after that one camera_returned (the frame loop sends an event for each).
  void set_camera_connected(bool connected);
  /// The source whose counters snapshot() reports as Statistics::capture (null:
  /// none). The caller keeps it alive until it sets another or null; its
  /// statistics() must be thread-safe.
  void set_capture_source(const capture::FrameSource* source, const std::string& kind);
  void set_disparity_source(protocol::DisparitySource s);
  void set_backend(const std::string& name);
  /// The latest processed frame's focus and why (Statistics::focus).
  void set_focus(const protocol::FocusStatus& focus);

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
  mutable std::deque<Sample> sent_;  // exposure -> last byte sent
  std::uint64_t frames_captured_ = 0, frames_processed_ = 0, dropped_ = 0, failed_ = 0;
  bool camera_connected_ = false;
  bool camera_known_ = false;  ///< set_camera_connected() was called
  std::uint64_t camera_lost_ = 0, camera_returned_ = 0;
  const capture::FrameSource* capture_source_ = nullptr;
  std::string capture_kind_;
  protocol::DisparitySource disparity_source_ = protocol::DisparitySource::kNone;
  std::string backend_;
  std::uint64_t frames_plain_ = 0, gpu_faults_ = 0, gpu_recoveries_ = 0, frames_deadline_missed_ = 0;
  bool last_fault_gpu_ = false;
  bool enhanced_ready_ = false, rectifying_ = false;
  std::string matcher_;
  double bad2_percent_ = -1;
  protocol::FocusStatus focus_;
};

}  // namespace depthcue::device
