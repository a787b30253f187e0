// The street scene through an unrectified rig: raw views sampled from the ideal
// render, the calibration that undoes it, and the ground truth on the rectified
// left grid (unrectified_scene.h).
#include "depthcue/sim/unrectified_scene.h"

#include <opencv2/imgproc.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <string>

#include "depthcue/stereo/calibration_cv.h"
#include "depthcue/stereo/rectification_cv.h"
#include "det_math.h"

namespace depthcue::sim {
namespace {

using detail::Mat3;

// The automatic focal length of StreetScene (a 70 degree horizontal field of
// view, its literal for tan 35 degrees), rounded to float as StreetScene keeps it.
constexpr double kTan35 = 0.70020753820970976591;
constexpr double kDegToRad = detail::kPi / 180.0;

// One raw camera: intrinsics (OpenCV pixel coordinates) and Q (X_raw = Q X_ideal).
struct RawCamera {
  double f = 0, cx = 0, cy = 0;
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  Mat3 q{};

  void distort(double x, double y, double* xd, double* yd) const {
    const double r2 = x * x + y * y;
    const double rad = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    *xd = x * rad + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    *yd = y * rad + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  }
  // Newton's method on distort(x, y) = (xd, yd), from (xd, yd). The distortions
  // allowed by validate() are monotonic over the image, so it converges in a few
  // steps; 30 is a bound, never reached in practice.
  bool undistort(double xd, double yd, double* x, double* y) const {
    double ux = xd, uy = yd;
    for (int it = 0; it < 30; ++it) {
      double fx = 0, fy = 0;
      distort(ux, uy, &fx, &fy);
      fx -= xd;
      fy -= yd;
      const double r2 = ux * ux + uy * uy;
      const double rad = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
      const double drad = k1 + r2 * (2.0 * k2 + r2 * 3.0 * k3);  // d rad / d r2
      const double a = rad + 2.0 * ux * ux * drad + 2.0 * p1 * uy + 6.0 * p2 * ux;
      const double b = 2.0 * ux * uy * drad + 2.0 * p1 * ux + 2.0 * p2 * uy;
      const double d = rad + 2.0 * uy * uy * drad + 6.0 * p1 * uy + 2.0 * p2 * ux;
      const double det = a * d - b * b;
      if (!(std::fabs(det) > 1e-12)) return false;
      const double sx = (d * fx - b * fy) / det, sy = (a * fy - b * fx) / det;
      ux -= sx;
      uy -= sy;
      if (std::fabs(sx) + std::fabs(sy) < 1e-14) break;
    }
    double cx2 = 0, cy2 = 0;
    distort(ux, uy, &cx2, &cy2);
    if (!(std::fabs(cx2 - xd) + std::fabs(cy2 - yd) < 1e-10)) return false;
    *x = ux;
    *y = uy;
    return true;
  }
};

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}
Status bad(const std::string& field, double v, const char* range) {
  return {StatusCode::kInvalidArgument, field + " = " + num(v) + " is out of range " + range};
}
Status check_camera(const RawCameraConfig& c, const std::string& name) {
  auto in = [](double v, double lo, double hi) { return v >= lo && v <= hi; };
  if (!in(c.focal_scale, 0.8, 1.25)) return bad(name + ".focal_scale", c.focal_scale, "[0.8, 1.25]");
  if (!in(c.cx_offset_px, -64, 64)) return bad(name + ".cx_offset_px", c.cx_offset_px, "[-64, 64]");
  if (!in(c.cy_offset_px, -64, 64)) return bad(name + ".cy_offset_px", c.cy_offset_px, "[-64, 64]");
  if (!in(c.k1, -0.5, 0.5)) return bad(name + ".k1", c.k1, "[-0.5, 0.5]");
  if (!in(c.k2, -0.5, 0.5)) return bad(name + ".k2", c.k2, "[-0.5, 0.5]");
  if (!in(c.k3, -0.5, 0.5)) return bad(name + ".k3", c.k3, "[-0.5, 0.5]");
  if (!in(c.p1, -0.01, 0.01)) return bad(name + ".p1", c.p1, "[-0.01, 0.01]");
  if (!in(c.p2, -0.01, 0.01)) return bad(name + ".p2", c.p2, "[-0.01, 0.01]");
  return Status::ok();
}

}  // namespace

