// depthcue: disparity maps in 8- and 16-bit grey PNG files (target depthcue_sdk_cv).
//
// KITTI: 16-bit, d = value / 256, 0 = missing. Middlebury 2003: 8-bit, d = value / 4,
// 0 = missing (2001: / 8 or / 16; 2005: / 3; 2006: / 2). Palette PNGs (some
// Middlebury ground truths) are expanded through their palette. Saving writes
// DisparityCoding::bits per sample (16 by default).
//
// Thread-safety: immutable; reentrant.
#pragma once

#include <memory>

#include "depthcue/io/disparity_file.h"

namespace depthcue::io {

std::shared_ptr<const DisparityFormat> png_disparity_format();

/// The core formats (PFM, PGM) plus PNG.
DisparityFiles cv_disparity_files();

}  // namespace depthcue::io
