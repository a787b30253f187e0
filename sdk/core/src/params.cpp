#include "depthcue/params.h"

#include <charconv>
#include <cmath>
#include <sstream>

namespace depthcue {
namespace {

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// The shortest text that reads back as `v` (as the float it came from, when it
// is one).
std::string fmt_exact(double v) {
  char buf[64];
  const float f = static_cast<float>(v);
  const auto r = static_cast<double>(f) == v ? std::to_chars(buf, buf + sizeof buf, f)
                                             : std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// A refused value with enough digits to differ from the bounds it is printed
// beside: 1.0000001 is not "1" next to a bound of 1.
std::string fmt_value(double v, double lo, double hi) {
  const std::string six = fmt(v);
  return std::isfinite(v) && (six == fmt(lo) || six == fmt(hi)) ? fmt_exact(v) : six;
}

// Range checks. `open_lo` means the lower bound itself is not allowed.
// Field names are built only on failure, so validating good parameters in the
// per-frame path never allocates. `index` >= 0 appends "[index]".
void check(std::vector<std::string>& errs, const char* field, double v, double lo, double hi,
           bool open_lo = false, int index = -1) {
  const bool ok = std::isfinite(v) && (open_lo ? v > lo : v >= lo) && v <= hi;
  if (!ok) {
    std::string name = field;
    if (index >= 0) name += "[" + std::to_string(index) + "]";
    errs.push_back(name + " = " + fmt_value(v, lo, hi) + " is out of range " + (open_lo ? "(" : "[") + fmt(lo) +
                   ", " + fmt(hi) + "]");
  }
}

// The ROI: each value in range, then the rectangle inside the picture. The
// extent is reported on w (h), naming x (y) and the largest w (h) it allows.
void check_roi(std::vector<std::string>& errs, const FocusRoi& r) {
  const std::size_t n = errs.size();
  check(errs, "focus_roi.x", r.x, 0, 1);
  check(errs, "focus_roi.y", r.y, 0, 1);
  check(errs, "focus_roi.w", r.w, 0, 1, true);
  check(errs, "focus_roi.h", r.h, 0, 1, true);
  if (errs.size() != n) return;
  // A float sum may round a rectangle that ends at the edge just past it.
  constexpr double kSlack = 1e-6;
  if (static_cast<double>(r.x) + r.w > 1 + kSlack)
    errs.push_back("focus_roi.w = " + fmt(r.w) + " is out of range (0, " + fmt(1.0 - r.x) +
                   "]: x + w must not exceed 1 (x = " + fmt(r.x) + ")");
  if (static_cast<double>(r.y) + r.h > 1 + kSlack)
    errs.push_back("focus_roi.h = " + fmt(r.h) + " is out of range (0, " + fmt(1.0 - r.y) +
                   "]: y + h must not exceed 1 (y = " + fmt(r.y) + ")");
}

}  // namespace

std::vector<std::string> validation_errors(const Params& p) {
  std::vector<std::string> e;
  if (p.levels < 1 || p.levels > kMaxLevels)
    e.push_back("levels = " + std::to_string(p.levels) + " is out of range [1, " +
                std::to_string(kMaxLevels) + "]");
  check(e, "sigma_image", p.sigma_image, 0, 1e6, true);
  check(e, "sigma_disparity", p.sigma_disparity, 0, 1e6, true);
  check(e, "epsilon", p.epsilon, 0, 1);
  if (p.refinement != Refinement::kPaper && p.refinement != Refinement::kFillMedian)
    e.push_back("refinement = " + std::to_string(static_cast<int>(p.refinement)) +
                " is not one of paper (0), fill_median (1)");
  if (p.fill_median.radius < 1 || p.fill_median.radius > 8)
    e.push_back("fill_median.radius = " + std::to_string(p.fill_median.radius) + " is out of range [1, 8]");
  check(e, "fill_median.sigma_color", p.fill_median.sigma_color, 0, 255, true);
  check(e, "fill_median.sigma_space", p.fill_median.sigma_space, 0, 100, true);
  if (p.focus_mode != FocusMode::kDistance && p.focus_mode != FocusMode::kDisparity &&
      p.focus_mode != FocusMode::kNearest)
    e.push_back("focus_mode = " + std::to_string(static_cast<int>(p.focus_mode)) +
                " is not one of distance (0), disparity (1), nearest (2)");
  check(e, "focus_distance_m", p.focus_distance_m, 0, 1e4, true);
  check(e, "focus_disparity_px", p.focus_disparity_px, 0, 1e4, true);
  check_roi(e, p.focus_roi);
  check(e, "focus_nearest.percentile", p.focus_nearest.percentile, 50, 100);
  check(e, "focus_nearest.ground_height_m", p.focus_nearest.ground_height_m, 0, 10);
  check(e, "focus_nearest.ground_tolerance_px", p.focus_nearest.ground_tolerance_px, 0, 64);
  check(e, "focus_nearest.hysteresis", p.focus_nearest.hysteresis, 0, 1);
  check(e, "focus_nearest.max_speed_dioptres_per_s", p.focus_nearest.max_speed_dioptres_per_s, 0, 1000, true);
  check(e, "aperture_mm", p.aperture_mm, 0, 1000);
  check(e, "lens_image_distance_mm", p.lens_image_distance_mm, 0, 1000, true);
  check(e, "image_scale_px_per_mm", p.image_scale_px_per_mm, 0, 1e5);
  for (int i = 0; i < kMaxLevels; ++i) check(e, "gamma", p.gamma[i], 0, 16, false, i);
  check(e, "rho", p.rho, -100, 100);
  check(e, "xi", p.xi, 0, 1000, true);
  check(e, "camera.focal_length_px", p.camera.focal_length_px, 0, 1e6, true);
  check(e, "camera.baseline_m", p.camera.baseline_m, 0, 100, true);
  return e;
}

Status validate(const Params& p) {
  const auto e = validation_errors(p);
  if (e.empty()) return Status::ok();
  return {StatusCode::kInvalidArgument, e.front()};
}

DofModel make_dof_model(const Params& p) {
  DofModel m;
  const double f = p.camera.focal_length_px;
  const double b = p.camera.baseline_m;
  const double v0 = p.lens_image_distance_mm;
  const double s = p.image_scale_px_per_mm > 0 ? p.image_scale_px_per_mm : f / v0;
  m.k_px = static_cast<float>(s * p.aperture_mm * v0 * 1e-3);
  m.inv_fb = static_cast<float>(1.0 / (f * b));
  // kNearest is resolved to a disparity by the device before a frame; handed to a
  // pipeline as it is, it focuses at its start focus, focus_distance_m.
  m.inv_z0 = p.focus_mode == FocusMode::kDisparity ? static_cast<float>(p.focus_disparity_px / (f * b))
                                                   : static_cast<float>(1.0 / p.focus_distance_m);
  return m;
}

}  // namespace depthcue
