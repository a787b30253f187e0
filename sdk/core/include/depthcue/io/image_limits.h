// depthcue: the largest image the file readers accept.
//
// A header that announces an absurd size (a corrupt or hostile file) is rejected
// before any memory is reserved for it, with a message naming the file.
//
// Thread-safety: constants and a pure function.
#pragma once

#include <cstdint>
#include <string>

#include "depthcue/status.h"

namespace depthcue::io {

/// Width or height above this is rejected (the largest sensors are well below).
constexpr std::int64_t kMaxImageSide = 1 << 16;
/// Width * height above this (256 Mpixel) is rejected.
constexpr std::int64_t kMaxImagePixels = std::int64_t{1} << 28;

/// kBadFormat "<path>: <what> size WxH is out of range ..." unless 1 <= w, h <=
/// kMaxImageSide and w * h <= kMaxImagePixels.
Status check_image_size(const std::string& path, const char* what, std::int64_t width,
                        std::int64_t height);

}  // namespace depthcue::io
