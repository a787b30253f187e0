#include "depthcue/device/calibration_fit.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "depthcue/capture/frame_source.h"
#include "depthcue/protocol/types.h"

#if defined(DEPTHCUE_WITH_STEREO_CV)
#include "depthcue/stereo/rectification_cv.h"
#endif

namespace depthcue::device {

namespace {

Status refuse(std::string* field, const std::string& path, StatusCode code, const std::string& message) {
  if (field) *field = path;
  return {code, message};
}

#if defined(DEPTHCUE_WITH_STEREO_CV)
std::string percent(double share) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", share * 100.0);
  return b;
}

// Non-finite entries; the share of rectified pixels whose source lies inside the
// captured image; and the share of the captured image that the bounding box of
// those sources covers (a rectified view made from a speck of the camera image,
// e.g. by a wild distortion, covers almost none of it).
void map_quality(const ImageF& mx, const ImageF& my, int w, int h, bool* finite, double* inside, double* covered) {
  *finite = true;
  std::size_t in = 0, n = 0;
  float x0 = 1e30f, x1 = -1e30f, y0 = 1e30f, y1 = -1e30f;
  for (int y = 0; y < mx.height(); ++y)
    for (int x = 0; x < mx.width(); ++x) {
      const float sx = mx.at(x, y), sy = my.at(x, y);
      if (!std::isfinite(sx) || !std::isfinite(sy)) {
        *finite = false;
        return;
      }
      ++n;
      if (sx >= -0.5f && sy >= -0.5f && sx <= w - 0.5f && sy <= h - 0.5f) {
        ++in;
        x0 = std::min(x0, sx);
        x1 = std::max(x1, sx);
        y0 = std::min(y0, sy);
        y1 = std::max(y1, sy);
      }
    }
  *inside = n ? static_cast<double>(in) / static_cast<double>(n) : 0.0;
  *covered = in ? (static_cast<double>(x1 - x0) + 1.0) * (static_cast<double>(y1 - y0) + 1.0) /
                      (static_cast<double>(w) * static_cast<double>(h))
                : 0.0;
}
#endif

}  // namespace

bool can_rectify() {
#if defined(DEPTHCUE_WITH_STEREO_CV)
  return true;
#else
  return false;
#endif
}

Status check_calibration_fits(const stereo::StereoCalibration& c, int camera_width, int camera_height,
                              std::string* field) {
  if (Status s = protocol::validate_calibration(c, field); !s.is_ok()) return s;
  if (camera_width > 0 && c.width != camera_width)
    return refuse(field, "calibration.width", StatusCode::kInvalidArgument,
                  "calibration.width = " + std::to_string(c.width) + " is not the camera's width: the camera delivers " +
                      std::to_string(camera_width) + "x" + std::to_string(camera_height) + ", the calibration is for " +
                      std::to_string(c.width) + "x" + std::to_string(c.height));
  if (camera_height > 0 && c.height != camera_height)
    return refuse(field, "calibration.height", StatusCode::kInvalidArgument,
                  "calibration.height = " + std::to_string(c.height) +
                      " is not the camera's height: the camera delivers " + std::to_string(camera_width) + "x" +
                      std::to_string(camera_height) + ", the calibration is for " + std::to_string(c.width) + "x" +
                      std::to_string(c.height));
  if (c.rectified) {
    if (field) field->clear();
    return Status::ok();
  }
  // The right camera's optical axis in the left camera's frame is R's third row;
  // its z is the cosine of the angle between the two axes. At 90 degrees or more
  // the cameras share no view, whatever rectification OpenCV computes.
  if (!(c.rotation[8] > 0))
    return refuse(field, "calibration.rotation", StatusCode::kInvalidArgument,
                  "calibration.rotation turns the right camera " +
                      std::to_string(static_cast<int>(std::lround(std::acos(std::max(-1.0, std::min(1.0, c.rotation[8]))) *
                                                                   180.0 / 3.14159265358979))) +
                      " degrees away from the left one's view: a stereo pair's optical axes must be less than 90 "
                      "degrees apart");
#if defined(DEPTHCUE_WITH_STEREO_CV)
  stereo::RectificationMaps maps;
  if (Status s = stereo::compute_rectification(c, capture::kDeviceRectifyAlpha, &maps); !s.is_ok())
    return refuse(field, "calibration", StatusCode::kInvalidArgument,
                  "calibration: its rectification cannot be computed (" + s.message() + ")");
  if (!std::isfinite(maps.focal_length_px) || !(maps.focal_length_px > 0) || !std::isfinite(maps.baseline_m) ||
      !(maps.baseline_m > 0) || !std::isfinite(maps.cx) || !std::isfinite(maps.cy))
    return refuse(field, "calibration", StatusCode::kInvalidArgument,
                  "calibration: its rectification is degenerate (rectified focal length " +
                      std::to_string(maps.focal_length_px) + " px, baseline " + std::to_string(maps.baseline_m) +
                      " m: both must be finite and positive)");
  for (int view = 0; view < 2; ++view) {
    bool finite = true;
    double inside = 0, covered = 0;
    map_quality(view == 0 ? maps.left_x : maps.right_x, view == 0 ? maps.left_y : maps.right_y, c.width, c.height,
                &finite, &inside, &covered);
    const char* name = view == 0 ? "left" : "right";
    if (!finite)
      return refuse(field, "calibration", StatusCode::kInvalidArgument,
                    std::string("calibration: its rectification is singular (the ") + name +
                        " view's maps hold non-finite positions)");
    if (inside < 0.5)
      return refuse(field, "calibration", StatusCode::kInvalidArgument,
                    std::string("calibration: its rectification is degenerate (only ") + percent(inside) +
                        " % of the rectified " + name +
                        " view comes from inside the camera image; check R, T and the distortion)");
    if (covered < 0.25)
      return refuse(field, "calibration", StatusCode::kInvalidArgument,
                    std::string("calibration: its rectification is degenerate (the rectified ") + name +
                        " view is made from " + percent(covered) + " % of the camera image, at least 25 % expected; check the distortion and the focal lengths)");
  }
  if (field) field->clear();
  return Status::ok();
#else
  return refuse(field, "calibration", StatusCode::kUnavailable,
                "calibration: it is not rectified, and this build cannot rectify (no OpenCV): install a rectified "
                "calibration or use a build with OpenCV");
#endif
}

bool same_calibration(const stereo::StereoCalibration& a, const stereo::StereoCalibration& b) {
  auto same_cam = [](const stereo::CameraIntrinsics& x, const stereo::CameraIntrinsics& y) {
    return x.fx == y.fx && x.fy == y.fy && x.cx == y.cx && x.cy == y.cy && x.distortion == y.distortion;
  };
  return a.width == b.width && a.height == b.height && same_cam(a.left, b.left) && same_cam(a.right, b.right) &&
         a.rotation == b.rotation && a.translation_m == b.translation_m && a.rectified == b.rectified;
}

Status CalibrationFitCheck::check(const stereo::StereoCalibration& c, std::string* field) {
  std::lock_guard<std::mutex> lock(mu_);
  if (last_fit_ && same_calibration(*last_fit_, c)) {
    if (field) field->clear();
    return Status::ok();
  }
  Status s = check_calibration_fits(c, width_, height_, field);
  if (s.is_ok()) last_fit_ = c;
  return s;
}

}  // namespace depthcue::device
