#include "depthcue/stereo/sgm_params.h"

#include <sstream>

namespace depthcue::stereo {
namespace {

void check(std::vector<std::string>& e, const char* field, long long v, long long lo, long long hi) {
  if (v < lo || v > hi)
    e.push_back(std::string(field) + " = " + std::to_string(v) + " is out of range [" + std::to_string(lo) +
                ", " + std::to_string(hi) + "]");
}

}  // namespace

const char* to_string(CensusType c) {
  switch (c) {
    case CensusType::k9x7: return "9x7";
    case CensusType::kCenterSymmetric9x7: return "cs9x7";
  }
  return "unknown";
}

std::vector<std::string> validation_errors(const SgmParams& p) {
  std::vector<std::string> e;
  check(e, "min_disparity", p.min_disparity, -1024, 1024);
  check(e, "num_disparities", p.num_disparities, 16, 512);
  if (p.census != CensusType::k9x7 && p.census != CensusType::kCenterSymmetric9x7)
    e.push_back("census = " + std::to_string(static_cast<int>(p.census)) +
                " is not one of 9x7 (0), cs9x7 (1)");
  if (p.paths != 4 && p.paths != 8) e.push_back("paths = " + std::to_string(p.paths) + " is not 4 or 8");
  check(e, "p1", p.p1, 0, 2000);
  check(e, "p2", p.p2, p.p1 >= 0 && p.p1 <= 2000 ? p.p1 : 0, 4000);
  check(e, "adaptive_p2_scale", p.adaptive_p2_scale, 1, 255);
  check(e, "uniqueness_ratio", p.uniqueness_ratio, 0, 99);
  check(e, "lr_max_diff", p.lr_max_diff, 0, 64);
  check(e, "speckle_window", p.speckle_window, 0, 10000);
  check(e, "speckle_range", p.speckle_range, 0, 64);
  const OpencvSgbmParams& o = p.opencv;
  check(e, "opencv.block_size", o.block_size, 1, 11);
  if (o.block_size >= 1 && o.block_size <= 11 && o.block_size % 2 == 0)
    e.push_back("opencv.block_size = " + std::to_string(o.block_size) + " must be odd");
  check(e, "opencv.p1", o.p1, 0, 100000);
  if (o.p2 != 0) check(e, "opencv.p2", o.p2, o.p1 + 1, 100000);
  check(e, "opencv.uniqueness_ratio", o.uniqueness_ratio, 0, 100);
  check(e, "opencv.speckle_window", o.speckle_window, 0, 10000);
  check(e, "opencv.speckle_range", o.speckle_range, 0, 64);
  check(e, "opencv.pre_filter_cap", o.pre_filter_cap, 1, 255);
  return e;
}

Status validate(const SgmParams& p) {
  const auto e = validation_errors(p);
  if (e.empty()) return Status::ok();
  return {StatusCode::kInvalidArgument, e.front()};
}

std::string describe(const SgmParams& p) {
  std::ostringstream s;
  s << "min " << p.min_disparity << ", n " << p.num_disparities << ", census " << to_string(p.census) << ", "
    << p.paths << " paths, P1 " << p.p1 << ", P2 " << p.p2 << (p.adaptive_p2 ? " (adaptive)" : "")
    << ", uniqueness " << p.uniqueness_ratio << " %, subpixel " << (p.subpixel ? "on" : "off") << ", LR "
    << (p.lr_check ? std::to_string(p.lr_max_diff) : std::string("off")) << ", speckle "
    << (p.speckle_window > 0 ? std::to_string(p.speckle_window) + "/" + std::to_string(p.speckle_range)
                             : std::string("off"))
    << ", median "
    << (p.median ? "on" : "off");
  return s.str();
}

}  // namespace depthcue::stereo