Status validate(const RawRigConfig& c) {
  if (Status s = check_camera(c.left, "rig.left"); !s) return s;
  if (Status s = check_camera(c.right, "rig.right"); !s) return s;
  auto ang = [](double v) { return v >= -5.0 && v <= 5.0; };
  if (!ang(c.pitch_deg)) return bad("rig.pitch_deg", c.pitch_deg, "[-5, 5]");
  if (!ang(c.toe_in_deg)) return bad("rig.toe_in_deg", c.toe_in_deg, "[-5, 5]");
  if (!ang(c.roll_deg)) return bad("rig.roll_deg", c.roll_deg, "[-5, 5]");
  if (!(c.rectify_alpha == -1.0 || (c.rectify_alpha >= 0.0 && c.rectify_alpha <= 1.0)))
    return bad("rig.rectify_alpha", c.rectify_alpha, "-1 or [0, 1]");
  return Status::ok();
}

struct UnrectifiedStreetScene::Impl {
  StreetSceneConfig output;
  RawRigConfig rig;
  double f_ideal = 0;
  int canvas_w = 0, canvas_h = 0;
  double canvas_cx = 0, canvas_cy = 0;  // principal point of the canvas, pixel centres at integers
  RawCamera cam[2];
  std::unique_ptr<StreetScene> ideal;
  stereo::StereoCalibration calib;
  stereo::RectificationMaps rect;
  ImageF map_x[2], map_y[2];           // raw pixel -> ideal canvas position
  // The same maps in cv::remap's fixed-point form (cv::convertMaps, once): a remap
  // then skips the float-to-fixed conversion cv::remap does for float maps on every
  // call (~6 % of its time, measured), with the same bytes as remap_cv.
  cv::Mat fixed_xy[2], fixed_a[2];
  std::vector<std::int32_t> gt_col, gt_row;  // rectified left pixel -> canvas pixel (nearest), -1 = none
  float gt_scale = 1.0f;               // f_rect / f_ideal
  // Only the ball moves: without sensor noise, a raw frame is the static street's
  // raw frame (made once) with the raw pixels that sample the ball's rectangles
  // remapped again, and likewise the ground truth.
  bool incremental = false;
  mutable std::once_flag static_once;
  mutable ImageU8 static_raw[2];
  mutable ImageF static_gt;

