#include "depthcue/stereo/stereo_image.h"

#include <string>

#include "depthcue/stereo/sgm_formulas.h"

namespace depthcue::stereo {

const char* to_string(PixelType t) {
  switch (t) {
    case PixelType::kGrey8: return "grey8";
    case PixelType::kGrey16: return "grey16";
    case PixelType::kRgb8: return "rgb8";
  }
  return "unknown";
}

StereoImage StereoImage::from(ImageView<const std::uint8_t> v) {
  if (v.channels != 1 && v.channels != 3) return {};
  return {v.data, v.channels == 1 ? PixelType::kGrey8 : PixelType::kRgb8, v.width, v.height,
          v.stride * static_cast<std::ptrdiff_t>(sizeof(std::uint8_t))};
}

StereoImage StereoImage::from(ImageView<const std::uint16_t> v) {
  if (v.channels != 1) return {};
  return {v.data, PixelType::kGrey16, v.width, v.height, v.stride * static_cast<std::ptrdiff_t>(sizeof(std::uint16_t))};
}

Status check_stereo_pair(const StereoImage& l, const StereoImage& r, const char* what) {
  const std::string w = what;
  if (l.empty() || r.empty())
    return {StatusCode::kInvalidArgument, w + ": the left and right images must be non-empty grey8, grey16 or rgb8"};
  if (l.width != r.width || l.height != r.height)
    return {StatusCode::kInvalidArgument, w + ": the views differ in size (left " + std::to_string(l.width) + "x" +
                                              std::to_string(l.height) + ", right " + std::to_string(r.width) +
                                              "x" + std::to_string(r.height) + ")"};
  if (l.type != r.type)
    return {StatusCode::kInvalidArgument,
            w + ": the views differ in pixel type (" + to_string(l.type) + ", " + to_string(r.type) + ")"};
  for (const StereoImage* v : {&l, &r}) {
    if (v->stride_bytes < static_cast<std::ptrdiff_t>(v->width) * bytes_per_pixel(v->type))
      return {StatusCode::kInvalidArgument, w + ": stride_bytes = " + std::to_string(v->stride_bytes) +
                                                " is smaller than a row (" +
                                                std::to_string(v->width * bytes_per_pixel(v->type)) + " bytes)"};
    if (v->type == PixelType::kGrey16 &&
        (reinterpret_cast<std::uintptr_t>(v->data) % 2 != 0 || v->stride_bytes % 2 != 0))
      return {StatusCode::kInvalidArgument, w + ": 16-bit rows must start at even addresses"};
  }
  if (l.width > 32768 || l.height > 32768)
    return {StatusCode::kInvalidArgument, w + ": image size " + std::to_string(l.width) + "x" +
                                              std::to_string(l.height) + " is out of range (at most 32768 a side)"};
  return Status::ok();
}

void to_grey(const StereoImage& in, Image<std::uint16_t>* grey) {
  grey->resize(in.width, in.height, 1);
  for (int y = 0; y < in.height; ++y) {
    const std::uint8_t* s = in.row(y);
    std::uint16_t* d = grey->row(y);
    switch (in.type) {
      case PixelType::kGrey8:
        for (int x = 0; x < in.width; ++x) d[x] = s[x];
        break;
      case PixelType::kGrey16: {
        const auto* s16 = reinterpret_cast<const std::uint16_t*>(s);
        for (int x = 0; x < in.width; ++x) d[x] = s16[x];
        break;
      }
      case PixelType::kRgb8:
        for (int x = 0; x < in.width; ++x)
          d[x] = static_cast<std::uint16_t>(sgm::luma8(s[3 * x], s[3 * x + 1], s[3 * x + 2]));
        break;
    }
  }
}

}  // namespace depthcue::stereo
