#include "depthcue/capture/aravis/stereo_pairer.h"

#include <algorithm>

namespace depthcue::capture {

StereoPairer::StereoPairer(std::int64_t tolerance_ns, std::size_t max_waiting)
    : tolerance_ns_(std::max<std::int64_t>(0, tolerance_ns)),
      max_waiting_(std::max<std::size_t>(1, max_waiting)),
      q_{RingQueue<Frame>(max_waiting_ + 1), RingQueue<Frame>(max_waiting_ + 1)} {}

void StereoPairer::drop_front(int side, Output* out) {
  out->dropped[side].push_back(q_[side].front());
  q_[side].pop_front();
  ++dropped_[side];
}

void StereoPairer::push(Side side, Frame frame, Output* out) {
  q_[static_cast<int>(side)].push_back(frame);
  while (!q_[0].empty() && !q_[1].empty()) {
    const Frame& l = q_[0].front();
    const Frame& r = q_[1].front();
    const std::int64_t d = l.time_ns - r.time_ns;
    if (d <= tolerance_ns_ && -d <= tolerance_ns_) {
      out->pairs.push_back({l, r});
      q_[0].pop_front();
      q_[1].pop_front();
      ++pairs_;
    } else {
      // The older one is too old for every frame of the other side still to come.
      drop_front(d < 0 ? 0 : 1, out);
    }
  }
  for (int s = 0; s < 2; ++s)
    while (q_[s].size() > max_waiting_) drop_front(s, out);
}

void StereoPairer::drain(Output* out) {
  for (int s = 0; s < 2; ++s) {
    while (!q_[s].empty()) {
      out->dropped[s].push_back(q_[s].front());
      q_[s].pop_front();
    }
  }
}

}  // namespace depthcue::capture