  void remap_view(int view, const ImageU8& from, ImageU8& out, const PixelRect& r) const {
    const cv::Mat in(from.height(), from.width(), CV_8UC3, const_cast<std::uint8_t*>(from.data()),
                     static_cast<std::size_t>(from.stride()));
    cv::Mat dst(out.height(), out.width(), CV_8UC3, out.data(), static_cast<std::size_t>(out.stride()));
    const cv::Rect roi(r.x0, r.y0, r.x1 - r.x0, r.y1 - r.y0);
    try {
      cv::Mat d = dst(roi);
      cv::remap(in, d, fixed_xy[view](roi), fixed_a[view](roi), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                cv::Scalar::all(0));
    } catch (const cv::Exception& e) {
      throw Error(StatusCode::kInternal, std::string("unrectified scene: OpenCV remap failed: ") + e.what());
    }
  }
  void gather_gt(const ImageF& ideal_gt, ImageF& out, const PixelRect& r) const {
    const int w = output.width;
    const float* gt = ideal_gt.data();
    const std::ptrdiff_t gs = ideal_gt.stride();
    for (int y = r.y0; y < r.y1; ++y) {
      float* o = out.row(y);
      const std::int32_t* col = gt_col.data() + static_cast<std::size_t>(y) * w;
      const std::int32_t* row = gt_row.data() + static_cast<std::size_t>(y) * w;
      for (int x = r.x0; x < r.x1; ++x) {
        if (col[x] < 0) {
          o[x] = -1.0f;
          continue;
        }
        const float d = gt[row[x] * gs + col[x]];
        o[x] = d < 0.0f ? -1.0f : d * gt_scale;
      }
    }
  }
  PixelRect whole() const { return {0, 0, output.width, output.height}; }
  // The raw pixels of a view whose bilinear taps can fall in the ideal rectangle
  // r: the bounding box of r's outline (widened by the taps) mapped into the raw
  // view, plus 2 px (the map is smooth: its curvature over the 4 px steps and
  // cv::remap's 1/32 px quantisation are far below that).
  PixelRect raw_rect(int view, const PixelRect& r) const {
    double u0 = 1e30, v0 = 1e30, u1 = -1e30, v1 = -1e30;
    const double xa = r.x0 - 1.0, xb = r.x1, ya = r.y0 - 1.0, yb = r.y1;
    auto add = [&](double x, double y) {
      double u = 0, v = 0;
      if (!ideal_to_raw(view, x, y, &u, &v)) return;
      u0 = std::fmin(u0, u);
      u1 = std::fmax(u1, u);
      v0 = std::fmin(v0, v);
      v1 = std::fmax(v1, v);
    };
    const int nx = static_cast<int>(std::ceil((xb - xa) / 4.0)), ny = static_cast<int>(std::ceil((yb - ya) / 4.0));
    for (int i = 0; i <= nx; ++i) {
      const double x = xa + (xb - xa) * i / nx;
      add(x, ya);
      add(x, yb);
    }
    for (int j = 0; j <= ny; ++j) {
      const double y = ya + (yb - ya) * j / ny;
      add(xa, y);
      add(xb, y);
    }
    return clamp({static_cast<int>(std::floor(u0)) - 2, static_cast<int>(std::floor(v0)) - 2,
                  static_cast<int>(std::ceil(u1)) + 3, static_cast<int>(std::ceil(v1)) + 3});
  }
  // The rectified left pixels whose nearest ideal pixel can lie in r: the
  // rectified pair has the ideal orientation (stereoRectify undoes the opposite
  // half-rotations exactly), so rectified -> ideal is a scaling about the
  // principal points; 2 px of margin.
  PixelRect rectified_rect(const PixelRect& r) const {
    const double s = rect.focal_length_px / f_ideal;
    auto rx = [&](double x) { return (x - canvas_cx) * s + rect.cx; };
    auto ry = [&](double y) { return (y - canvas_cy) * s + rect.cy; };
    return clamp({static_cast<int>(std::floor(rx(r.x0 - 0.5))) - 2, static_cast<int>(std::floor(ry(r.y0 - 0.5))) - 2,
                  static_cast<int>(std::ceil(rx(r.x1 - 0.5))) + 3, static_cast<int>(std::ceil(ry(r.y1 - 0.5))) + 3});
  }
  PixelRect clamp(PixelRect r) const {
    r.x0 = std::max(0, std::min(r.x0, output.width));
    r.x1 = std::max(r.x0, std::min(r.x1, output.width));
    r.y0 = std::max(0, std::min(r.y0, output.height));
    r.y1 = std::max(r.y0, std::min(r.y1, output.height));
    return r;
  }
  void prepare_static() const {
    std::call_once(static_once, [&] {
      StereoFrame f;
      ideal->render_static(f);
      for (int i = 0; i < 2; ++i) {
        static_raw[i].resize(output.width, output.height, 3);
        remap_view(i, i ? f.right : f.left, static_raw[i], whole());
      }
      static_gt.resize(output.width, output.height, 1);
      gather_gt(f.ground_truth, static_gt, whole());
    });
  }

  bool raw_to_ideal(int view, double u, double v, double* x, double* y) const {
    const RawCamera& c = cam[view];
    double xn = 0, yn = 0;
    if (!c.undistort((u - c.cx) / c.f, (v - c.cy) / c.f, &xn, &yn)) return false;
    // X_ideal = Q^T X_raw.
    const Mat3& q = c.q;
    const double X = q[0] * xn + q[3] * yn + q[6];
    const double Y = q[1] * xn + q[4] * yn + q[7];
    const double Z = q[2] * xn + q[5] * yn + q[8];
    if (!(Z > 1e-9)) return false;
    *x = f_ideal * X / Z + canvas_cx;
    *y = f_ideal * Y / Z + canvas_cy;
    return true;
  }
  bool ideal_to_raw(int view, double x, double y, double* u, double* v) const {
    const RawCamera& c = cam[view];
    const double xi = (x - canvas_cx) / f_ideal, yi = (y - canvas_cy) / f_ideal;
    const Mat3& q = c.q;
    const double X = q[0] * xi + q[1] * yi + q[2];
    const double Y = q[3] * xi + q[4] * yi + q[5];
    const double Z = q[6] * xi + q[7] * yi + q[8];
    if (!(Z > 1e-9)) return false;
    double xd = 0, yd = 0;
    c.distort(X / Z, Y / Z, &xd, &yd);
    *u = c.f * xd + c.cx;
    *v = c.f * yd + c.cy;
    return true;
  }
};

