// depthcue: camera pixels to 8-bit RGB (private to the Aravis backend).
//
// Mono8 is replicated to R = G = B, RGB8 copied, the Bayer mosaics demosaiced
// with OpenCV (bilinear, cv::cvtColor) in builds that have it. A side-by-side
// frame is converted one view at a time (columns [x0, x0 + width)), so a Bayer
// view is demosaiced as an image of its own and nothing bleeds across the seam.
//
// Thread-safety: reentrant.
#pragma once

#include <cstddef>
#include <cstdint>

#include "depthcue/capture/aravis/config.h"
#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::capture::detail {

/// One frame as the camera sent it.
struct RawFrame {
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;          ///< bytes at data
  int width = 0;                 ///< px
  int height = 0;
  std::ptrdiff_t stride = 0;     ///< bytes from one row to the next
  AravisPixelFormat format = AravisPixelFormat::kMono8;
};

/// Bytes per pixel of a format (1 or 3).
int bytes_per_pixel(AravisPixelFormat f);
/// Whether this build can demosaic Bayer frames (it has OpenCV).
bool bayer_supported();

/// Whether `src` can be converted at all: a known format, data, and as many bytes
/// as its size and stride need. kInvalidArgument naming what is wrong otherwise.
Status check_frame(const RawFrame& src);

/// Converts columns [x0, x0 + width) of `src` into `out`: 8-bit RGB, 3 channels,
/// `width` x src.height (resized only when the size changes). A Bayer x0 must be
/// even (the mosaic's phase). Errors: kInvalidArgument for a window outside the
/// frame or a frame larger than its data; kUnavailable for Bayer without OpenCV.
Status convert_to_rgb(const RawFrame& src, int x0, int width, ImageU8* out);

}  // namespace depthcue::capture::detail
