// depthcue: pairs the frames of a left and a right camera by timestamp.
//
// Each side's frames arrive in time order. A left frame L and a right frame R
// pair when |t_L - t_R| <= tolerance. The oldest waiting frames are compared:
// when they are too far apart, the older one can never find a partner (every
// later frame of the other side is later still), so it is dropped and counted.
// With tolerance < half the frame period (AravisConfig checks it), at most one
// partner is within reach, so this greedy merge is the best pairing. A side that
// runs ahead while the other is silent keeps at most `max_waiting` frames; older
// ones are dropped.
//
// Frames are opaque tokens (the caller's buffers); the pairer says what to do
// with each: pair it, or give it back.
//
// Thread-safety: not thread-safe (one thread).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "depthcue/capture/aravis/ring_queue.h"

namespace depthcue::capture {

class StereoPairer {
 public:
  enum class Side : int { kLeft = 0, kRight = 1 };
  struct Frame {
    std::int64_t time_ns = 0;  ///< on one clock for both sides
    std::uint64_t token = 0;
  };
  struct Pair {
    Frame left, right;
  };
  struct Output {
    std::vector<Pair> pairs;              ///< in time order
    std::vector<Frame> dropped[2];        ///< unpaired, by side (index = Side)
    void clear() {
      pairs.clear();
      dropped[0].clear();
      dropped[1].clear();
    }
  };

  /// tolerance_ns >= 0, max_waiting >= 1.
  StereoPairer(std::int64_t tolerance_ns, std::size_t max_waiting);

  /// Adds one frame and appends what became decidable to `out` (not cleared).
  void push(Side side, Frame frame, Output* out);
  /// Everything still waiting, for giving back (e.g. before a reconnection).
  void drain(Output* out);

  std::size_t waiting(Side side) const { return q_[static_cast<int>(side)].size(); }
  std::uint64_t pairs() const { return pairs_; }
  std::uint64_t dropped(Side side) const { return dropped_[static_cast<int>(side)]; }
  std::int64_t tolerance_ns() const { return tolerance_ns_; }

 private:
  void drop_front(int side, Output* out);

  std::int64_t tolerance_ns_;
  std::size_t max_waiting_;
  RingQueue<Frame> q_[2];  ///< capacity max_waiting + 1
  std::uint64_t pairs_ = 0;
  std::uint64_t dropped_[2] = {0, 0};
};

}  // namespace depthcue::capture
