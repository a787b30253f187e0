// Side-by-side before/after pictures. See depthcue/io/cv/compare_image.h.
#include "depthcue/io/cv/compare_image.h"

#include <algorithm>
#include <cstring>

#include <opencv2/imgproc.hpp>

#include "mat_view.h"

namespace depthcue::io {
namespace {

void label(cv::Mat& img, const std::string& text) {
  if (text.empty()) return;
  const double scale = std::max(0.5, img.rows / 450.0);  // readable when the picture is shown at half size
  const int thick = std::max(1, static_cast<int>(scale * 1.5 + 0.5));
  int base = 0;
  const cv::Size sz = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thick, &base);
  const cv::Point org(static_cast<int>(8 * scale), static_cast<int>(8 * scale) + sz.height);
  cv::putText(img, text, org, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), thick + 2, cv::LINE_AA);
  cv::putText(img, text, org, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255, 255, 255), thick, cv::LINE_AA);
}

}  // namespace

Status make_compare_image(ImageView<const std::uint8_t> before, ImageView<const std::uint8_t> after,
                          ImageU8* out, const std::string& before_label, const std::string& after_label) {
  if (before.empty() || after.empty() || before.channels != 3 || after.channels != 3)
    return {StatusCode::kInvalidArgument, "compare image: both images must be non-empty 8-bit RGB"};
  if (!after.same_size(before.width, before.height))
    return {StatusCode::kInvalidArgument,
            "compare image: sizes differ (" + std::to_string(before.width) + "x" + std::to_string(before.height) +
                " and " + std::to_string(after.width) + "x" + std::to_string(after.height) + ")"};
  const int w = before.width, h = before.height;
  out->resize(2 * w + kCompareGapPx, h, 3);
  out->fill(48);
  cv::Mat all = detail::as_mat(out->view());
  cv::Mat left = all(cv::Rect(0, 0, w, h)), right = all(cv::Rect(w + kCompareGapPx, 0, w, h));
  detail::as_mat(before).copyTo(left);
  detail::as_mat(after).copyTo(right);
  label(left, before_label);
  label(right, after_label);
  return Status::ok();
}

}  // namespace depthcue::io
