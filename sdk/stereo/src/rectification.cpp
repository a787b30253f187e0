// OpenCV-free parts of rectification: the reference bilinear remap.
#include "depthcue/stereo/rectification.h"

#include "depthcue/stereo/sgm_formulas.h"

namespace depthcue::stereo {

CameraModel RectificationMaps::camera_model() const {
  CameraModel m;
  m.focal_length_px = static_cast<float>(focal_length_px);
  m.baseline_m = static_cast<float>(baseline_m);
  m.calibrated = true;
  return m;
}

void StereoBuffer::resize(PixelType t, int width, int height) {
  type = t;
  if (t == PixelType::kGrey16) {
    u16.resize(width, height, 1);
  } else {
    u8.resize(width, height, t == PixelType::kRgb8 ? 3 : 1);
  }
}

StereoImage StereoBuffer::view() const {
  if (type == PixelType::kGrey16) return StereoImage::from(u16.view());
  return StereoImage::from(u8.view());
}

Status remap_reference(const StereoImage& in, const ImageF& map_x, const ImageF& map_y, StereoBuffer* out) {
  if (in.empty()) return {StatusCode::kInvalidArgument, "remap: the source image is empty"};
  if (map_x.width() != map_y.width() || map_x.height() != map_y.height() || map_x.empty())
    return {StatusCode::kInvalidArgument, "remap: map_x and map_y must be non-empty and of one size"};
  const int w = map_x.width(), h = map_x.height();
  out->resize(in.type, w, h);
  const int ch = in.type == PixelType::kRgb8 ? 3 : 1;
  const std::uint32_t maxv = in.type == PixelType::kGrey16 ? 65535u : 255u;
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const float sx = map_x.at(x, y), sy = map_y.at(x, y);
      for (int c = 0; c < ch; ++c) {
        auto at = [&](int xx, int yy) -> std::uint32_t {
          const std::uint8_t* r = in.row(yy);
          if (in.type == PixelType::kGrey16) return reinterpret_cast<const std::uint16_t*>(r)[xx];
          return r[xx * ch + c];
        };
        const std::uint32_t v = sgm::bilinear_sample(at, in.width, in.height, sx, sy, maxv);
        if (in.type == PixelType::kGrey16)
          out->u16.at(x, y) = static_cast<std::uint16_t>(v);
        else
          out->u8.at(x, y, c) = static_cast<std::uint8_t>(v);
      }
    }
  }
  return Status::ok();
}

}  // namespace depthcue::stereo
