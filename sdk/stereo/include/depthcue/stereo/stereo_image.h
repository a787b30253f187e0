// depthcue: a borrowed view of one rectified stereo image, 8- or 16-bit grey or
// 8-bit RGB, for the stereo backends.
//
// The backends match grey values: RGB is reduced by luma8() (sgm_formulas.h),
// the same integer formula on the CPU and the GPU; `opencv` matches the colour
// channels themselves (StereoSGBM's own mode). 16-bit samples are used as they
// are (any bit depth up to 16).
//
// Thread-safety: plain value type; the pixels are borrowed.
#pragma once

#include <cstddef>
#include <cstdint>

#include "depthcue/image.h"

namespace depthcue::stereo {

enum class PixelType : int {
  kGrey8 = 0,
  kGrey16 = 1,
  kRgb8 = 2,  ///< interleaved R, G, B
};
const char* to_string(PixelType t);
/// Bytes of one pixel: 1, 2 or 3.
constexpr int bytes_per_pixel(PixelType t) { return t == PixelType::kGrey8 ? 1 : (t == PixelType::kGrey16 ? 2 : 3); }

struct StereoImage {
  const void* data = nullptr;
  PixelType type = PixelType::kGrey8;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride_bytes = 0;  ///< from one row to the next, >= width * bytes_per_pixel

  StereoImage() = default;
  StereoImage(const void* d, PixelType t, int w, int h, std::ptrdiff_t stride)
      : data(d), type(t), width(w), height(h), stride_bytes(stride) {}
  /// 1 channel: grey 8; 3 channels: RGB. Any other channel count gives an empty
  /// view (rejected by the backends with a message).
  static StereoImage from(ImageView<const std::uint8_t> v);
  /// 1 channel: grey 16; any other channel count gives an empty view.
  static StereoImage from(ImageView<const std::uint16_t> v);

  bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
  const std::uint8_t* row(int y) const {
    return static_cast<const std::uint8_t*>(data) + static_cast<std::ptrdiff_t>(y) * stride_bytes;
  }
};

/// Checks a pair for a backend: both non-empty, the same size and pixel type, a
/// stride that holds a row. `what` names the caller in the message.
Status check_stereo_pair(const StereoImage& left, const StereoImage& right, const char* what);

/// The grey samples of an image (RGB through luma8()), one 16-bit plane.
void to_grey(const StereoImage& in, Image<std::uint16_t>* grey);

}  // namespace depthcue::stereo