UnrectifiedStreetScene::UnrectifiedStreetScene(const StreetSceneConfig& output, const RawRigConfig& rig) {
  if (Status s = validate(output); !s) throw Error(s.code(), s.message());
  if (Status s = validate(rig); !s) throw Error(s.code(), s.message());
  auto m = std::make_shared<Impl>();
  m->output = output;
  m->rig = rig;
  const int w = output.width, h = output.height;
  m->f_ideal = static_cast<float>(output.focal_length_px > 0.0f ? static_cast<double>(output.focal_length_px)
                                                                 : w / (2.0 * kTan35));
  // The raw cameras. Offsets are specified at 1280 px wide.
  const double scale = w / 1280.0;
  const RawCameraConfig* rc[2] = {&rig.left, &rig.right};
  // Half of the relative rotation on each camera, in opposite directions.
  const double vx = 0.5 * rig.pitch_deg * kDegToRad, vy = 0.5 * rig.toe_in_deg * kDegToRad,
               vz = 0.5 * rig.roll_deg * kDegToRad;
  for (int i = 0; i < 2; ++i) {
    RawCamera& c = m->cam[i];
    c.f = m->f_ideal * rc[i]->focal_scale;
    c.cx = (w - 1) * 0.5 + rc[i]->cx_offset_px * scale;
    c.cy = (h - 1) * 0.5 + rc[i]->cy_offset_px * scale;
    c.k1 = rc[i]->k1;
    c.k2 = rc[i]->k2;
    c.p1 = rc[i]->p1;
    c.p2 = rc[i]->p2;
    c.k3 = rc[i]->k3;
    c.q = i == 0 ? detail::rodrigues(-vx, -vy, -vz) : detail::rodrigues(vx, vy, vz);
  }

  // Every raw pixel's ray, relative to the canvas centre; the canvas is then made
  // just large enough (plus the bilinear taps and a margin) to hold them all.
  // The per-pixel loops below are independent per row: in parallel (OpenMP), the
  // same bytes at any thread count. They are most of the scene's set-up time
  // (about 1.2 s at 1920x1080 on one core), which delays the camera's start.
  double max_x = 0, max_y = 0;
  for (int i = 0; i < 2; ++i) {
    m->map_x[i].resize(w, h, 1);
    m->map_y[i].resize(w, h, 1);
    int bad_y = -1, bad_x = -1;
    const Impl& mm = *m;
#pragma omp parallel for schedule(static) reduction(max : max_x, max_y)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        double px = 0, py = 0;
        if (!mm.raw_to_ideal(i, x, y, &px, &py)) {
#pragma omp critical(depthcue_unrectified_bad)
          if (bad_y < 0 || y < bad_y || (y == bad_y && x < bad_x)) {
            bad_y = y;
            bad_x = x;
          }
          continue;
        }
        max_x = std::fmax(max_x, std::fabs(px));
        max_y = std::fmax(max_y, std::fabs(py));
        m->map_x[i].at(x, y) = static_cast<float>(px);
        m->map_y[i].at(x, y) = static_cast<float>(py);
      }
    if (bad_y >= 0)
      throw Error(StatusCode::kInvalidArgument,
                  std::string("rig.") + (i ? "right" : "left") +
                      ": the lens distortion is not invertible over the image (raw pixel " + std::to_string(bad_x) +
                      ", " + std::to_string(bad_y) + ")");
  }
  m->canvas_w = 2 * static_cast<int>(std::ceil(max_x + 3.0));
  m->canvas_h = 2 * static_cast<int>(std::ceil(max_y + 3.0));
  if (m->canvas_w > 8192 || m->canvas_h > 8192)
    throw Error(StatusCode::kInvalidArgument, "rig: the raw cameras see too wide a field of view (canvas " +
                                                  std::to_string(m->canvas_w) + "x" + std::to_string(m->canvas_h) +
                                                  " px, at most 8192x8192)");
  m->canvas_cx = m->canvas_w * 0.5 - 0.5;
  m->canvas_cy = m->canvas_h * 0.5 - 0.5;
  for (int i = 0; i < 2; ++i)
