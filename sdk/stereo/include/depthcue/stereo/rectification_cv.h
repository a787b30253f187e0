// depthcue: rectification maps with OpenCV and the CPU remap (target
// depthcue_stereo_cv).
//
// compute_rectification() runs cv::stereoRectify (CALIB_ZERO_DISPARITY: both
// rectified views share the principal point) and cv::initUndistortRectifyMap
// (float maps) once per calibration. For a calibration that is already rectified
// (Middlebury, KITTI P_rect) the maps are the identity and the geometry is the
// calibration's own.
//
// Thread-safety: reentrant (OpenCV parallelises internally).
#pragma once

#include "depthcue/status.h"
#include "depthcue/stereo/calibration.h"
#include "depthcue/stereo/rectification.h"

namespace depthcue::stereo {

/// alpha: OpenCV's free scaling, -1 (OpenCV's default) or [0, 1] (0: only valid
/// pixels, 1: every source pixel kept). Errors: kInvalidArgument for a bad
/// calibration (validate()) or alpha, kInternal for an OpenCV failure.
Status compute_rectification(const StereoCalibration& calib, double alpha, RectificationMaps* maps);

/// cv::remap, bilinear, BORDER_CONSTANT 0, for grey8, grey16 and rgb8 images.
/// Differs slightly from remap_reference: OpenCV quantises the source position to
/// 1/32 px and its weights to fixed point (up to a few grey levels at steep edges).
Status remap_cv(const StereoImage& in, const ImageF& map_x, const ImageF& map_y, StereoBuffer* out);

}  // namespace depthcue::stereo
