// depthcue: stereo calibration in OpenCV FileStorage files, YAML or XML (target
// depthcue_stereo_cv, needs OpenCV).
//
// The layout of OpenCV's stereo_calib sample (intrinsics.yml + extrinsics.yml),
// in one file or two: M1, D1, M2, D2 (camera matrices and distortion; K1/K2 are
// accepted for M1/M2), R (3x3), T (3x1), and the image size as image_width and
// image_height (ints) or image_size ([width, height]). T is taken in metres
// unless a string translation_unit says "mm" or "cm" (stereo_calib writes T in
// the units of its square size, which the file does not record: say it). Other
// keys (R1, R2, P1, P2, Q, E, F) are ignored; the maps are recomputed.
//
// Thread-safety: reentrant.
#pragma once

#include <string>

#include "depthcue/status.h"
#include "depthcue/stereo/calibration.h"

namespace depthcue::stereo {

/// Reads `path` and, if given, `extrinsics_path` (keys from both; a key in both is
/// an error). Errors: kNotFound, kBadFormat naming the file and the key.
Status read_opencv_calibration(const std::string& path, StereoCalibration* out,
                               const std::string& extrinsics_path = "");
/// Writes one YAML or XML file (by extension) in the layout above, T in metres.
Status write_opencv_calibration(const std::string& path, const StereoCalibration& c);

}  // namespace depthcue::stereo