#pragma omp parallel for schedule(static)
    for (int y = 0; y < h; ++y) {
      float* mx = m->map_x[i].row(y);
      float* my = m->map_y[i].row(y);
      for (int x = 0; x < w; ++x) {
        // Recomputed in double (not offset in float) so the map is exact to float rounding.
        double px = 0, py = 0;
        m->raw_to_ideal(i, x, y, &px, &py);
        mx[x] = static_cast<float>(px);
        my[x] = static_cast<float>(py);
      }
    }

  try {
    for (int i = 0; i < 2; ++i) {
      const cv::Mat mx(h, w, CV_32FC1, m->map_x[i].data(), static_cast<std::size_t>(m->map_x[i].stride()) * 4);
      const cv::Mat my(h, w, CV_32FC1, m->map_y[i].data(), static_cast<std::size_t>(m->map_y[i].stride()) * 4);
      cv::convertMaps(mx, my, m->fixed_xy[i], m->fixed_a[i], CV_16SC2);
    }
  } catch (const cv::Exception& e) {
    throw Error(StatusCode::kInternal, std::string("unrectified scene: OpenCV convertMaps failed: ") + e.what());
  }

  StreetSceneConfig ic = output;
  ic.width = m->canvas_w;
  ic.height = m->canvas_h;
  ic.focal_length_px = static_cast<float>(m->f_ideal);
  ic.right_ground_truth = output.right_ground_truth;
  m->ideal = std::make_unique<StreetScene>(ic);
  m->incremental = ic.reuse_static_background && ic.noise_stddev == 0.0f;

  // The calibration that undoes the rig: X_raw_left = Q_L X, X_raw_right = Q_R (X - B e_x)
  // (X in the ideal left frame), so X_right = Q_R Q_L^T X_left - B Q_R e_x.
  stereo::StereoCalibration& cal = m->calib;
  cal.width = w;
  cal.height = h;
  stereo::CameraIntrinsics* in[2] = {&cal.left, &cal.right};
  for (int i = 0; i < 2; ++i) {
    const RawCamera& c = m->cam[i];
    in[i]->fx = in[i]->fy = c.f;
    in[i]->cx = c.cx;
    in[i]->cy = c.cy;
    in[i]->distortion = {c.k1, c.k2, c.p1, c.p2, c.k3};
  }
  cal.rotation = detail::mat3_mul(m->cam[1].q, detail::mat3_transpose(m->cam[0].q));
  const double b = output.baseline_m;
  cal.translation_m = {-b * m->cam[1].q[0], -b * m->cam[1].q[3], -b * m->cam[1].q[6]};
  cal.rectified = false;
  cal.source = "synthetic unrectified rig";
  if (Status s = stereo::compute_rectification(cal, rig.rectify_alpha, &m->rect); !s)
    throw Error(s.code(), "rig: " + s.message());

  // The ground truth's grid: rectified left pixel -> raw left position (the
  // rectification map) -> ideal canvas pixel (nearest).
  m->gt_scale = static_cast<float>(m->rect.focal_length_px / m->f_ideal);
  m->gt_col.assign(static_cast<std::size_t>(w) * h, -1);
  m->gt_row.assign(static_cast<std::size_t>(w) * h, -1);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double u = m->rect.left_x.at(x, y), v = m->rect.left_y.at(x, y);
      if (!(u >= 0.0 && u <= w - 1.0 && v >= 0.0 && v <= h - 1.0)) continue;
      double px = 0, py = 0;
      if (!m->raw_to_ideal(0, u, v, &px, &py)) continue;
      const double nx = std::floor(px + 0.5), ny = std::floor(py + 0.5);
      if (!(nx >= 0 && nx < m->canvas_w && ny >= 0 && ny < m->canvas_h)) continue;
      m->gt_col[static_cast<std::size_t>(y) * w + x] = static_cast<std::int32_t>(nx);
      m->gt_row[static_cast<std::size_t>(y) * w + x] = static_cast<std::int32_t>(ny);
    }
  impl_ = std::move(m);
}

