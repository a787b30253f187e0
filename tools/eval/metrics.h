// depthcue-eval: error measures of a disparity map against ground truth.
//
//   bad-t (mask)  the fraction of mask pixels whose estimate is missing or off by
//                 more than t px (Middlebury's bad-pixel rate, t = 1 and 2);
//   D1 (mask)     KITTI's outlier rate: missing, or off by more than 3 px and more
//                 than 5 % of the true disparity;
//   density       the fraction of all pixels with an estimate (>= 0, finite).
// A missing estimate always counts as an error.
//
// Thread-safety: pure functions.
#pragma once

#include <cstdint>

#include "depthcue/image.h"

namespace depthcue::eval {

/// -1 when the mask is empty or selects no pixel.
double bad_rate(const ImageF& est, const ImageF& gt, const Image<std::uint8_t>& mask, float threshold);
double d1_rate(const ImageF& est, const ImageF& gt, const Image<std::uint8_t>& mask);
double density(const ImageF& est);

}  // namespace depthcue::eval
