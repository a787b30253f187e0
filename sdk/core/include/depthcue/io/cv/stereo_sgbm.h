// depthcue: disparity of a rectified stereo pair by OpenCV's StereoSGBM (target
// depthcue_sdk_cv). The stand-in until the project's own SGM exists.
//
// Settings follow OpenCV's documentation of StereoSGBM::create: block size in
// 3..11 (default 5), P1 = 8 * channels * block^2, P2 = 32 * channels * block^2,
// uniqueness ratio 10 (docs: 5..15), speckle window 100 (docs: 50..200) with a
// speckle range of 2 px (docs: 1 or 2), disp12MaxDiff 1 (left-right check),
// preFilterCap 63, full-colour matching (3 channels), mode MODE_SGBM.
// StereoSGBM alone leaves the first num_disparities columns unmatched; both
// views are therefore padded on the left by num_disparities replicated columns,
// and a result whose match x - d would fall left of the right view is dropped.
// Output: float px for the left view; every pixel SGBM rejects (uniqueness,
// left-right check, speckle filter, matches outside the right view) is -1
// (px::kMissing).
//
// Thread-safety: reentrant (OpenCV parallelises internally).
#pragma once

#include <cstdint>

#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::io {

struct SgbmOptions {
  /// Disparity search range in px, a positive multiple of 16, at most 1024;
  /// 0 = automatic: width / 8 rounded up to a multiple of 16 (at least 16).
  int num_disparities = 0;
  /// Matching block size, odd, 1..11 (OpenCV: 3..11 is normal; 5 by default).
  int block_size = 5;
};

/// The range `automatic` picks for an image of `width` px.
int sgbm_auto_num_disparities(int width);

/// Errors: kInvalidArgument for bad options (naming the field) or images that
/// differ in size or are not 8-bit RGB; kInternal for an OpenCV failure.
Status compute_sgbm_disparity(ImageView<const std::uint8_t> left_rgb, ImageView<const std::uint8_t> right_rgb,
                              const SgbmOptions& options, ImageF* disparity_px);

}  // namespace depthcue::io