UnrectifiedStreetScene::~UnrectifiedStreetScene() = default;

const StreetSceneConfig& UnrectifiedStreetScene::config() const { return impl_->output; }
const RawRigConfig& UnrectifiedStreetScene::rig() const { return impl_->rig; }
const StreetScene& UnrectifiedStreetScene::ideal_scene() const { return *impl_->ideal; }
double UnrectifiedStreetScene::ideal_focal_length_px() const { return impl_->f_ideal; }
const stereo::StereoCalibration& UnrectifiedStreetScene::calibration() const { return impl_->calib; }
const stereo::RectificationMaps& UnrectifiedStreetScene::rectification() const { return impl_->rect; }
CameraModel UnrectifiedStreetScene::camera_model() const { return impl_->rect.camera_model(); }
const ImageF& UnrectifiedStreetScene::map_x(int view) const { return impl_->map_x[view ? 1 : 0]; }
const ImageF& UnrectifiedStreetScene::map_y(int view) const { return impl_->map_y[view ? 1 : 0]; }

bool UnrectifiedStreetScene::raw_to_ideal(int view, double u, double v, double* x, double* y) const {
  return impl_->raw_to_ideal(view ? 1 : 0, u, v, x, y);
}
bool UnrectifiedStreetScene::ideal_to_raw(int view, double x, double y, double* u, double* v) const {
  return impl_->ideal_to_raw(view ? 1 : 0, x, y, u, v);
}

void UnrectifiedStreetScene::prepare() const {
  impl_->ideal->prepare();
  if (impl_->incremental) impl_->prepare_static();
}

void UnrectifiedStreetScene::render(std::int64_t index, UnrectifiedFrame& out) const {
  const Impl& m = *impl_;
  m.ideal->render(index, out.ideal);
  out.index = out.ideal.index;
  out.scene_time_s = out.ideal.scene_time_s;
  const int w = m.output.width, h = m.output.height;
  ImageU8* views[2] = {&out.left, &out.right};
  const ImageU8* src[2] = {&out.ideal.left, &out.ideal.right};
  if (!m.incremental) {
    for (int i = 0; i < 2; ++i) {
      views[i]->resize(w, h, 3);
      m.remap_view(i, *src[i], *views[i], m.whole());
    }
    out.ground_truth.resize(w, h, 1);
    m.gather_gt(out.ideal.ground_truth, out.ground_truth, m.whole());
    return;
  }
  m.prepare_static();
  auto copy = [](const auto& from, auto& to) {
    to.resize(from.width(), from.height(), from.channels());
    for (int y = 0; y < from.height(); ++y)
      std::memcpy(to.row(y), from.row(y),
                  sizeof(*from.row(y)) * static_cast<std::size_t>(from.width()) * from.channels());
  };
  for (int i = 0; i < 2; ++i) {
    copy(m.static_raw[i], *views[i]);
    for (const PixelRect& r : m.ideal->dynamic_region(index, i)) {
      const PixelRect raw = m.raw_rect(i, r);
      if (raw.x1 > raw.x0 && raw.y1 > raw.y0) m.remap_view(i, *src[i], *views[i], raw);
    }
  }
  copy(m.static_gt, out.ground_truth);
  for (const PixelRect& r : m.ideal->dynamic_region(index, 0)) {
    const PixelRect g = m.rectified_rect(r);
    if (g.x1 > g.x0 && g.y1 > g.y0) m.gather_gt(out.ideal.ground_truth, out.ground_truth, g);
  }
}

Status UnrectifiedStreetScene::write_calibration(const std::string& path) const {
  stereo::StereoCalibration c = impl_->calib;
  c.source = path;
  return stereo::write_opencv_calibration(path, c);
}

}  // namespace depthcue::sim
