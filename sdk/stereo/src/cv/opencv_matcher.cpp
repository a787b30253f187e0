// The `opencv` stereo backend: OpenCV's StereoSGBM with its documented settings.
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <algorithm>

#include "depthcue/pixel_formulas.h"
#include "depthcue/stereo/stereo_matcher.h"

namespace depthcue::stereo {
namespace {

class OpencvMatcher final : public StereoMatcher {
 public:
  explicit OpencvMatcher(const SgmParams& p) : params_(p) {}
  const char* name() const override { return "opencv"; }
  const SgmParams& params() const override { return params_; }
  Status prepare(int, int) override { return Status::ok(); }


 protected:
  Status match(const StereoImage& left, const StereoImage& right, ImageView<float> disparity,
               ImageView<float> confidence, double*) override {
    const int type = left.type == PixelType::kGrey16 ? CV_16UC1 : (left.type == PixelType::kRgb8 ? CV_8UC3 : CV_8UC1);
    cv::Mat l(left.height, left.width, type, const_cast<void*>(left.data), static_cast<std::size_t>(left.stride_bytes));
    cv::Mat r(right.height, right.width, type, const_cast<void*>(right.data),
              static_cast<std::size_t>(right.stride_bytes));
    cv::Mat l8, r8;
    if (left.type == PixelType::kGrey16) {
      // StereoSGBM takes 8-bit images only: the top 8 bits.
      l.convertTo(l8, CV_8U, 1.0 / 256.0);
      r.convertTo(r8, CV_8U, 1.0 / 256.0);
    } else {
      l8 = l;
      r8 = r;
    }
    const OpencvSgbmParams& o = params_.opencv;
    const int cn = l8.channels();
    const int bs = o.block_size;
    const int p1 = o.p1 > 0 ? o.p1 : 8 * cn * bs * bs;
    const int p2 = o.p2 > 0 ? o.p2 : 32 * cn * bs * bs;
    const int nd = (params_.num_disparities + 15) / 16 * 16;
    const int mode = o.three_way ? cv::StereoSGBM::MODE_SGBM_3WAY
                                 : (params_.paths == 8 ? cv::StereoSGBM::MODE_HH : cv::StereoSGBM::MODE_HH4);
    cv::Mat d16;
    try {
      if (!sgbm_) {
        sgbm_ = cv::StereoSGBM::create(params_.min_disparity, nd, bs, p1, p2,
                                       params_.lr_check ? params_.lr_max_diff : -1, o.pre_filter_cap,
                                       o.uniqueness_ratio, o.speckle_window, o.speckle_range, mode);
      }
      // The columns StereoSGBM cannot match: x < min_disparity + num_disparities.
      const int pad = o.pad_left ? std::max(0, params_.min_disparity + nd) : 0;
      if (pad > 0) {
        cv::Mat lp, rp, padded;
        cv::copyMakeBorder(l8, lp, 0, 0, pad, 0, cv::BORDER_REPLICATE);
        cv::copyMakeBorder(r8, rp, 0, 0, pad, 0, cv::BORDER_REPLICATE);
        sgbm_->compute(lp, rp, padded);
        d16 = padded(cv::Rect(pad, 0, left.width, left.height));
      } else {
        sgbm_->compute(l8, r8, d16);
      }
    } catch (const cv::Exception& e) {
      return {StatusCode::kInternal, std::string("opencv: StereoSGBM failed: ") + e.what()};
    }
    if (d16.type() != CV_16SC1 || d16.cols != left.width || d16.rows != left.height)
      return {StatusCode::kInternal, "opencv: unexpected output type or size from StereoSGBM"};
    // Fixed point with 4 fractional bits; (minDisparity - 1) * 16 marks a reject.
    const int invalid = (params_.min_disparity - 1) * cv::StereoMatcher::DISP_SCALE;
    for (int y = 0; y < left.height; ++y) {
      const std::int16_t* s = d16.ptr<std::int16_t>(y);
      float* d = disparity.row(y);
      float* c = confidence.empty() ? nullptr : confidence.row(y);
      for (int x = 0; x < left.width; ++x) {
        const float v = static_cast<float>(s[x]) * (1.0f / cv::StereoMatcher::DISP_SCALE);
        // Padded: a match left of the right view (x - d < 0) was made against the
        // replicated columns, not the scene.
        const bool ok = s[x] > invalid && !(o.pad_left && v > static_cast<float>(x));
        d[x] = ok ? v : px::kMissing;
        if (c) c[x] = ok ? 1.0f : 0.0f;  // SGBM reports no confidence: accepted = 1
      }
    }
    return Status::ok();
  }

 private:
  SgmParams params_;
  cv::Ptr<cv::StereoSGBM> sgbm_;
};

std::unique_ptr<StereoMatcher> make_opencv_matcher(const SgmParams& params, Status* status) {
  *status = validate(params);
  if (!status->is_ok()) return nullptr;
  return std::make_unique<OpencvMatcher>(params);
}

}  // namespace
}  // namespace depthcue::stereo

// Linked in by `-Wl,--undefined=depthcue_stereo_opencv_backend` (CMake), which keeps
// this object, and so the registration below, in every program that links
// depthcue_stereo_cv.
extern "C" {
extern const bool depthcue_stereo_opencv_backend;
const bool depthcue_stereo_opencv_backend =
    depthcue::stereo::register_stereo_backend("opencv", &depthcue::stereo::make_opencv_matcher);
}
