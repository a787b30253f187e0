// Colour-mapped disparity pictures. See depthcue/io/cv/disparity_preview.h.
#include "depthcue/io/cv/disparity_preview.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "depthcue/pixel_formulas.h"
#include "mat_view.h"

namespace depthcue::io {

Status make_disparity_preview(ImageView<const float> d, ImageU8* rgb, DisparityPreviewRange* used,
                              const DisparityPreviewRange* fixed) {
  if (d.empty() || d.channels != 1)
    return {StatusCode::kInvalidArgument, "disparity preview: expected a non-empty 1-channel map"};
  DisparityPreviewRange r;
  r.min_px = px::kFloatMax;
  r.max_px = -px::kFloatMax;
  for (int y = 0; y < d.height; ++y)
    for (int x = 0; x < d.width; ++x) {
      const float v = d.row(y)[x];
      if (!px::is_valid_disparity(v)) continue;
      ++r.valid;
      r.min_px = std::min(r.min_px, v);
      r.max_px = std::max(r.max_px, v);
    }
  if (fixed) {
    if (!(fixed->max_px >= fixed->min_px) || !std::isfinite(fixed->min_px) || !std::isfinite(fixed->max_px))
      return {StatusCode::kInvalidArgument, "disparity preview: the fixed range is not a finite [min, max]"};
    r.min_px = fixed->min_px;
    r.max_px = fixed->max_px;
  } else if (r.valid == 0) {
    r.min_px = r.max_px = 0;
  }
  const float span = r.max_px - r.min_px;
  ImageU8 index(d.width, d.height, 1);
  for (int y = 0; y < d.height; ++y)
    for (int x = 0; x < d.width; ++x) {
      const float v = d.row(y)[x];
      float t = span > 0 ? (v - r.min_px) / span : 0.5f;
      t = std::min(1.0f, std::max(0.0f, t));
      index.at(x, y) = static_cast<std::uint8_t>(std::lround(t * 255.0f));
    }
  cv::Mat bgr;
  cv::applyColorMap(detail::as_mat(index.cview()), bgr, cv::COLORMAP_TURBO);
  rgb->resize(d.width, d.height, 3);
  cv::Mat out = detail::as_mat(rgb->view());
  cv::cvtColor(bgr, out, cv::COLOR_BGR2RGB);
  for (int y = 0; y < d.height; ++y)
    for (int x = 0; x < d.width; ++x)
      if (!px::is_valid_disparity(d.row(y)[x]))
        for (int c = 0; c < 3; ++c) rgb->at(x, y, c) = 0;
  if (used) *used = r;
  return Status::ok();
}

}  // namespace depthcue::io
