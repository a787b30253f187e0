// depthcue: the synthetic street scene seen by an UNRECTIFIED stereo rig, as a
// real camera pair delivers it (target depthcue_sim_unrectified; needs OpenCV,
// through depthcue_stereo_cv).
//
// Geometry (docs/SIMULATION.md, "Unrectified mode"). The StreetScene's ideal
// rectified pair (identical pinhole cameras, right centre B along the left x axis)
// is the reference. Each raw camera sits at its ideal twin's centre but
//   - is rotated: left by rot(-v), right by rot(+v) (X_raw = Q X_ideal), so the
//     right camera is rotated by rot(2v) relative to the left one (v = half the
//     configured pitch, toe-in and roll). Because the two rotations are opposite
//     and the baseline lies along the ideal x axis, OpenCV's stereoRectify
//     (CALIB_ZERO_DISPARITY) gives back exactly the ideal orientation: R1 = rot(v)
//     (its half-rotations), and its alignment of T with x is the identity;
//   - has its own focal length, principal point (offset from the image centre:
//     a sensor mounted a few px off, different per camera, which with the pitch
//     makes the vertical offset between the views) and lens distortion (OpenCV's
//     k1, k2, p1, p2, k3: barrel, several px at the corners, and some tangential).
// Each raw pixel is produced by undistorting its position (Newton, exact to
// 1e-12), rotating its ray into the ideal camera and sampling the ideal render
// there (bilinear): the ideal pair is rendered on a canvas wide enough to hold
// every raw ray (same focal length, more pixels). The sampling maps are computed
// once (and kept in cv::remap's fixed-point form: the bytes of remap_cv with the
// float maps). Only the ball moves, so without sensor noise the static street's
// raw frame and ground truth are made once too, and a frame is the ideal render,
// a copy of those, and the remap and gather of only the pixels that sample the
// ball's and its shadow's rectangles (StreetScene::dynamic_region): the same bytes
// as remapping everything. With sensor noise every frame is remapped whole (the
// noise is then the ideal render's, resampled).
//
// calibration() is the calibration that undoes this (raw K, D, R, T with
// X_right = R X_left + T, T in metres; write_calibration() stores it as OpenCV
// YAML). The ground truth is on the RECTIFIED left grid of
// compute_rectification(calibration(), rig.rectify_alpha) (rectification()):
// for every rectified left pixel, the ideal ground truth at the ideal pixel it
// shows (nearest), times f_rect / f_ideal (the rectified pair has the ideal
// orientation and baseline, so only the focal length differs); -1 where that pixel
// falls outside the raw image or the canvas.
//
// Pixel coordinates here are OpenCV's (pixel centres at integers), as in the
// calibration and the maps; the StreetScene's pixel-edge principal point W/2 is
// W/2 - 0.5 in them.
//
// Thread-safety: render() is const and reentrant, like StreetScene::render().
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "depthcue/image.h"
#include "depthcue/params.h"
#include "depthcue/sim/street_scene.h"
#include "depthcue/status.h"
#include "depthcue/stereo/calibration.h"
#include "depthcue/stereo/rectification.h"

