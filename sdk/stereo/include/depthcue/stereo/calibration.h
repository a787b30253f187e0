// depthcue: the calibration of a stereo pair and its OpenCV-free readers.
//
// A StereoCalibration holds both cameras' intrinsics (px) and distortion
// (OpenCV's order k1, k2, p1, p2[, k3[, k4, k5, k6]]), the rotation R and
// translation T (metres) that take a point from the left camera's frame to the
// right one's (X_r = R X_l + T, OpenCV's stereoCalibrate convention; a right
// camera B metres to the right of the left one has T = (-B, 0, 0)), and the image
// size. Readers:
//   - Middlebury 2014 calib.txt (read_middlebury_calibration; rectified pair);
//   - KITTI calib_cam_to_cam.txt (read_kitti_calibration; its rectified
//     projections P_rect by default, or the raw K/D/R/T);
//   - OpenCV FileStorage YAML/XML (calibration_cv.h, needs OpenCV).
// focal_length_px() and baseline_m() give the disparity-to-distance conversion
// Z = f B / (d + doffs) of the depth-cue pipeline (CameraModel has no doffs: see
// docs/STEREO.md).
//
// Thread-safety: plain value type; readers are reentrant.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "depthcue/params.h"
#include "depthcue/status.h"

namespace depthcue::stereo {

struct CameraIntrinsics {
  double fx = 0, fy = 0;  ///< focal lengths, px (> 0)
  double cx = 0, cy = 0;  ///< principal point, px
  std::vector<double> distortion;  ///< OpenCV order; empty = none (0, 4, 5, 8, 12 or 14 values)
};

struct StereoCalibration {
  int width = 0, height = 0;  ///< image size, px
  CameraIntrinsics left, right;
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};  ///< R, row-major
  std::array<double, 3> translation_m{0, 0, 0};                ///< T, metres
  /// True if the images are already rectified (Middlebury, KITTI's P_rect): then
  /// no remap is needed and disparity_offset_px() may be non-zero.
  bool rectified = false;
  std::string source;  ///< the file(s) it was read from, for messages

  /// The left camera's fx (after rectification: the rectified focal length).
  double focal_length_px() const { return left.fx; }
  /// |T| in metres (for a rectified pair: the baseline).
  double baseline_m() const;
  /// doffs = cx_right - cx_left for a rectified pair (Z = f B / (d + doffs)); 0
  /// for an unrectified one (our rectification makes the principal points equal).
  double disparity_offset_px() const { return rectified ? right.cx - left.cx : 0.0; }
  /// The depth-cue pipeline's camera model (calibrated = true).
  CameraModel camera_model() const;
};

/// Sizes positive, focal lengths positive and finite, distortion counts OpenCV
/// accepts, R a rotation (orthonormal within 1e-3, determinant +1), T finite and
/// non-zero. kInvalidArgument naming the field and the source.
Status validate(const StereoCalibration& c);

/// Middlebury 2014 calib.txt: cam0, cam1 ([f 0 cx; 0 f cy; 0 0 1]), baseline (mm),
/// width, height (required here: they give the image size), doffs (checked
/// against cam1 - cam0 when given). Result: rectified, R = I, T = (-B, 0, 0).
Status read_middlebury_calibration(const std::string& path, StereoCalibration* out);
Status parse_middlebury_calibration(const std::string& text, const std::string& name, StereoCalibration* out);

/// KITTI calib_cam_to_cam.txt for the camera pair (left_camera, right_camera)
/// (colour: 2, 3; grey: 0, 1). With use_rectified (the default, for KITTI's
/// rectified images): S_rect, P_rect of both cameras, R = I, T = (-B, 0, 0) with
/// B from the P_rect x-offsets. Otherwise the raw S, K, D, and R, T of the pair
/// composed from R_0i, T_0i. Errors name the file, the line and the key.
Status read_kitti_calibration(const std::string& path, StereoCalibration* out, int left_camera = 2,
                              int right_camera = 3, bool use_rectified = true);
Status parse_kitti_calibration(const std::string& text, const std::string& name, StereoCalibration* out,
                               int left_camera = 2, int right_camera = 3, bool use_rectified = true);

}  // namespace depthcue::stereo
