#include "pixel_convert.h"

#include <cstring>

#if DEPTHCUE_ARAVIS_HAVE_OPENCV
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#endif

namespace depthcue::capture::detail {

int bytes_per_pixel(AravisPixelFormat f) { return f == AravisPixelFormat::kRgb8 ? 3 : 1; }

bool bayer_supported() { return DEPTHCUE_ARAVIS_HAVE_OPENCV != 0; }

Status check_frame(const RawFrame& src) {
  if (src.format == AravisPixelFormat::kCurrent)
    return {StatusCode::kInvalidArgument, "frame has no pixel format"};
  if (src.data == nullptr || src.width <= 0 || src.height <= 0)
    return {StatusCode::kInvalidArgument, "frame of " + std::to_string(src.width) + "x" + std::to_string(src.height) +
                                              " px has no image data"};
  const int bpp = bytes_per_pixel(src.format);
  if (src.stride < static_cast<std::ptrdiff_t>(src.width) * bpp ||
      static_cast<std::size_t>(src.stride) * static_cast<std::size_t>(src.height - 1) +
              static_cast<std::size_t>(src.width) * bpp > src.size)
    return {StatusCode::kInvalidArgument, "frame of " + std::to_string(src.width) + "x" + std::to_string(src.height) +
                                              " px needs more than its " + std::to_string(src.size) + " bytes"};
  return Status::ok();
}

Status convert_to_rgb(const RawFrame& src, int x0, int width, ImageU8* out) {
  if (Status st = check_frame(src); !st) return st;
  if (x0 < 0 || width <= 0 || x0 + width > src.width)
    return {StatusCode::kInvalidArgument, "view [" + std::to_string(x0) + ", " + std::to_string(x0 + width) +
                                              ") is outside the " + std::to_string(src.width) + " px wide frame"};
  out->resize(width, src.height, 3);
  const int h = src.height;
  switch (src.format) {
    case AravisPixelFormat::kMono8:
      for (int y = 0; y < h; ++y) {
        const std::uint8_t* s = src.data + y * src.stride + x0;
        std::uint8_t* d = out->row(y);
        for (int x = 0; x < width; ++x) {
          d[3 * x] = s[x];
          d[3 * x + 1] = s[x];
          d[3 * x + 2] = s[x];
        }
      }
      return Status::ok();
    case AravisPixelFormat::kRgb8:
      for (int y = 0; y < h; ++y)
        std::memcpy(out->row(y), src.data + y * src.stride + 3 * static_cast<std::ptrdiff_t>(x0),
                    3 * static_cast<std::size_t>(width));
      return Status::ok();
    default:
      break;
  }
  // Bayer.
  if (x0 % 2 != 0) return {StatusCode::kInvalidArgument, "a Bayer view must start at an even column"};
#if DEPTHCUE_ARAVIS_HAVE_OPENCV
  // OpenCV names a mosaic by the second row's second and third pixels, so the
  // GenICam (first-row) names map shifted: RG -> BG, GR -> GB, GB -> GR, BG -> RG.
  int code = 0;
  switch (src.format) {
    case AravisPixelFormat::kBayerRg8: code = cv::COLOR_BayerBG2RGB; break;
    case AravisPixelFormat::kBayerGr8: code = cv::COLOR_BayerGB2RGB; break;
    case AravisPixelFormat::kBayerGb8: code = cv::COLOR_BayerGR2RGB; break;
    case AravisPixelFormat::kBayerBg8: code = cv::COLOR_BayerRG2RGB; break;
    default: return {StatusCode::kInternal, "unhandled pixel format"};
  }
  try {
    const cv::Mat in(h, width, CV_8UC1, const_cast<std::uint8_t*>(src.data) + x0, static_cast<std::size_t>(src.stride));
    cv::Mat dst(h, width, CV_8UC3, out->data(), static_cast<std::size_t>(out->stride()));
    cv::cvtColor(in, dst, code);
    if (dst.data != out->data()) return {StatusCode::kInternal, "OpenCV reallocated the demosaic output"};
  } catch (const cv::Exception& ex) {
    return {StatusCode::kInternal, std::string("OpenCV demosaicing failed: ") + ex.what()};
  }
  return Status::ok();
#else
  return {StatusCode::kUnavailable, std::string("aravis.pixel_format = ") + to_string(src.format) +
                                        ": this build has no OpenCV to demosaic Bayer frames"};
#endif
}

}  // namespace depthcue::capture::detail
