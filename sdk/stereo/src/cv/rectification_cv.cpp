// Rectification maps with OpenCV, and cv::remap.
#include "depthcue/stereo/rectification_cv.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstring>

namespace depthcue::stereo {
namespace {

cv::Mat camera_matrix(const CameraIntrinsics& i) {
  return (cv::Mat_<double>(3, 3) << i.fx, 0, i.cx, 0, i.fy, i.cy, 0, 0, 1);
}
cv::Mat distortion(const CameraIntrinsics& i) {
  if (i.distortion.empty()) return cv::Mat::zeros(1, 5, CV_64F);
  return cv::Mat(i.distortion, true).reshape(1, 1);
}
void to_image(const cv::Mat& m, ImageF* out) {
  out->resize(m.cols, m.rows, 1);
  for (int y = 0; y < m.rows; ++y) std::memcpy(out->row(y), m.ptr<float>(y), sizeof(float) * m.cols);
}
void identity(int w, int h, ImageF* mx, ImageF* my) {
  mx->resize(w, h, 1);
  my->resize(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      mx->at(x, y) = static_cast<float>(x);
      my->at(x, y) = static_cast<float>(y);
    }
}

}  // namespace

Status compute_rectification(const StereoCalibration& calib, double alpha, RectificationMaps* maps) {
  if (Status s = validate(calib); !s) return s;
  if (!(alpha == -1.0 || (alpha >= 0.0 && alpha <= 1.0)))
    return {StatusCode::kInvalidArgument, "alpha = " + std::to_string(alpha) + " must be -1 or in [0, 1]"};
  RectificationMaps m;
  m.width = calib.width;
  m.height = calib.height;
  if (calib.rectified) {
    identity(calib.width, calib.height, &m.left_x, &m.left_y);
    identity(calib.width, calib.height, &m.right_x, &m.right_y);
    m.focal_length_px = calib.focal_length_px();
    m.baseline_m = calib.baseline_m();
    m.cx = calib.left.cx;
    m.cy = calib.left.cy;
    const double f = m.focal_length_px, b = m.baseline_m, doffs = calib.disparity_offset_px();
    // Q of a rectified pair with principal points cx (left), cx + doffs (right).
    m.q = {1, 0, 0, -m.cx, 0, 1, 0, -m.cy, 0, 0, 0, f, 0, 0, 1.0 / b, -doffs / b};
    *maps = std::move(m);
    return Status::ok();
  }
  try {
    const cv::Size size(calib.width, calib.height);
    cv::Mat k1 = camera_matrix(calib.left), k2 = camera_matrix(calib.right);
    cv::Mat d1 = distortion(calib.left), d2 = distortion(calib.right);
    cv::Mat r(3, 3, CV_64F, const_cast<double*>(calib.rotation.data()));
    cv::Mat t(3, 1, CV_64F, const_cast<double*>(calib.translation_m.data()));
    cv::Mat r1, r2, p1, p2, q;
    cv::stereoRectify(k1, d1, k2, d2, size, r, t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, alpha, size);
    cv::Mat mx, my;
    cv::initUndistortRectifyMap(k1, d1, r1, p1, size, CV_32FC1, mx, my);
    to_image(mx, &m.left_x);
    to_image(my, &m.left_y);
    cv::initUndistortRectifyMap(k2, d2, r2, p2, size, CV_32FC1, mx, my);
    to_image(mx, &m.right_x);
    to_image(my, &m.right_y);
    m.focal_length_px = p1.at<double>(0, 0);
    m.cx = p1.at<double>(0, 2);
    m.cy = p1.at<double>(1, 2);
    // P2(0, 3) = -f * B for a horizontal rig (the x-offset of the right view).
    m.baseline_m = std::fabs(p2.at<double>(0, 3) / p2.at<double>(0, 0));
    if (std::fabs(p2.at<double>(1, 3)) > std::fabs(p2.at<double>(0, 3)))
      m.baseline_m = std::fabs(p2.at<double>(1, 3) / p2.at<double>(1, 1));  // vertical rig
    for (int i = 0; i < 16; ++i) m.q[i] = q.at<double>(i / 4, i % 4);
  } catch (const cv::Exception& e) {
    return {StatusCode::kInternal, calib.source + ": OpenCV rectification failed: " + e.what()};
  }
  *maps = std::move(m);
  return Status::ok();
}

Status remap_cv(const StereoImage& in, const ImageF& map_x, const ImageF& map_y, StereoBuffer* out) {
  if (in.empty()) return {StatusCode::kInvalidArgument, "remap: the source image is empty"};
  if (map_x.width() != map_y.width() || map_x.height() != map_y.height() || map_x.empty())
    return {StatusCode::kInvalidArgument, "remap: map_x and map_y must be non-empty and of one size"};
  const int type = in.type == PixelType::kGrey16 ? CV_16UC1 : (in.type == PixelType::kRgb8 ? CV_8UC3 : CV_8UC1);
  const cv::Mat src(in.height, in.width, type, const_cast<void*>(in.data), static_cast<std::size_t>(in.stride_bytes));
  const cv::Mat mx(map_x.height(), map_x.width(), CV_32FC1, const_cast<float*>(map_x.data()),
                   static_cast<std::size_t>(map_x.stride()) * sizeof(float));
  const cv::Mat my(map_y.height(), map_y.width(), CV_32FC1, const_cast<float*>(map_y.data()),
                   static_cast<std::size_t>(map_y.stride()) * sizeof(float));
  out->resize(in.type, map_x.width(), map_x.height());
  cv::Mat dst = in.type == PixelType::kGrey16
                    ? cv::Mat(out->u16.height(), out->u16.width(), type, out->u16.data(),
                              static_cast<std::size_t>(out->u16.stride()) * 2)
                    : cv::Mat(out->u8.height(), out->u8.width(), type, out->u8.data(),
                              static_cast<std::size_t>(out->u8.stride()));
  try {
    cv::remap(src, dst, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  } catch (const cv::Exception& e) {
    return {StatusCode::kInternal, std::string("remap: OpenCV failed: ") + e.what()};
  }
  return Status::ok();
}

}  // namespace depthcue::stereo
