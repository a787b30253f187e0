#include "depthcue/params.h"

#include <cmath>
#include <sstream>

namespace depthcue {
namespace {

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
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
    errs.push_back(name + " = " + fmt(v) + " is out of range " + (open_lo ? "(" : "[") + fmt(lo) +
                   ", " + fmt(hi) + "]");
  }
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
  if (p.focus_mode != FocusMode::kDistance && p.focus_mode != FocusMode::kDisparity)
    e.push_back("focus_mode = " + std::to_string(static_cast<int>(p.focus_mode)) +
                " is not one of distance (0), disparity (1)");
  check(e, "focus_distance_m", p.focus_distance_m, 0, 1e4, true);
  check(e, "focus_disparity_px", p.focus_disparity_px, 0, 1e4, true);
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
  m.inv_z0 = p.focus_mode == FocusMode::kDistance
                 ? static_cast<float>(1.0 / p.focus_distance_m)
                 : static_cast<float>(p.focus_disparity_px / (f * b));
  return m;
}

}  // namespace depthcue
