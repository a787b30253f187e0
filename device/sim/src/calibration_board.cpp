// A chessboard traced through the unrectified rig's raw camera models
// (calibration_board.h).
#include "depthcue/sim/calibration_board.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "det_math.h"

namespace depthcue::sim {
namespace {

using detail::Mat3;
using Vec3 = std::array<double, 3>;

// The board's plane and the rig's ideal geometry, for tracing rays.
struct Geometry {
  Mat3 r{};     // board -> camera
  Vec3 t{};     // board centre, ideal left camera frame
  double f = 0, ccx = 0, ccy = 0, baseline = 0;
  double half_w = 0, half_h = 0;  // the board's outline (border included), metres from its centre
  double square = 0;
  int cols = 0, rows = 0;

  Geometry(const UnrectifiedStreetScene& scene, const ChessboardConfig& b, const BoardPose& p) {
    r = detail::rodrigues(p.rx, p.ry, p.rz);
    t = {p.tx, p.ty, p.tz};
    f = scene.ideal_focal_length_px();
    const StereoCamera cam = scene.ideal_scene().camera();
    ccx = cam.cx_px - 0.5;  // pixel-edge -> pixel-centre coordinates
    ccy = cam.cy_px - 0.5;
    baseline = scene.config().baseline_m;
    square = b.square_m;
    cols = b.inner_cols;
    rows = b.inner_rows;
    half_w = ((cols + 1) * 0.5 + b.border_squares) * square;
    half_h = ((rows + 1) * 0.5 + b.border_squares) * square;
  }
  Vec3 centre(int view) const { return {view ? baseline : 0.0, 0.0, 0.0}; }
  // A board point (s, t) in the ideal camera frame of view `view`.
  Vec3 to_camera(double s, double u, int view) const {
    const Vec3 c = centre(view);
    return {r[0] * s + r[1] * u + t[0] - c[0], r[3] * s + r[4] * u + t[1] - c[1], r[6] * s + r[7] * u + t[2] - c[2]};
  }
  // Board point -> raw pixel of `view`.
  bool project(const UnrectifiedStreetScene& scene, double s, double u, int view, double* x, double* y) const {
    const Vec3 p = to_camera(s, u, view);
    if (!(p[2] > 1e-6)) return false;
    return scene.ideal_to_raw(view, f * p[0] / p[2] + ccx, f * p[1] / p[2] + ccy, x, y);
  }
  // Raw pixel of `view` -> board point; false if its ray misses the plane.
  bool trace(const UnrectifiedStreetScene& scene, double x, double y, int view, double* s, double* u) const {
    double ix = 0, iy = 0;
    if (!scene.raw_to_ideal(view, x, y, &ix, &iy)) return false;
    const Vec3 d{(ix - ccx) / f, (iy - ccy) / f, 1.0};
    const Vec3 n{r[2], r[5], r[8]};
    const Vec3 c = centre(view);
    const double nd = n[0] * d[0] + n[1] * d[1] + n[2] * d[2];
    if (!(std::fabs(nd) > 1e-12)) return false;
    const double lambda = (n[0] * (t[0] - c[0]) + n[1] * (t[1] - c[1]) + n[2] * (t[2] - c[2])) / nd;
    if (!(lambda > 0)) return false;
    const Vec3 q{c[0] + lambda * d[0] - t[0], c[1] + lambda * d[1] - t[1], c[2] + lambda * d[2] - t[2]};
    *s = r[0] * q[0] + r[3] * q[1] + r[6] * q[2];
    *u = r[1] * q[0] + r[4] * q[1] + r[7] * q[2];
    return true;
  }
  // The outline (border included), 32 points per edge: distortion bends its image.
  template <typename F>
  bool for_outline(F&& f_point) const {
    constexpr int kPerEdge = 32;
    for (int e = 0; e < 4; ++e)
      for (int i = 0; i < kPerEdge; ++i) {
        const double a = -1.0 + 2.0 * i / kPerEdge;
        const double s = e == 0 ? a * half_w : e == 1 ? half_w : e == 2 ? -a * half_w : -half_w;
        const double u = e == 0 ? -half_h : e == 1 ? a * half_h : e == 2 ? half_h : -a * half_h;
        if (!f_point(s, u)) return false;
      }
    return true;
  }
  // Shade of board point (s, u), 0..255; < 0 outside the board.
  double shade(double s, double u, double light) const {
    if (!(std::fabs(s) <= half_w && std::fabs(u) <= half_h)) return -1.0;
    const int a = static_cast<int>(std::floor(s / square + (cols + 1) * 0.5));
    const int b = static_cast<int>(std::floor(u / square + (rows + 1) * 0.5));
    const bool in_squares = a >= 0 && a <= cols && b >= 0 && b <= rows;
    const bool black = in_squares && ((a + b) % 2 == 0);
    return (black ? 25.0 : 225.0) * light;
  }
};

// The board's bounding box in `view` (inclusive pixel range), false if some of
// it is outside [margin, size - 1 - margin].
bool board_box(const UnrectifiedStreetScene& scene, const Geometry& g, int view, double margin, int* x0, int* y0,
               int* x1, int* y1) {
  const int w = scene.config().width, h = scene.config().height;
  double lo_x = std::numeric_limits<double>::max(), lo_y = lo_x, hi_x = -lo_x, hi_y = -lo_x;
  const bool ok = g.for_outline([&](double s, double u) {
    double x = 0, y = 0;
    if (!g.project(scene, s, u, view, &x, &y)) return false;
    lo_x = std::min(lo_x, x);
    lo_y = std::min(lo_y, y);
    hi_x = std::max(hi_x, x);
    hi_y = std::max(hi_y, y);
    return true;
  });
  if (!ok || lo_x < margin || lo_y < margin || hi_x > w - 1 - margin || hi_y > h - 1 - margin) return false;
  *x0 = std::max(0, static_cast<int>(std::floor(lo_x)) - 2);
  *y0 = std::max(0, static_cast<int>(std::floor(lo_y)) - 2);
  *x1 = std::min(w - 1, static_cast<int>(std::ceil(hi_x)) + 2);
  *y1 = std::min(h - 1, static_cast<int>(std::ceil(hi_y)) + 2);
  return true;
}

void draw_view(const UnrectifiedStreetScene& scene, const Geometry& g, int view, int x0, int y0, int x1, int y1,
               double blur_px, ImageU8* img) {
  const int bw = x1 - x0 + 1, bh = y1 - y0 + 1;
  // Board coordinates of every pixel corner of the box (NaN: the ray misses).
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> cs(static_cast<std::size_t>(bw + 1) * (bh + 1), nan), cu(cs.size(), nan);
#pragma omp parallel for schedule(static)
  for (int j = 0; j <= bh; ++j)
    for (int i = 0; i <= bw; ++i) {
      double s = 0, u = 0;
      if (g.trace(scene, x0 + i - 0.5, y0 + j - 0.5, view, &s, &u)) {
        cs[static_cast<std::size_t>(j) * (bw + 1) + i] = s;
        cu[static_cast<std::size_t>(j) * (bw + 1) + i] = u;
      }
    }
  // A board tilted away from the light is darker (Lambert on its normal's z).
  const double light = 0.75 + 0.25 * std::fabs(g.r[8]);
  const int ch = img->channels();
  constexpr int kSub = 4;
#pragma omp parallel for schedule(static)
  for (int j = 0; j < bh; ++j)
    for (int i = 0; i < bw; ++i) {
      const std::size_t k00 = static_cast<std::size_t>(j) * (bw + 1) + i, k10 = k00 + 1, k01 = k00 + bw + 1,
                        k11 = k01 + 1;
      if (std::isnan(cs[k00]) || std::isnan(cs[k10]) || std::isnan(cs[k01]) || std::isnan(cs[k11])) continue;
      double board_sum = 0;
      int board_n = 0;
      for (int b = 0; b < kSub; ++b)
        for (int a = 0; a < kSub; ++a) {
          const double fa = (a + 0.5) / kSub, fb = (b + 0.5) / kSub;
          const double s = (1 - fb) * ((1 - fa) * cs[k00] + fa * cs[k10]) + fb * ((1 - fa) * cs[k01] + fa * cs[k11]);
          const double u = (1 - fb) * ((1 - fa) * cu[k00] + fa * cu[k10]) + fb * ((1 - fa) * cu[k01] + fa * cu[k11]);
          const double v = g.shade(s, u, light);
          if (v >= 0) {
            board_sum += v;
            ++board_n;
          }
        }
      if (board_n == 0) continue;
      const double cover = static_cast<double>(board_n) / (kSub * kSub);
      const double board_mean = board_sum / board_n;
      std::uint8_t* px = &img->at(x0 + i, y0 + j);
      for (int c = 0; c < ch; ++c) {
        const double v = cover * board_mean + (1.0 - cover) * px[c];
        px[c] = static_cast<std::uint8_t>(std::clamp(std::floor(v + 0.5), 0.0, 255.0));
      }
    }
  if (blur_px > 0) {
    const int pad = static_cast<int>(std::ceil(3.0 * blur_px)) + 1;
    const int rx0 = std::max(0, x0 - pad), ry0 = std::max(0, y0 - pad);
    const int rx1 = std::min(img->width() - 1, x1 + pad), ry1 = std::min(img->height() - 1, y1 + pad);
    cv::Mat whole(img->height(), img->width(), CV_8UC(ch), img->row(0), static_cast<std::size_t>(img->stride()));
    cv::Mat roi = whole(cv::Rect(rx0, ry0, rx1 - rx0 + 1, ry1 - ry0 + 1));
    cv::Mat blurred;
    cv::GaussianBlur(roi, blurred, cv::Size(0, 0), blur_px);
    blurred.copyTo(roi);
  }
}

}  // namespace

Status validate(const ChessboardConfig& c) {
  auto bad = [](const std::string& field, const std::string& what) {
    return Status{StatusCode::kInvalidArgument, "board." + field + what};
  };
  if (c.inner_cols < 3 || c.inner_cols > 30)
    return bad("inner_cols", " = " + std::to_string(c.inner_cols) + " is out of range [3, 30]");
  if (c.inner_rows < 3 || c.inner_rows > 30)
    return bad("inner_rows", " = " + std::to_string(c.inner_rows) + " is out of range [3, 30]");
  if (c.inner_rows == c.inner_cols)
    return bad("inner_rows", " equals inner_cols: a square board has no single orientation");
  if (!(c.square_m > 0 && c.square_m <= 1)) return bad("square_m", " = " + std::to_string(c.square_m) + " is out of range (0, 1]");
  if (!(c.border_squares >= 0.5 && c.border_squares <= 4))
    return bad("border_squares", " = " + std::to_string(c.border_squares) + " is out of range [0.5, 4]");
  return Status::ok();
}

Status validate(const BoardSequence& s) {
  auto bad = [](const std::string& field, const std::string& what) {
    return Status{StatusCode::kInvalidArgument, "board_sequence." + field + what};
  };
  if (s.poses < 2 || s.poses > 256) return bad("poses", " = " + std::to_string(s.poses) + " is out of range [2, 256]");
  if (s.hold_frames < 1 || s.hold_frames > 10000)
    return bad("hold_frames", " = " + std::to_string(s.hold_frames) + " is out of range [1, 10000]");
  if (s.move_frames < 0 || s.move_frames > 10000)
    return bad("move_frames", " = " + std::to_string(s.move_frames) + " is out of range [0, 10000]");
  if (!(s.move_blur_px >= 0 && s.move_blur_px <= 20))
    return bad("move_blur_px", " = " + std::to_string(s.move_blur_px) + " is out of range [0, 20]");
  return Status::ok();
}

bool draw_calibration_board(const UnrectifiedStreetScene& scene, const ChessboardConfig& board, const BoardPose& pose,
                            double blur_px, UnrectifiedFrame* frame) {
  const Geometry g(scene, board, pose);
  int box[2][4];
  for (int v = 0; v < 2; ++v)
    if (!board_box(scene, g, v, 0.0, &box[v][0], &box[v][1], &box[v][2], &box[v][3])) return false;
  draw_view(scene, g, 0, box[0][0], box[0][1], box[0][2], box[0][3], blur_px, &frame->left);
  draw_view(scene, g, 1, box[1][0], box[1][1], box[1][2], box[1][3], blur_px, &frame->right);
  return true;
}

bool project_board_corners(const UnrectifiedStreetScene& scene, const ChessboardConfig& board, const BoardPose& pose,
                           int view, std::vector<double>* xy) {
  const Geometry g(scene, board, pose);
  xy->clear();
  for (int j = 0; j < board.inner_rows; ++j)
    for (int i = 0; i < board.inner_cols; ++i) {
      double x = 0, y = 0;
      if (!g.project(scene, (i - (board.inner_cols - 1) * 0.5) * board.square_m,
                     (j - (board.inner_rows - 1) * 0.5) * board.square_m, view ? 1 : 0, &x, &y))
        return false;
      xy->push_back(x);
      xy->push_back(y);
    }
  return true;
}

std::vector<BoardPose> calibration_poses(const UnrectifiedStreetScene& scene, const ChessboardConfig& board,
                                         int count) {
  const double f = scene.ideal_focal_length_px();
  const double width = scene.config().width;
  const double board_w = (board.inner_cols + 1 + 2 * board.border_squares) * board.square_m;
  constexpr double kDeg = detail::kPi / 180.0;
  // A 4 x 3 grid of places, visited in an order that alternates sides.
  static constexpr int kPlaceCount = 12;
  static constexpr double kPlaces[kPlaceCount][2] = {
      {-1.0 / 3, 0}, {-1, -1}, {1, 1},  {1, -1}, {-1, 1}, {1.0 / 3, -1},
      {-1, 0},       {-1.0 / 3, 1}, {1, 0}, {1.0 / 3, 0}, {-1.0 / 3, -1}, {1.0 / 3, 1}};
  std::vector<BoardPose> poses;
  for (int k = 0; k < count; ++k) {
    // Near (the board spans 45 % of the width) and far (32 %), alternately, and
    // the other one at each place on the next round of places.
    const double span = ((k + k / 12) % 2 == 0) ? 0.45 : 0.32;
    const double z = f * board_w / (span * width);
    // Tilts of 20-35 degrees in directions spread by the golden angle, a small roll.
    const double dir = k * 2.399963229728653;
    const double tilt = ((k % 3 == 0) ? 20.0 : 35.0) * kDeg;
    double sd = 0, cd = 0, sr = 0, cr = 0;
    detail::det_sincos(dir, sd, cd);
    detail::det_sincos(k * 1.3, sr, cr);
    const Mat3 rx = detail::rodrigues(tilt * cd, 0, 0), ry = detail::rodrigues(0, tilt * sd, 0),
               rz = detail::rodrigues(0, 0, 10.0 * kDeg * sr);
    const Mat3 r = detail::mat3_mul(rz, detail::mat3_mul(ry, rx));
    cv::Matx33d m(r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]);
    cv::Vec3d rv;
    cv::Rodrigues(m, rv);
    BoardPose p;
    p.rx = rv[0];
    p.ry = rv[1];
    p.rz = rv[2];
    // Towards the place, as far as the board stays inside both views (with a
    // few pixels to spare); at the image's centre if even that fails.
    const double* place = kPlaces[k % kPlaceCount];
    const double reach_x = 0.5 * (1.0 - span) * width / f * z, reach_y = reach_x * scene.config().height / width;
    bool placed = false;
    for (double scale = 1.0; scale > 0.0 && !placed; scale -= 0.05) {
      p.tx = place[0] * reach_x * scale - 0.5 * scene.config().baseline_m;  // between the two cameras
      p.ty = place[1] * reach_y * scale;
      p.tz = z;
      const Geometry g(scene, board, p);
      int b[4];
      placed = board_box(scene, g, 0, 4.0, &b[0], &b[1], &b[2], &b[3]) &&
               board_box(scene, g, 1, 4.0, &b[0], &b[1], &b[2], &b[3]);
    }
    if (!placed) {
      p.tx = -0.5 * scene.config().baseline_m;
      p.ty = 0;
    }
    poses.push_back(p);
  }
  return poses;
}

void board_in_frame(const BoardSequence& seq, const std::vector<BoardPose>& poses, std::int64_t index,
                    BoardPose* pose, double* blur_px, bool* still) {
  const int n = static_cast<int>(poses.size());
  const std::int64_t period = seq.hold_frames + seq.move_frames;
  const std::int64_t i = ((index % (period * n)) + period * n) % (period * n);
  const int k = static_cast<int>(i / period);
  const std::int64_t r = i % period;
  if (r < seq.hold_frames) {
    *pose = poses[k];
    *blur_px = 0;
    *still = true;
    return;
  }
  const BoardPose& a = poses[k];
  const BoardPose& b = poses[(k + 1) % n];
  const double t = static_cast<double>(r - seq.hold_frames + 1) / (seq.move_frames + 1);
  pose->rx = a.rx + t * (b.rx - a.rx);
  pose->ry = a.ry + t * (b.ry - a.ry);
  pose->rz = a.rz + t * (b.rz - a.rz);
  pose->tx = a.tx + t * (b.tx - a.tx);
  pose->ty = a.ty + t * (b.ty - a.ty);
  pose->tz = a.tz + t * (b.tz - a.tz);
  *blur_px = seq.move_blur_px;
  *still = false;
}

}  // namespace depthcue::sim
