// depthcue: pairing the frames of two free-running or synchronised cameras by
// timestamp, for the V4L2 backend (target depthcue_capture_v4l2_pairing: no V4L2
// dependency, so it is unit-tested on any machine). The Aravis backend has its own
// pairer with the same rule (depthcue/capture/aravis/stereo_pairer.h); the two could
// become one shared library.
//
// Rule: a left and a right frame form a pair when their timestamps differ by at most
// `tolerance_ns`. Frames of one side arrive in timestamp order. Matching is a merge of
// the two ordered streams: while both sides hold a frame, the older front frame is
// dropped as unpaired if it is more than the tolerance older than the other front
// (no later frame of the other side can be closer), otherwise the two fronts pair.
// Hence at most one side ever waits. A side that waits holds at most `max_pending`
// frames: when it is full its oldest frame is dropped (the other camera is late or
// gone). A frame older than the last one of its own side is dropped too
// (out_of_order: a clock step or a driver bug).
//
// The tolerance must be less than half the frame period, or one frame could pair
// with either of two neighbours; backends check that against their frame rate.
//
// The pairer only sees ids and timestamps; the caller keeps the frames (e.g. in
// slots numbered by id) and learns from each push() which ids paired and which were
// dropped, so it can recycle their storage. Unpaired frames are counted per side.
//
// Thread-safety: thread-bound (one capture thread).
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <vector>

namespace depthcue::capture::v4l2 {

enum class StereoSide { kLeft = 0, kRight = 1 };

/// Counters since construction (never reset by clear()).
struct PairingStatistics {
  std::uint64_t pairs = 0;
  std::uint64_t unpaired_left = 0;   ///< left frames dropped without a partner (any reason)
  std::uint64_t unpaired_right = 0;
  std::uint64_t out_of_order = 0;    ///< of those, frames older than their side's previous one
  std::int64_t max_abs_skew_ns = 0;  ///< the largest |t_left - t_right| of a formed pair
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

  /// Throws Error(kInvalidArgument) on a negative tolerance or max_pending = 0.
  explicit StereoPairer(Options options);

  /// Adds frame `id` of `side` taken at `timestamp_ns`. Appends the pairs formed and
  /// the frames dropped by this push to `pairs` and `dropped` (which the caller clears;
  /// their capacity is reused, so a steady stream does not allocate).
  void push(StereoSide side, std::uint64_t id, std::int64_t timestamp_ns, std::vector<Pair>* pairs,
            std::vector<Dropped>* dropped);

  /// Drops every waiting frame (counted as unpaired), e.g. when a camera is lost, and
  /// forgets the last timestamps (a restarted camera may start its clock again).
  void clear(std::vector<Dropped>* dropped);

  std::size_t pending(StereoSide side) const { return queue(side).size(); }
  const PairingStatistics& statistics() const { return stats_; }
  const Options& options() const { return options_; }

 private:
  struct Entry {
    std::uint64_t id;
    std::int64_t ns;
  };
  std::deque<Entry>& queue(StereoSide s) { return s == StereoSide::kLeft ? left_ : right_; }
  const std::deque<Entry>& queue(StereoSide s) const { return s == StereoSide::kLeft ? left_ : right_; }
  void count_unpaired(StereoSide s);
  void match(std::vector<Pair>* pairs, std::vector<Dropped>* dropped);

  Options options_;
  std::deque<Entry> left_, right_;
  bool have_last_[2] = {false, false};
  std::int64_t last_ns_[2] = {0, 0};
  PairingStatistics stats_;
};

}  // namespace depthcue::capture::v4l2
