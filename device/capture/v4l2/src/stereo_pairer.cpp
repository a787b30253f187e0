#include "depthcue/capture/v4l2/stereo_pairer.h"

#include <cstdlib>
#include <string>

#include "depthcue/status.h"

namespace depthcue::capture::v4l2 {

StereoPairer::StereoPairer(Options options) : options_(options) {
  if (options.tolerance_ns < 0)
    throw Error(StatusCode::kInvalidArgument,
                "pairing tolerance_ns = " + std::to_string(options.tolerance_ns) + " must be >= 0");
  if (options.max_pending < 1)
    throw Error(StatusCode::kInvalidArgument, "pairing max_pending = 0 must be >= 1");
}

void StereoPairer::count_unpaired(StereoSide s) {
  if (s == StereoSide::kLeft)
    ++stats_.unpaired_left;
  else
    ++stats_.unpaired_right;
}

void StereoPairer::push(StereoSide side, std::uint64_t id, std::int64_t timestamp_ns, std::vector<Pair>* pairs,
                        std::vector<Dropped>* dropped) {
  const int si = static_cast<int>(side);
  if (have_last_[si] && timestamp_ns < last_ns_[si]) {
    ++stats_.out_of_order;
    count_unpaired(side);
    dropped->push_back({side, id});
    return;
  }
  have_last_[si] = true;
  last_ns_[si] = timestamp_ns;
  auto& q = queue(side);
  q.push_back({id, timestamp_ns});
  match(pairs, dropped);
  // Only a side whose partner has not come yet still holds frames here.
  while (q.size() > options_.max_pending) {
    dropped->push_back({side, q.front().id});
    count_unpaired(side);
    q.pop_front();
  }
}

void StereoPairer::match(std::vector<Pair>* pairs, std::vector<Dropped>* dropped) {
  while (!left_.empty() && !right_.empty()) {
    const Entry l = left_.front(), r = right_.front();
    const std::int64_t d = l.ns - r.ns;
    if (d < -options_.tolerance_ns) {  // left much older: no later right frame comes closer
      dropped->push_back({StereoSide::kLeft, l.id});
      count_unpaired(StereoSide::kLeft);
      left_.pop_front();
    } else if (d > options_.tolerance_ns) {
      dropped->push_back({StereoSide::kRight, r.id});
      count_unpaired(StereoSide::kRight);
      right_.pop_front();
    } else {
      pairs->push_back({l.id, r.id, l.ns, r.ns});
      ++stats_.pairs;
      const std::int64_t a = std::llabs(d);
      if (a > stats_.max_abs_skew_ns) stats_.max_abs_skew_ns = a;
      left_.pop_front();
      right_.pop_front();
    }
  }
}

void StereoPairer::clear(std::vector<Dropped>* dropped) {
  for (StereoSide s : {StereoSide::kLeft, StereoSide::kRight}) {
    auto& q = queue(s);
    for (const Entry& e : q) {
      dropped->push_back({s, e.id});
      count_unpaired(s);
    }
    q.clear();
  }
  have_last_[0] = have_last_[1] = false;
}

}  // namespace depthcue::capture::v4l2
