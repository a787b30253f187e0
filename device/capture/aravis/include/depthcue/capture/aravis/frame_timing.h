// depthcue: frame ids and timestamps of GigE Vision / USB3 Vision cameras.
//
// FrameIdUnwrapper turns the camera's frame (block) ids into a 64-bit count
// that never wraps. GigE Vision 1.x block ids are 16 bits, 0 is reserved and
// they go 65534, 65535, 1, 2, ... (Aravis's fake camera starts at 65401, so
// they wrap within seconds); a camera seen sending id 0 is taken not to reserve
// it. Ids wider than 16 bits (GigE Vision 2 extended
// ids, USB3 Vision) are taken as they are. Only complete frames' ids are
// followed; incomplete ones are only noted. A repeated or older id is stale and
// its frame ignored; but kRestartRun stale ids in a row that count up among
// themselves (at most 4 apart, plus the incomplete frames between them) are a
// camera that restarted its count (a reset, or an acquisition restarted behind
// our back): the unwrapper follows it from the last of them on, the unwrapped id
// still counting up, instead of ignoring every frame until the count passes the
// old one (up to 32767 frames at 16 bits, forever with wide ids). Limits: a
// 16-bit count that restarts more than 32767 ids behind the old one (from 40000
// to 1, say) is, modulo 65536, a jump forward (counted as missing frames), and
// Aravis itself drops a
// frame fewer than 100 ids behind its latest (a "late frame"), so such a restart
// never reaches the unwrapper and ends in the loss timeout.
//
// DeviceClockMapper puts a camera's timestamps (its own clock, ns, any epoch)
// on the host's CLOCK_MONOTONIC: offset = the smallest (host arrival - device
// time) over a sliding window of frames, so the mapped time of a frame is never
// later than its arrival and a camera clock that drifts against the host's is
// followed within one window. A device clock that jumps (a camera reset) restarts
// the estimate; a camera without a clock (timestamps 0 or not advancing) falls
// back to the arrival time.
//
// Thread-safety: value types, not thread-safe (one per camera, one thread).
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>

#include "depthcue/capture/ring_queue.h"

namespace depthcue::capture {

class FrameIdUnwrapper {
 public:
  struct Result {
    std::uint64_t id = 0;       ///< the unwrapped id (the first id seen is kept as it is)
    std::uint64_t missing = 0;  ///< ids skipped since the previous one, less the incomplete frames
                                ///< noted in between: frames never received
    bool stale = false;         ///< a repeated or older id than the last one: ignore the frame
    bool restarted = false;     ///< the camera restarted its count; this frame is the first of the new one
  };
  /// Stale ids in a row, counting up, that make a restart.
  static constexpr int kRestartRun = 3;

  /// The id of a complete frame.
  Result next(std::uint64_t raw_id);
  /// An incomplete frame arrived. Its id is not to be trusted (Aravis takes it from
  /// the leader packet, which may be the one lost), so it is only counted: it is
  /// no frame missing, and a restarted count may be that much further on.
  void note_incomplete() { ++incomplete_; }
  void reset() {
    started_ = false;
    stale_run_ = 0;
    incomplete_ = 0;
  }
  bool started() const { return started_; }
  /// The latest raw id followed (0 before the first).
  std::uint64_t last_raw() const { return started_ ? last_raw_ : 0; }
  /// Times the camera was followed onto a new count.
  std::uint64_t restarts() const { return restarts_; }

 private:
  /// 1 .. 0x7FFF steps from `from` to `to` in the current id width; 0 if not forward.
  std::uint64_t forward_steps(std::uint64_t from, std::uint64_t to) const;
  /// next() without the restart rule.
  Result next_in_count(std::uint64_t raw_id);

  bool started_ = false;
  std::uint64_t incomplete_ = 0; ///< incomplete frames since the latest id followed
  int stale_run_ = 0;           ///< stale ids in a row, each a few steps on from the one before
  std::uint64_t stale_raw_ = 0; ///< the latest of them
  std::uint64_t restarts_ = 0;
  bool wide_ = false;           ///< ids above 16 bits were seen: no wrapping
  bool zero_used_ = false;      ///< the camera sent id 0 (it does not reserve it)
  std::uint64_t last_raw_ = 0;
  std::uint64_t last_id_ = 0;
};

class DeviceClockMapper {
 public:
  /// `window`: frames over which the minimum is taken, >= 1. `jump_ns`: a sample
  /// whose (host - device) exceeds the current offset by more than this restarts
  /// the estimate (the device clock went backwards or the host stalled that long).
  explicit DeviceClockMapper(std::size_t window = 64, std::int64_t jump_ns = 1'000'000'000);

  /// The capture time of a frame on the host clock. `device_ns`: the camera's
  /// timestamp; `host_ns`: when the host received the frame (CLOCK_MONOTONIC).
  std::int64_t map(std::uint64_t device_ns, std::int64_t host_ns);

  void reset();
  bool has_device_clock() const { return device_clock_; }
  std::uint64_t restarts() const { return restarts_; }  ///< estimate restarts after a jump

 private:
  std::size_t window_;
  std::int64_t jump_ns_;
  std::uint64_t index_ = 0;
  RingQueue<std::pair<std::uint64_t, std::int64_t>> mins_;  ///< (sample index, host - device), increasing
  bool have_last_ = false;
  std::uint64_t last_device_ = 0;
  bool device_clock_ = true;
  std::uint64_t restarts_ = 0;
};

}  // namespace depthcue::capture
