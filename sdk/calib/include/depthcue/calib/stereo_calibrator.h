// depthcue: stereo calibration in the field from views of a chessboard (target
// depthcue_calib, needs OpenCV's calib3d). The one implementation that
// `depthcue-ctl calibrate` and the set-up page's wizard both use.
//
// A StereoCalibrator collects views (a raw, unrectified left/right pair, the
// same capture): it finds the board in both (cv::findChessboardCornersSB, which
// locates corners to sub-pixel precision), refuses a view
//   - without the whole board in both images ("no board"),
//   - whose board is blurred: OpenCV's estimateChessboardSharpness (the mean
//     width in px of the board's black-white edges; a sharp board is about 2 px)
//     above CalibratorOptions::max_edge_width_px in either image,
//   - that repeats an earlier view: the board's corners moved by less than
//     CalibratorOptions::min_pose_change (a fraction of the board's size in the
//     picture) against every accepted view, in the left image,
// and keeps the coverage: which cells of a grid over each image the accepted
// boards' corners fall into (the edges and corners of the picture are what pin
// down the lens distortion). calibrate() runs cv::stereoCalibrate (both cameras'
// intrinsics and distortion k1, k2, p1, p2 [, k3], R and T, T in metres from the
// board's square size) and cv::stereoRectify (CALIB_ZERO_DISPARITY, alpha 0, as
// the device rectifies), and reports the RMS reprojection error and the
// rectified epipolar error: the vertical distance between each corner's
// rectified left and right positions (0 for a perfect calibration).
//
// Thread-safety: thread-compatible (one thread at a time per object).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "depthcue/image.h"
#include "depthcue/status.h"
#include "depthcue/stereo/calibration.h"

namespace depthcue::calib {

/// The board: inner corners (OpenCV's pattern size) and the square's side.
struct BoardSpec {
  int inner_cols = 9;      ///< [3, 30]
  int inner_rows = 6;      ///< [3, 30], not equal to inner_cols
  double square_m = 0.04;  ///< (0, 1] m: sets the unit of T
};
/// Names the bad field ("board.inner_cols = 2 is out of range [3, 30]").
Status validate(const BoardSpec& b);

struct CalibratorOptions {
  /// A view whose board edges are wider than this (px, either image) is blurred,
  /// (0, 100].
  double max_edge_width_px = 3.0;
  /// A view whose left corners moved on average by less than this fraction of the
  /// board's diagonal in the picture against an accepted view repeats it, [0, 1].
  double min_pose_change = 0.1;
  /// Views calibrate() needs, [3, 1000].
  int min_views = 8;
  /// Coverage grid over each image, cells across and down, [1, 64].
  int grid_cols = 8;
  int grid_rows = 6;
  /// Estimate k3 as well (off: k3 = 0, steadier with few views).
  bool estimate_k3 = false;
};
/// Names the bad field ("options.min_views = 2 is out of range [3, 1000]").
Status validate(const CalibratorOptions& o);

enum class ViewVerdict { kAccepted, kNoBoard, kBlurred, kDuplicate };
const char* to_string(ViewVerdict v);  ///< "accepted", "no board", "blurred", "duplicate"

struct ViewResult {
  ViewVerdict verdict = ViewVerdict::kNoBoard;
  std::string reason;               ///< one line, e.g. "blurred: edges 4.1 px wide in the right image (at most 3.0)"
  double edge_width_px[2] = {0, 0}; ///< left, right (0 where no board was found)
  double pose_change = 0;           ///< against the nearest accepted view (1 if none)
  int index = -1;                   ///< the accepted view's number (0-based), -1 if refused
};

/// Which grid cells accepted corners fall into, per image.
struct Coverage {
  int cols = 0, rows = 0;
  std::vector<int> left, right;  ///< row-major corner counts per cell
  double left_fraction = 0, right_fraction = 0;  ///< cells with at least one corner
};

struct CalibrationResult {
  stereo::StereoCalibration calibration;  ///< raw K, D, R, T (rectified = false)
  double rms_px = 0;                      ///< stereoCalibrate's RMS reprojection error, both views
  double epipolar_rms_px = 0;             ///< rectified |y_left - y_right| over every corner, RMS
  double epipolar_max_px = 0;             ///< and its largest
  double rectified_focal_length_px = 0;   ///< what the device's rectification gives
  int views = 0;
};

class StereoCalibrator {
 public:
  /// For images of width x height (the camera's). Null with *status naming the bad
  /// field.
  static std::unique_ptr<StereoCalibrator> create(const BoardSpec& board, const CalibratorOptions& options,
                                                  int width, int height, Status* status);
  ~StereoCalibrator();

  /// Judges one view (8-bit, 1 or 3 channels, both of the calibrator's size) and
  /// keeps it if accepted. kInvalidArgument naming "left" or "right" for an image
  /// of another size or channel count; a refused view is no error.
  Status add_view(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right, ViewResult* result);
  /// The same for the device's raw pair stream (left and right side by side, 2 x
  /// width): kInvalidArgument naming "pair" for another size.
  Status add_side_by_side(ImageView<const std::uint8_t> pair, ViewResult* result);

  int views() const;
  Coverage coverage() const;
  const BoardSpec& board() const;
  const CalibratorOptions& options() const;
  /// The accepted views' corners (x, y per corner, row by row), for drawing.
  const std::vector<float>& left_corners(int view) const;
  const std::vector<float>& right_corners(int view) const;

  /// Calibrates from the accepted views. kFailedPrecondition "3 views accepted,
  /// calibration needs 8" below options.min_views; kInternal for an OpenCV
  /// failure; the result's calibration validates (stereo::validate).
  Status calibrate(CalibrationResult* out) const;

 private:
  StereoCalibrator();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One line for people: "RMS 0.08 px, rectified epipolar error 0.08 px RMS
/// (max 0.43), f 458.2 / 455.8 px, baseline 0.1200 m, 20 views".
std::string summary(const CalibrationResult& r);

/// The rectified epipolar error of `calibration` on point pairs (raw left and
/// right pixel positions of the same points): RMS and max of |y_left - y_right|
/// after rectifying both with the device's rectification (alpha 0).
Status rectified_epipolar_error(const stereo::StereoCalibration& calibration, const std::vector<float>& left_xy,
                                const std::vector<float>& right_xy, double* rms_px, double* max_px);

}  // namespace depthcue::calib
