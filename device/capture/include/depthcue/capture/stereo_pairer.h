// depthcue: pairing the frames of a left and a right camera by timestamp, shared by
// the capture backends (V4L2 with two nodes, Aravis with two cameras). Target
// depthcue_capture_pairing: no device dependency, so it is unit-tested on any machine
// (tests/capture/test_stereo_pairer.cpp).
//
// Rule: a left and a right frame form a pair when their timestamps (one clock for both
// sides) differ by at most `tolerance_ns` (inclusive). Frames of one side arrive in
// timestamp order. Matching is a merge of the two ordered streams: while both sides
// hold a frame, the older front frame is dropped as unpaired if it is more than the
// tolerance older than the other front (every later frame of the other side is later
// still, so none can come closer), otherwise the two fronts pair. Hence at most one
// side ever waits. A side that waits holds at most `max_pending` frames: when it is
// full its oldest frame is dropped (the other camera is late or gone). A frame older
// than the last one of its own side is dropped too (out_of_order: a clock step or a
// driver bug). With the tolerance below half the frame period (the backends check it
// against their frame rate) at most one partner is within reach, so this greedy merge
// is the best pairing.
//
// Frames are opaque ids chosen by the caller (slot numbers, buffer pointers, frame
// ids): the pairer never interprets them, so ids that wrap (16-bit GigE Vision block
// ids) or repeat across a reconnection do not matter; only timestamps order frames.
// The caller keeps the frames and learns from each push() which ids paired and which
// were dropped, so it can recycle their storage; every id pushed comes back exactly
// once (in a pair or dropped), clear() returning those still waiting.
//
// Nothing allocates per frame: the queues are fixed rings of max_pending + 1, and
// the output vectors are the caller's (their capacity is reused).
//
// Thread-safety: thread-bound (one capture thread).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "depthcue/capture/ring_queue.h"

namespace depthcue::capture {

enum class StereoSide { kLeft = 0, kRight = 1 };
const char* to_string(StereoSide side);  ///< "left", "right"

/// Counters since construction (never reset by clear()): monotonic.
struct PairingStatistics {
  std::uint64_t pairs = 0;
  std::uint64_t unpaired_left = 0;   ///< left frames dropped without a partner (any reason, clear() included)
  std::uint64_t unpaired_right = 0;
  std::uint64_t out_of_order = 0;    ///< of those, frames older than their side's previous one
  std::int64_t max_abs_skew_ns = 0;  ///< the largest |t_left - t_right| of a formed pair
  std::int64_t last_abs_skew_ns = 0; ///< |t_left - t_right| of the latest pair
};

class StereoPairer {
 public:
  struct Options {
    std::int64_t tolerance_ns = 5'000'000;  ///< >= 0
    std::size_t max_pending = 4;            ///< >= 1 frames waiting per side
  };
  struct Pair {
    std::uint64_t left_id = 0, right_id = 0;
    std::int64_t left_ns = 0, right_ns = 0;
    std::int64_t skew_ns() const { return left_ns - right_ns; }
  };
  struct Dropped {
    StereoSide side = StereoSide::kLeft;
    std::uint64_t id = 0;
  };

  /// Throws Error(kInvalidArgument) naming the field on a negative tolerance or
  /// max_pending = 0.
  explicit StereoPairer(Options options);

  /// Adds frame `id` of `side` taken at `timestamp_ns`. Appends the pairs formed
  /// (in time order) and the frames dropped by this push to `pairs` and `dropped`
  /// (not cleared: the caller clears them).
  void push(StereoSide side, std::uint64_t id, std::int64_t timestamp_ns, std::vector<Pair>* pairs,
            std::vector<Dropped>* dropped);

  /// Drops every waiting frame (counted as unpaired), e.g. when a camera is lost, and
  /// forgets the last timestamps (a restarted camera may start its clock again).
  void clear(std::vector<Dropped>* dropped);

  std::size_t pending(StereoSide side) const { return q_[static_cast<int>(side)].size(); }
  const PairingStatistics& statistics() const { return stats_; }
  const Options& options() const { return options_; }

 private:
  struct Entry {
    std::uint64_t id = 0;
    std::int64_t ns = 0;
  };
  void drop_front(int side, std::vector<Dropped>* dropped);
  void count_unpaired(int side);
  void match(std::vector<Pair>* pairs, std::vector<Dropped>* dropped);

  Options options_;
  RingQueue<Entry> q_[2];  ///< capacity max_pending + 1
  bool have_last_[2] = {false, false};
  std::int64_t last_ns_[2] = {0, 0};
  PairingStatistics stats_;
};

}  // namespace depthcue::capture
