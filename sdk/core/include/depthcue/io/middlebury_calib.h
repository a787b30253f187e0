// depthcue: Middlebury stereo calibration files (calib.txt, 2014 / MiddEval3).
//
//   cam0=[999.421 0 294.182; 0 999.421 252.932; 0 0 1]
//   cam1=[999.421 0 326.96; 0 999.421 252.932; 0 0 1]
//   doffs=32.778
//   baseline=193.001
//   width=741
//   height=497
//   ndisp=70
//
// One "key=value" per line. cam0 (the left camera's intrinsics, px) and baseline
// (mm) are required; doffs (px, the x-difference of the principal points) is
// taken from the file, else from cam1 - cam0, else 0. Other keys are ignored.
// Depth: Z = baseline * f / (d + doffs).
//
// Thread-safety: reentrant.
#pragma once

#include <string>

#include "depthcue/params.h"
#include "depthcue/status.h"

namespace depthcue::io {

struct MiddleburyCalib {
  double focal_length_px = 0;  ///< cam0's fx, px
  double baseline_m = 0;       ///< the file's baseline (mm) / 1000
  double doffs_px = 0;         ///< disparity offset, px: Z = f B / (d + doffs)
  int width = 0;               ///< 0 where the file does not say
  int height = 0;
  int ndisp = 0;

  /// The pipeline's camera model (calibrated = true). The pipeline's Z = f B / d
  /// has no offset: a caller with doffs != 0 adds doffs to its disparities or, as
  /// depthcue-render does, converts its focus distance to a disparity.
  CameraModel camera() const;
  /// The disparity (px, as stored in this scene's maps) of distance z_m.
  double disparity_at(double z_m) const { return focal_length_px * baseline_m / z_m - doffs_px; }
};

/// Errors: kNotFound / kIoError for the file, kBadFormat naming the file, the
/// line and the key (missing cam0 or baseline, malformed matrix or number,
/// non-positive focal length or baseline).
Status read_middlebury_calib(const std::string& path, MiddleburyCalib* out);
Status parse_middlebury_calib(const std::string& text, const std::string& name, MiddleburyCalib* out);

}  // namespace depthcue::io
