// depthcue-soak: what a client that keeps up checks of the frames it receives.
//
// The device numbers processed frames contiguously (FrameMeta::output_sequence,
// the same on every stream: docs/PROTOCOL.md "Streams"), so a subscriber that
// reads every frame sees n, n + 1, n + 2, ... and any gap is a lost frame. While
// the camera is lost the device repeats the last good frame once, marked stale,
// with its original numbers: a stale frame must carry the number just seen, and
// is not counted as a frame.
//
// Thread-safety: thread-bound (one per subscription).
#pragma once

#include <cstdint>

namespace depthcue::soak {

class SequenceCheck {
 public:
  void add(std::uint64_t output_sequence, bool stale) {
    if (stale) {
      ++stale_;
      if (!any_ || output_sequence != last_) ++stale_out_of_place_;
      return;
    }
    ++frames_;
    if (any_) {
      if (output_sequence == last_ + 1) {
        // in order
      } else if (output_sequence > last_ + 1) {
        ++gaps_;
        lost_ += output_sequence - last_ - 1;
      } else {
        ++out_of_order_;  // repeated or going back
      }
    } else {
      first_ = output_sequence;
    }
    any_ = true;
    last_ = output_sequence;
  }

  std::uint64_t frames() const { return frames_; }        ///< live frames received
  std::uint64_t stale() const { return stale_; }          ///< stale repeats received
  std::uint64_t gaps() const { return gaps_; }            ///< places where numbers were skipped
  std::uint64_t lost() const { return lost_; }            ///< numbers skipped in all
  std::uint64_t out_of_order() const { return out_of_order_; }  ///< a number not above the last
  std::uint64_t stale_out_of_place() const { return stale_out_of_place_; }  ///< stale but not the last number
  std::uint64_t first() const { return first_; }
  std::uint64_t last() const { return last_; }
  /// Nothing lost, repeated or out of place.
  bool clean() const { return gaps_ == 0 && out_of_order_ == 0 && stale_out_of_place_ == 0; }

 private:
  bool any_ = false;
  std::uint64_t first_ = 0, last_ = 0;
  std::uint64_t frames_ = 0, stale_ = 0, gaps_ = 0, lost_ = 0, out_of_order_ = 0, stale_out_of_place_ = 0;
};

}  // namespace depthcue::soak
