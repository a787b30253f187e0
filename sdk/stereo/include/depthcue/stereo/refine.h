// depthcue: refinement of a raw disparity map into a dense one (the depth-cue
// pipeline's D_c and the alternatives measured against it).
//
// Modes (docs/STEREO.md, "Refinement", and docs/STEREO_EVAL.md for the numbers):
//   fill_median    the depth-cue pipeline's default refinement (Refinement::kFillMedian,
//                  depthcue/fill_median.h): background fill, then a colour-weighted
//                  median of the filled values over every hole, integer weights of
//                  the 8-bit image (pipeline.fill_median's window); the default.
//   paper          the depth-cue pipeline's own refinement: the EAAW disparity
//                  decomposition with gap filling and outline refinement
//                  (cpu::decompose, Decomposition::D_c) with Refinement::kPaper, as
//                  ALGORITHM.md specifies.
//   background     the simple background fill of KITTI's devkit: each hole takes
//                  the smaller of its nearest valid left and right neighbours in
//                  the row (the one there is at a row's ends), and rows with no
//                  valid pixel take the nearest filled row.
//   fill_wm        background fill, then a joint weighted median over every hole
//                  pixel: the median of the filled disparities in a
//                  (2 radius + 1)^2 window, each weighted by its colour similarity
//                  to the centre (CIELAB, exp(-dE^2 / (2 sigma_color^2))) and its
//                  distance (exp(-r^2 / (2 sigma_space^2))); valid pixels keep their
//                  value. The background fill puts occlusions on the background;
//                  the colour-weighted median then moves hole pixels onto the
//                  surface their colour belongs to (mismatches in low texture,
//                  thin structures) and removes the fill's streaks.
//   fill_median_all  fill_median, then `all_passes` passes of the same weighted median
//                  (px::fill_median_at, the same tables) over every pixel, valid ones
//                  included: pass k reads the whole map of pass k - 1. It moves
//                  outlines the matcher misplaced onto the colour edges and replaces
//                  sub-pixel noise and isolated mismatches by a value of their
//                  surface. With `min_confidence` > 0 and the matcher's confidence
//                  map, raw pixels below it are holes before the fill. Not the
//                  pipeline's D_c (its GPU twin computes fill_median); measured in
//                  docs/STEREO_EVAL.md, "Render fidelity against the code the target
//                  was set on".
// Every mode returns a map of the input's size with px::kMissing only where
// nothing can be filled (an all-missing frame).
//
// Thread-safety: reentrant; parallel inside (OpenMP).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "depthcue/image.h"
#include "depthcue/params.h"
#include "depthcue/status.h"

namespace depthcue::stereo {

enum class RefineMode : int {
  kPaper = 0,
  kBackground = 1,
  kFillWeightedMedian = 2,
  kFillMedian = 3,
  kFillMedianAll = 4,
};
const char* to_string(RefineMode m);
/// "fill_median", "paper", "background", "fill_wm", "fill_median_all"; anything else is kInvalidArgument naming it.
Status parse_refine_mode(std::string_view text, RefineMode* out);

struct RefineParams {
  RefineMode mode = RefineMode::kFillMedian;
  /// The depth-cue parameters of modes paper (levels, sigma_image, sigma_disparity,
  /// epsilon) and fill_median (fill_median).
  Params pipeline;
  /// fill_wm: window radius, px, [1, 32].
  int wm_radius = 9;
  /// fill_wm: colour scale in CIELAB dE, (0, 100].
  float wm_sigma_color = 8.0f;
  /// fill_wm: distance scale, px, (0, 100].
  float wm_sigma_space = 9.0f;
  /// fill_median_all: passes of the weighted median over every pixel, [1, 8].
  int all_passes = 1;
  /// fill_median_all: raw pixels whose matcher confidence (StereoMatcher::compute's,
  /// [0, 1]) is below this become holes first; [0, 1), 0 = off. Needs the
  /// confidence map when > 0.
  float min_confidence = 0.0f;
};
/// The first bad field as kInvalidArgument (modes paper and fill_median also check `pipeline`).
Status validate(const RefineParams& p);

/// The background fill (mode background) of `raw` (missing: < 0 or non-finite).
void background_fill(ImageView<const float> raw, ImageF* filled);

/// Refines `raw` (the left view's disparity, px) guided by the left image `rgb`
/// (8-bit, 3 channels RGB or 1 channel grey) of the same size into *refined.
/// Errors: kInvalidArgument for bad parameters or sizes.
Status refine_disparity(ImageView<const std::uint8_t> rgb, ImageView<const float> raw, const RefineParams& p,
                        ImageF* refined);
/// The same with the matcher's confidence map (`raw`'s size, one channel; may be
/// empty, which only mode fill_median_all with min_confidence > 0 refuses).
Status refine_disparity(ImageView<const std::uint8_t> rgb, ImageView<const float> raw,
                        ImageView<const float> confidence, const RefineParams& p, ImageF* refined);

}  // namespace depthcue::stereo
