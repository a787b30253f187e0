// StereoSGBM disparity. See depthcue/io/cv/stereo_sgbm.h.
#include "depthcue/io/cv/stereo_sgbm.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "depthcue/pixel_formulas.h"
#include "mat_view.h"

namespace depthcue::io {

int sgbm_auto_num_disparities(int width) {
  const int n = (width / 8 + 15) / 16 * 16;
  return n < 16 ? 16 : (n > 1024 ? 1024 : n);
}

Status compute_sgbm_disparity(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right,
                              const SgbmOptions& o, ImageF* disparity_px) {
  if (left.empty() || right.empty() || left.channels != 3 || right.channels != 3)
    return {StatusCode::kInvalidArgument, "SGBM: both views must be non-empty 8-bit RGB"};
  if (!right.same_size(left.width, left.height))
    return {StatusCode::kInvalidArgument,
            "SGBM: the views differ in size (left " + std::to_string(left.width) + "x" +
                std::to_string(left.height) + ", right " + std::to_string(right.width) + "x" +
                std::to_string(right.height) + ")"};
  const int nd = o.num_disparities == 0 ? sgbm_auto_num_disparities(left.width) : o.num_disparities;
  if (nd <= 0 || nd % 16 != 0 || nd > 1024)
    return {StatusCode::kInvalidArgument, "SGBM: num_disparities = " + std::to_string(o.num_disparities) +
                                              " must be a positive multiple of 16, at most 1024 (or 0: automatic)"};
  if (o.block_size < 1 || o.block_size > 11 || o.block_size % 2 == 0)
    return {StatusCode::kInvalidArgument,
            "SGBM: block_size = " + std::to_string(o.block_size) + " must be odd, in [1, 11]"};
  const int cn = 3, bs = o.block_size;
  cv::Mat disp16;
  try {
    cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(
        /*minDisparity=*/0, nd, bs, /*P1=*/8 * cn * bs * bs, /*P2=*/32 * cn * bs * bs,
        /*disp12MaxDiff=*/1, /*preFilterCap=*/63, /*uniquenessRatio=*/10,
        /*speckleWindowSize=*/100, /*speckleRange=*/2, cv::StereoSGBM::MODE_SGBM);
    // StereoSGBM leaves the first num_disparities columns unmatched. Padding both
    // views on the left by that many (replicated) columns lets those pixels be
    // matched too; a result whose match x - d falls left of the right view is
    // dropped below.
    cv::Mat l, r;
    cv::copyMakeBorder(detail::as_mat(left), l, 0, 0, nd, 0, cv::BORDER_REPLICATE);
    cv::copyMakeBorder(detail::as_mat(right), r, 0, 0, nd, 0, cv::BORDER_REPLICATE);
    cv::Mat padded;
    sgbm->compute(l, r, padded);
    disp16 = padded(cv::Rect(nd, 0, left.width, left.height));
  } catch (const cv::Exception& e) {
    return {StatusCode::kInternal, std::string("SGBM: OpenCV failed: ") + e.what()};
  }
  if (disp16.type() != CV_16SC1 || disp16.cols != left.width || disp16.rows != left.height)
    return {StatusCode::kInternal, "SGBM: unexpected output from OpenCV"};
  disparity_px->resize(left.width, left.height, 1);
  // Fixed point, 4 fractional bits; anything below minDisparity (0) is a reject.
  for (int y = 0; y < left.height; ++y) {
    const std::int16_t* s = disp16.ptr<std::int16_t>(y);
    float* d = disparity_px->row(y);
    for (int x = 0; x < left.width; ++x) {
      const float v = static_cast<float>(s[x]) * (1.0f / cv::StereoMatcher::DISP_SCALE);
      d[x] = (s[x] < 0 || v > static_cast<float>(x)) ? px::kMissing : v;
    }
  }
  return Status::ok();
}

}  // namespace depthcue::io
