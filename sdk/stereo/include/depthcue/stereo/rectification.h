// depthcue: rectification maps and the OpenCV-free bilinear remap.
//
// A map pair (map_x, map_y) gives, for every pixel of the rectified image, the
// source position in the captured image (px, pixel centres at integers). The
// maps are computed once per calibration with OpenCV (rectification_cv.h:
// compute_rectification) and applied per frame: on the GPU by
// depthcue::cuda::stereo::remap_bilinear (cuda/stereo), on the CPU by OpenCV's
// cv::remap (remap_cv) or by remap_reference below, the plain loop that the GPU
// remap is tested against (same formula, sgm::bilinear_sample: taps outside the
// source are 0, results rounded to nearest).
//
// Thread-safety: plain value types; functions are reentrant.
#pragma once

#include <array>
#include <cstdint>

#include "depthcue/image.h"
#include "depthcue/status.h"
#include "depthcue/stereo/calibration.h"
#include "depthcue/stereo/stereo_image.h"

namespace depthcue::stereo {

/// Both views' maps and the rectified pair's geometry.
struct RectificationMaps {
  int width = 0, height = 0;         ///< rectified (and captured) image size
  ImageF left_x, left_y;             ///< source x, y in the left capture for each rectified pixel
  ImageF right_x, right_y;
  double focal_length_px = 0;        ///< rectified focal length (P1(0,0))
  double baseline_m = 0;             ///< rectified baseline
  double cx = 0, cy = 0;             ///< rectified principal point (both views: zero disparity offset)
  std::array<double, 16> q{};        ///< OpenCV's disparity-to-depth matrix Q, row-major
  /// The camera model of the rectified pair for the depth-cue pipeline.
  CameraModel camera_model() const;
};

/// An owned image of any stereo pixel type (the output of a remap).
struct StereoBuffer {
  PixelType type = PixelType::kGrey8;
  Image<std::uint8_t> u8;   ///< grey8 (1 channel) or rgb8 (3 channels)
  Image<std::uint16_t> u16; ///< grey16
  void resize(PixelType t, int width, int height);
  StereoImage view() const;
};

/// Bilinear remap of `in` through (map_x, map_y) into *out (resized to the maps'
/// size, same pixel type). Errors: kInvalidArgument for maps of different sizes
/// or an empty image.
Status remap_reference(const StereoImage& in, const ImageF& map_x, const ImageF& map_y, StereoBuffer* out);

}  // namespace depthcue::stereo
