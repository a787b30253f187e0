// depthcue host SDK: the picture watch (docs/SDK.md, "Frozen, late, stalled").
// The three malfunctions of a camera-monitor system that camera-monitor safety
// work lists beside a lost camera, raised by the SDK as events
// (protocol::Event::Kind::kFrozen, kLate, kStalled, through the Device's event
// callback), each once when it starts (raised = true) and once when it ends
// (raised = false):
//
//   frozen   live (not stale) frames keep coming but the camera's picture does
//            not change: the same FrameHeader.content_hash (a sample of the
//            camera image as captured, docs/PROTOCOL.md) on at least
//            frozen_frames consecutive frames whose exposure times span at least
//            frozen_after. Cleared by the first frame with another hash.
//   late     a live frame is older than late_after when its last byte arrives
//            (age = arrival - exposure, the exposure mapped onto the host clock:
//            DeviceClockEstimator). Cleared after late_clear_frames consecutive
//            frames within the limit.
//   stalled  no live frame for stalled_after (at least three frame intervals of a
//            rate-limited subscription): raised by the Device's watchdog thread,
//            without waiting for a frame. Cleared by the next live frame.
//
// Stale frames (the last good frame repeated while the camera is lost) are not
// live: they neither reset the stall timer nor count as repeats or as late.
//
// Thread-safety: DeviceClockEstimator and PictureWatch are thread-bound (the
// Device serialises its calls to them); the options are a value type.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "depthcue/host/export.h"
#include "depthcue/protocol/types.h"
#include "depthcue/status.h"

namespace depthcue::host {

/// How a frame's exposure time (device clock) is put onto the host clock.
enum class DeviceClock {
  /// The offset between the clocks is estimated from the frames and heartbeats
  /// themselves (DeviceClockEstimator): right whether or not the clocks are
  /// synchronised; the age it gives is short by the smallest transport time of a
  /// record header seen (well under a millisecond on a link).
  kEstimated,
  /// Both system clocks are synchronised (PTP, NTP; always on loopback): the
  /// exposure time is taken as it is.
  kSynchronised,
};
DEPTHCUE_HOST_API const char* to_string(DeviceClock c);  ///< "estimated", "synchronised"

struct PictureWatchOptions {
  /// frozen: at least this many consecutive live frames with the same content
  /// hash, [2, 10000]; 0 = no frozen check.
  int frozen_frames = 3;
  /// frozen: ... whose exposure times span at least this long, [0, 600000] ms.
  std::chrono::milliseconds frozen_after{500};
  /// late: a frame older than this on arrival, [1, 600000] ms; 0 = no late check.
  /// 200 ms: the latency bound of ISO 16505 (camera-monitor systems).
  std::chrono::milliseconds late_after{200};
  /// late: cleared after this many consecutive frames within the limit, [1, 1000].
  int late_clear_frames = 3;
  /// stalled: no live frame for this long, [1, 600000] ms; 0 = no stall check.
  std::chrono::milliseconds stalled_after{500};
  DeviceClock clock = DeviceClock::kEstimated;
};

/// kInvalidArgument naming the field ("picture_watch.frozen_frames = 1 is out of
/// range [2, 10000] (0 = off)") for a value out of the ranges above.
DEPTHCUE_HOST_API Status validate(const PictureWatchOptions& o);

/// The offset of the device's clock from the host's: every device timestamp that
/// the host receives (a frame's send time, a heartbeat's time) was stamped
/// before it arrived, so host_receive - device_stamp = offset + transport time
/// >= offset. The smallest such difference over a sliding window (10 to 20 s, so
/// that clock drift is followed) is the estimate: offset plus the smallest
/// transport time of a small record. Samples are taken when a record's header
/// arrives, before its payload, so a frame's size does not add to them.
class DEPTHCUE_HOST_API DeviceClockEstimator {
 public:
  static constexpr std::int64_t kWindowNs = 10'000'000'000;  ///< one half of the window
  /// `device_unix_ns`: a device timestamp; `host_unix_ns`: when it arrived (host
  /// system clock); `host_steady_ns`: the same moment on the steady clock.
  void sample(std::int64_t device_unix_ns, std::int64_t host_unix_ns, std::int64_t host_steady_ns);
  bool known() const { return have_current_ || have_previous_; }
  /// host - device, ns (0 while unknown).
  std::int64_t offset_ns() const;
  /// A new connection: the device may have restarted or its clock stepped.
  void reset();

 private:
  std::int64_t bucket_start_ns_ = 0;
  std::int64_t current_ = 0, previous_ = 0;
  bool have_current_ = false, have_previous_ = false;
};

/// One subscription's watch: the rules above on what it is told, no threads and
/// no clock of its own (the Device feeds it frames, their ages and the time).
class DEPTHCUE_HOST_API PictureWatch {
 public:
  /// `subscription_id` and `stream` go into its events; `max_rate_fps` (0 =
  /// every frame) stretches the stall limit to three of its frame intervals.
  PictureWatch(const PictureWatchOptions& options, std::uint32_t subscription_id, protocol::StreamKind stream,
               float max_rate_fps, std::int64_t start_steady_ns);

  /// A frame arrived at `host_unix_ns` / `steady_ns`, `age_ns` after its
  /// exposure (on the host clock). Appends the events it raises or clears.
  void on_frame(const protocol::FrameMeta& meta, std::int64_t age_ns, std::int64_t host_unix_ns,
                std::int64_t steady_ns, std::vector<protocol::Event>* out);
  /// The watchdog at `steady_ns`: appends kStalled when no live frame came within
  /// the limit; `why` (may be empty) says what is known ("reconnecting: ...",
  /// "the device says: camera lost: ...").
  void check(std::int64_t host_unix_ns, std::int64_t steady_ns, const std::string& why,
             std::vector<protocol::Event>* out);

  bool frozen() const { return frozen_; }
  bool late() const { return late_; }
  bool stalled() const { return stalled_; }
  /// The stall limit in effect, ns.
  std::int64_t stall_limit_ns() const { return stall_limit_ns_; }

 private:
  protocol::Event event(protocol::Event::Kind kind, bool raised, double ms, std::int64_t host_unix_ns,
                        std::string text) const;

  PictureWatchOptions o_;
  std::uint32_t id_;
  protocol::StreamKind stream_;
  std::int64_t stall_limit_ns_;
  // frozen
  bool have_hash_ = false;
  std::uint64_t hash_ = 0;
  int run_frames_ = 0;
  std::int64_t run_start_ns_ = 0;  // exposure of the first frame of the run (device clock)
  bool frozen_ = false;
  // late
  bool late_ = false;
  int on_time_run_ = 0;
  // stalled
  std::int64_t last_live_steady_ns_;
  bool stalled_ = false;
};

}  // namespace depthcue::host
