// depthcue: a colour-mapped picture of a disparity map, for people to look at
// (target depthcue_sdk_cv).
//
// The valid disparities are mapped linearly from [min, max] to OpenCV's "turbo"
// colour map: far (small disparity) is dark blue, near (large disparity) dark
// red. Missing pixels (< 0 or non-finite) are black. The preview is not a data
// file: read disparities from the PFM, never from this picture.
//
// Thread-safety: reentrant.
#pragma once

#include <cstdint>

#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::io {

struct DisparityPreviewRange {
  float min_px = 0;   ///< disparity drawn at the blue end
  float max_px = 0;   ///< disparity drawn at the red end
  long long valid = 0;
};

/// `disparity_px`: 1 channel; `rgb` is resized to its size, 3 channels. Pass
/// `fixed` to use a given range (e.g. the same for an input and its refinement).
Status make_disparity_preview(ImageView<const float> disparity_px, ImageU8* rgb,
                              DisparityPreviewRange* used = nullptr,
                              const DisparityPreviewRange* fixed = nullptr);

}  // namespace depthcue::io
