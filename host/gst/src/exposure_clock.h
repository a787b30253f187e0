// depthcuesrc: the device's exposure times as pipeline running times.
//
// A frame's header carries its exposure time on the device's clock
// (FrameMeta::capture_time_unix_ns); the host SDK maps it onto this host's
// system clock (Frame::device_clock_offset_ns: the estimated host - device
// offset, docs/SDK.md "The age and the device's clock"). A GStreamer pipeline
// runs on its own clock (usually the monotonic system clock, but it may be an
// audio or a network clock), whose epoch has nothing to do with Unix time. So
// the element does not convert epochs: it reads the pipeline clock and the host
// system clock at one instant, takes the frame's age on the host clock
// (now - exposure, both Unix ns) and subtracts that age from the pipeline
// clock's now. The buffer's PTS is that clock time minus the element's base
// time (running time). Only a duration crosses between the clocks, so the two
// clocks' rates may differ by the usual few ppm (microseconds over a frame's
// age) and steps of the host's system clock (NTP) move one frame at most.
//
// Thread-safety: value types and pure functions; ExposureTimestamps is
// thread-bound (the element's streaming thread).
#pragma once

#include <cstdint>

namespace depthcue::gst {

/// The pipeline clock and the host system clock read at the same instant.
struct ClockPair {
  std::int64_t pipeline_ns = 0;   ///< gst_clock_get_time() of the pipeline clock
  std::int64_t host_unix_ns = 0;  ///< the host system clock (CLOCK_REALTIME), Unix ns
};

/// The frame's exposure on the host clock: the device's stamp plus the SDK's
/// offset (Frame::device_clock_offset_ns), saturated at the int64 range (a
/// broken or hostile device's stamp cannot overflow it).
std::int64_t exposure_host_unix_ns(std::int64_t device_stamp_ns, std::int64_t offset_ns);
/// The frame's age now: now.host_unix_ns - exposure, at least 0, saturated.
std::int64_t frame_age_ns(const ClockPair& now, std::int64_t exposure_host_unix_ns);

/// The pipeline clock time at which the frame was exposed: `now.pipeline_ns`
/// minus the frame's age (now.host_unix_ns - exposure_host_unix_ns). An age
/// below 0 (the offset estimate is short by the smallest transport time, or the
/// clocks are synchronised and the device's runs ahead) counts as 0: a frame is
/// never stamped later than it arrived.
std::int64_t exposure_pipeline_ns(const ClockPair& now, std::int64_t exposure_host_unix_ns);

/// Turns the pipeline clock times of successive frames into rising running
/// times (PTS): frames exposed before the base time (queued before the pipeline
/// started playing) have none and are to be dropped; a time not after the
/// previous frame's (the SDK's offset estimate moved by more than a frame's
/// spacing, the host clock stepped back) is moved to 1 ns after it, so
/// timestamps always rise.
class ExposureTimestamps {
 public:
  /// A new run (start, or after a flush): forgets the previous frame.
  void reset() { have_last_ = false; }
  /// false: the frame was exposed before `base_time_ns` (no PTS).
  bool pts(std::int64_t exposure_pipeline_ns, std::int64_t base_time_ns, std::int64_t* pts_ns);
  /// Frames whose time was moved to keep the timestamps rising.
  std::uint64_t adjusted() const { return adjusted_; }

 private:
  bool have_last_ = false;
  std::int64_t last_ = 0;
  std::uint64_t adjusted_ = 0;
};

}  // namespace depthcue::gst
