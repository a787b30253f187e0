// depthcue: a side-by-side before/after picture (target depthcue_sdk_cv).
//
// Layout: `before` on the left, a 6 px dark-grey gap, `after` on the right, each
// with a small label ("before", "after") in its top-left corner. Both inputs
// must be 8-bit RGB of the same size.
//
// Thread-safety: reentrant.
#pragma once

#include <cstdint>
#include <string>

#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::io {

constexpr int kCompareGapPx = 6;

/// `out` becomes (2 w + kCompareGapPx) x h, 3 channels. Empty labels draw none.
Status make_compare_image(ImageView<const std::uint8_t> before, ImageView<const std::uint8_t> after,
                          ImageU8* out, const std::string& before_label = "before",
                          const std::string& after_label = "after");

}  // namespace depthcue::io