namespace depthcue::sim {

/// One raw camera relative to its ideal twin. Pixel offsets are given for a
/// 1280 px wide image and scale with the width (the same lens and sensor at any
/// output size).
struct RawCameraConfig {
  double focal_scale = 1.0;   ///< f_raw / f_ideal (square pixels), [0.8, 1.25]
  double cx_offset_px = 0.0;  ///< principal point minus the image centre, [-64, 64] px at 1280 wide
  double cy_offset_px = 0.0;
  /// OpenCV's distortion in normalised coordinates: radial k1, k2, k3, tangential
  /// p1, p2. |k1| <= 0.5, |k2| <= 0.5, |k3| <= 0.5, |p1|, |p2| <= 0.01.
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0, k3 = 0.0;
};

/// The raw rig. The defaults (at 1280x720; pixel numbers scale with the width):
/// barrel distortion moving the corners by 18 px (left) and 16 px (right), with a
/// little tangential distortion; a relative rotation of 0.2 degrees pitch, 0.6
/// toe-in and 0.5 roll; principal points 1.5 px below (left) and above (right) the
/// centre and 3 / -2 px across (a sensor mounted off centre); focal lengths 0.2 %
/// longer and 0.3 % shorter than the ideal one. So the views' rows are about 6 px
/// apart at the centre (3 px of principal points, 3.2 px of pitch) and 2-12 px
/// elsewhere (roll, distortion).
struct RawRigConfig {
  RawCameraConfig left{1.002, 3.0, 1.5, -0.045, 0.012, 4e-4, -3e-4, 0.0};
  RawCameraConfig right{0.997, -2.0, -1.5, -0.038, 0.009, -3e-4, 5e-4, 0.0};
  /// The right camera's rotation relative to the left one, degrees, [-5, 5] each
  /// (the components of its rotation vector in the ideal frame: x right, y down,
  /// z forward). Each camera carries half of it, in opposite directions.
  double pitch_deg = 0.2;   ///< about x: the right camera looks down by this much more than the left
  double toe_in_deg = 0.6;  ///< about y: the cameras turn towards each other by half of it each
  double roll_deg = 0.5;    ///< about z
  /// OpenCV's alpha of the rectification whose left grid the ground truth is on:
  /// -1 or [0, 1]; the device rectifies with 0 (capture::kDeviceRectifyAlpha).
  double rectify_alpha = 0.0;
};

/// Checks the ranges above; names the bad field ("rig.left.k1", ...).
Status validate(const RawRigConfig& c);

/// One raw frame.
struct UnrectifiedFrame {
  ImageU8 left;          ///< raw left view, 8-bit sRGB, 3 channels, the output size
  ImageU8 right;         ///< raw right view
  /// Left-view disparity in px of the rectified pair, on the rectified left grid
  /// (see the header comment); -1 = none.
  ImageF ground_truth;
  /// The ideal pair rendered on the canvas (ideal_scene()'s size): the scratch the
  /// raw views are sampled from, kept for tests and tools.
  StereoFrame ideal;
  std::int64_t index = 0;
  double scene_time_s = 0;
};

class UnrectifiedStreetScene {
 public:
  /// `output` gives the raw image size, fps, seed, baseline, focal length (0 =
  /// automatic, as in StreetScene: the ideal pair's f) and the scene settings.
  /// Throws Error(kInvalidArgument) naming a bad field, Error(kInternal) for an
  /// OpenCV failure.
  UnrectifiedStreetScene(const StreetSceneConfig& output, const RawRigConfig& rig = {});
  ~UnrectifiedStreetScene();

  const StreetSceneConfig& config() const;  ///< the output (raw) configuration
  const RawRigConfig& rig() const;
  /// The ideal rectified pair on the canvas (principal point at its centre, the
  /// ideal focal length).
  const StreetScene& ideal_scene() const;
  double ideal_focal_length_px() const;
  /// The raw rig's calibration: what undoes the geometry (rectified = false).
  const stereo::StereoCalibration& calibration() const;
  /// compute_rectification(calibration(), rig().rectify_alpha).
  const stereo::RectificationMaps& rectification() const;
  /// The rectified pair's camera model (rectification().camera_model()).
  CameraModel camera_model() const;

  /// Where raw pixel (u, v) of view 0 (left) or 1 (right) looks in the ideal
  /// canvas image (pixel centres at integers). False if its ray points backwards.
  bool raw_to_ideal(int view, double u, double v, double* x, double* y) const;
  /// The inverse: where the ray of ideal canvas pixel (x, y) lands in the raw view
  /// (through the lens's distortion). False if it points backwards.
  bool ideal_to_raw(int view, double x, double y, double* u, double* v) const;
  /// The per-pixel maps of raw_to_ideal for view 0 or 1 (what render() samples with).
  const ImageF& map_x(int view) const;
  const ImageF& map_y(int view) const;

  /// Renders frame `index` (resizing out's buffers only when the size changes).
  void render(std::int64_t index, UnrectifiedFrame& out) const;
  /// Renders the ideal static street now (StreetScene::prepare()).
  void prepare() const;
  /// Writes calibration() to `path` (OpenCV YAML or XML by extension, T in metres).
  Status write_calibration(const std::string& path) const;

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
};

}  // namespace depthcue::sim
