// Private: zero-copy cv::Mat headers over depthcue image views, and back.
#pragma once

#include <cstring>
#include <type_traits>

#include <opencv2/core.hpp>

#include "depthcue/image.h"

namespace depthcue::io::detail {

template <typename T>
int cv_depth();
template <>
inline int cv_depth<std::uint8_t>() { return CV_8U; }
template <>
inline int cv_depth<std::uint16_t>() { return CV_16U; }
template <>
inline int cv_depth<float>() { return CV_32F; }

/// A cv::Mat borrowing the view's pixels (no copy). The view must outlive it.
template <typename T>
cv::Mat as_mat(ImageView<T> v) {
  using U = std::remove_const_t<T>;
  return cv::Mat(v.height, v.width, CV_MAKETYPE(cv_depth<U>(), v.channels), const_cast<U*>(v.data),
                 static_cast<std::size_t>(v.stride) * sizeof(U));
}

/// Copies a continuous or strided Mat of type T into `out` (resized).
template <typename T>
void copy_to_image(const cv::Mat& m, Image<T>* out) {
  out->resize(m.cols, m.rows, m.channels());
  const std::size_t row = static_cast<std::size_t>(m.cols) * m.channels() * sizeof(T);
  for (int y = 0; y < m.rows; ++y) std::memcpy(out->row(y), m.ptr(y), row);
}

}  // namespace depthcue::io::detail
