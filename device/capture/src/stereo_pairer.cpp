#include "depthcue/capture/stereo_pairer.h"

#include <string>

#include "depthcue/status.h"

namespace depthcue::capture {

const char* to_string(StereoSide side) { return side == StereoSide::kLeft ? "left" : "right"; }

namespace {

const StereoPairer::Options& checked(const StereoPairer::Options& o) {
  if (o.tolerance_ns < 0)
    throw Error(StatusCode::kInvalidArgument,
                "pairing tolerance_ns = " + std::to_string(o.tolerance_ns) + " must be >= 0");
  if (o.max_pending < 1) throw Error(StatusCode::kInvalidArgument, "pairing max_pending = 0 must be >= 1");
  return o;
}

}  // namespace

StereoPairer::StereoPairer(Options options)
    : options_(checked(options)),
      q_{RingQueue<Entry>(options_.max_pending + 1), RingQueue<Entry>(options_.max_pending + 1)} {}

void StereoPairer::count_unpaired(int side) {
  if (side == 0)
    ++stats_.unpaired_left;
  else
    ++stats_.unpaired_right;
}

void StereoPairer::drop_front(int side, std::vector<Dropped>* dropped) {
  dropped->push_back({static_cast<StereoSide>(side), q_[side].front().id});
  count_unpaired(side);
  q_[side].pop_front();
}

void StereoPairer::push(StereoSide side, std::uint64_t id, std::int64_t timestamp_ns, std::vector<Pair>* pairs,
                        std::vector<Dropped>* dropped) {
  const int si = static_cast<int>(side);
  if (have_last_[si] && timestamp_ns < last_ns_[si]) {
    ++stats_.out_of_order;
    count_unpaired(si);
    dropped->push_back({side, id});
    return;
  }
  have_last_[si] = true;
  last_ns_[si] = timestamp_ns;
  q_[si].push_back({id, timestamp_ns});  // room: at most max_pending wait between pushes
  match(pairs, dropped);
  // Only a side whose partner has not come yet still holds frames here.
  while (q_[si].size() > options_.max_pending) drop_front(si, dropped);
}

void StereoPairer::match(std::vector<Pair>* pairs, std::vector<Dropped>* dropped) {
  while (!q_[0].empty() && !q_[1].empty()) {
    const Entry l = q_[0].front(), r = q_[1].front();
    const std::int64_t d = l.ns - r.ns;
    if (d < -options_.tolerance_ns) {  // left much older: no later right frame comes closer
      drop_front(0, dropped);
    } else if (d > options_.tolerance_ns) {
      drop_front(1, dropped);
    } else {
      pairs->push_back({l.id, r.id, l.ns, r.ns});
      ++stats_.pairs;
      const std::int64_t a = d < 0 ? -d : d;
      stats_.last_abs_skew_ns = a;
      if (a > stats_.max_abs_skew_ns) stats_.max_abs_skew_ns = a;
      q_[0].pop_front();
      q_[1].pop_front();
    }
  }
}

void StereoPairer::clear(std::vector<Dropped>* dropped) {
  for (int s = 0; s < 2; ++s)
    while (!q_[s].empty()) drop_front(s, dropped);
  have_last_[0] = have_last_[1] = false;
}

}  // namespace depthcue::capture
