// Stereo calibration from chessboard views (stereo_calibrator.h).
#include "depthcue/calib/stereo_calibrator.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace depthcue::calib {
namespace {

std::string num(double v, int digits = 2) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

Status bad(const std::string& field, const std::string& what) {
  return {StatusCode::kInvalidArgument, field + what};
}

cv::Mat grey_of(ImageView<const std::uint8_t> v) {
  cv::Mat m(v.height, v.width, CV_8UC(v.channels), const_cast<std::uint8_t*>(v.data),
            static_cast<std::size_t>(v.stride));
  cv::Mat g;
  if (v.channels == 3)
    cv::cvtColor(m, g, cv::COLOR_RGB2GRAY);
  else
    g = m.clone();
  return g;
}

// Mean corner displacement between two detections of the board, over its
// diagonal in the picture; the board may come out turned by 180 degrees (the
// detector's order reversed), so the smaller of both orders.
double pose_change(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b) {
  if (a.size() != b.size() || a.empty()) return 1.0;
  double direct = 0, reversed = 0;
  const std::size_t n = a.size();
  for (std::size_t i = 0; i < n; ++i) {
    direct += cv::norm(a[i] - b[i]);
    reversed += cv::norm(a[i] - b[n - 1 - i]);
  }
  const cv::Rect box = cv::boundingRect(a);
  const double diag = std::max(1.0, std::hypot(box.width, box.height));
  return std::min(direct, reversed) / n / diag;
}

std::vector<float> flat(const std::vector<cv::Point2f>& p) {
  std::vector<float> out;
  out.reserve(p.size() * 2);
  for (const auto& q : p) {
    out.push_back(q.x);
    out.push_back(q.y);
  }
  return out;
}

void to_mats(const stereo::StereoCalibration& c, cv::Mat* k1, cv::Mat* d1, cv::Mat* k2, cv::Mat* d2, cv::Mat* r,
             cv::Mat* t) {
  auto k = [](const stereo::CameraIntrinsics& i) {
    return cv::Mat(cv::Matx33d(i.fx, 0, i.cx, 0, i.fy, i.cy, 0, 0, 1));
  };
  auto d = [](const stereo::CameraIntrinsics& i) {
    return i.distortion.empty() ? cv::Mat::zeros(1, 5, CV_64F) : cv::Mat(i.distortion, true).reshape(1, 1);
  };
  *k1 = k(c.left);
  *k2 = k(c.right);
  *d1 = d(c.left);
  *d2 = d(c.right);
  *r = cv::Mat(3, 3, CV_64F, const_cast<double*>(c.rotation.data())).clone();
  *t = cv::Mat(3, 1, CV_64F, const_cast<double*>(c.translation_m.data())).clone();
}

}  // namespace

const char* to_string(ViewVerdict v) {
  switch (v) {
    case ViewVerdict::kAccepted: return "accepted";
    case ViewVerdict::kNoBoard: return "no board";
    case ViewVerdict::kBlurred: return "blurred";
    case ViewVerdict::kDuplicate: return "duplicate";
  }
  return "unknown";
}

Status validate(const BoardSpec& b) {
  if (b.inner_cols < 3 || b.inner_cols > 30)
    return bad("board.inner_cols", " = " + std::to_string(b.inner_cols) + " is out of range [3, 30]");
  if (b.inner_rows < 3 || b.inner_rows > 30)
    return bad("board.inner_rows", " = " + std::to_string(b.inner_rows) + " is out of range [3, 30]");
  if (b.inner_rows == b.inner_cols)
    return bad("board.inner_rows", " = inner_cols: a square board's orientation is ambiguous (use e.g. 9 x 6)");
  if (!(b.square_m > 0 && b.square_m <= 1))
    return bad("board.square_m", " = " + num(b.square_m, 4) + " is out of range (0, 1] m");
  return Status::ok();
}

Status validate(const CalibratorOptions& o) {
  if (!(o.max_edge_width_px > 0 && o.max_edge_width_px <= 100))
    return bad("options.max_edge_width_px", " = " + num(o.max_edge_width_px) + " is out of range (0, 100] px");
  if (!(o.min_pose_change >= 0 && o.min_pose_change <= 1))
    return bad("options.min_pose_change", " = " + num(o.min_pose_change, 3) + " is out of range [0, 1]");
  if (o.min_views < 3 || o.min_views > 1000)
    return bad("options.min_views", " = " + std::to_string(o.min_views) + " is out of range [3, 1000]");
  if (o.grid_cols < 1 || o.grid_cols > 64)
    return bad("options.grid_cols", " = " + std::to_string(o.grid_cols) + " is out of range [1, 64]");
  if (o.grid_rows < 1 || o.grid_rows > 64)
    return bad("options.grid_rows", " = " + std::to_string(o.grid_rows) + " is out of range [1, 64]");
  return Status::ok();
}

struct StereoCalibrator::Impl {
  BoardSpec board;
  CalibratorOptions options;
  int width = 0, height = 0;
  std::vector<std::vector<cv::Point2f>> left, right;
  std::vector<std::vector<float>> left_flat, right_flat;
};

StereoCalibrator::StereoCalibrator() : impl_(std::make_unique<Impl>()) {}
StereoCalibrator::~StereoCalibrator() = default;

std::unique_ptr<StereoCalibrator> StereoCalibrator::create(const BoardSpec& board, const CalibratorOptions& options,
                                                           int width, int height, Status* status) {
  Status s = validate(board);
  if (s.is_ok()) s = validate(options);
  if (s.is_ok() && (width < 16 || width > 32768)) s = bad("width", " = " + std::to_string(width) + " is out of range [16, 32768] px");
  if (s.is_ok() && (height < 16 || height > 32768))
    s = bad("height", " = " + std::to_string(height) + " is out of range [16, 32768] px");
  if (status) *status = s;
  if (!s.is_ok()) return nullptr;
  std::unique_ptr<StereoCalibrator> c(new StereoCalibrator());
  c->impl_->board = board;
  c->impl_->options = options;
  c->impl_->width = width;
  c->impl_->height = height;
  return c;
}

int StereoCalibrator::views() const { return static_cast<int>(impl_->left.size()); }
const BoardSpec& StereoCalibrator::board() const { return impl_->board; }
const CalibratorOptions& StereoCalibrator::options() const { return impl_->options; }
const std::vector<float>& StereoCalibrator::left_corners(int view) const { return impl_->left_flat.at(view); }
const std::vector<float>& StereoCalibrator::right_corners(int view) const { return impl_->right_flat.at(view); }

Status StereoCalibrator::add_view(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right,
                                  ViewResult* result) {
  const Impl& m = *impl_;
  for (int i = 0; i < 2; ++i) {
    const auto& v = i == 0 ? left : right;
    const char* name = i == 0 ? "left" : "right";
    if (v.width != m.width || v.height != m.height)
      return bad(name, " image is " + std::to_string(v.width) + "x" + std::to_string(v.height) +
                           ", the calibration is for " + std::to_string(m.width) + "x" + std::to_string(m.height));
    if (v.channels != 1 && v.channels != 3)
      return bad(name, " image has " + std::to_string(v.channels) + " channels (1 or 3)");
    if (v.data == nullptr) return bad(name, " image is empty");
  }
  ViewResult r;
  const cv::Size pattern(m.board.inner_cols, m.board.inner_rows);
  std::vector<cv::Point2f> corners[2];
  const char* names[2] = {"left", "right"};
  for (int i = 0; i < 2; ++i) {
    cv::Mat g = grey_of(i == 0 ? left : right);
    if (!cv::findChessboardCornersSB(g, pattern, corners[i], cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY)) {
      r.verdict = ViewVerdict::kNoBoard;
      r.reason = std::string("no board: the whole ") + std::to_string(m.board.inner_cols) + "x" +
                 std::to_string(m.board.inner_rows) + " chessboard is not found in the " + names[i] + " image";
      *result = r;
      return Status::ok();
    }
    r.edge_width_px[i] = cv::estimateChessboardSharpness(g, pattern, corners[i])[0];
  }
  // Both images' corners in the same order (the detector may start at either end).
  {
    const cv::Point2f dl = corners[0].back() - corners[0].front(), dr = corners[1].back() - corners[1].front();
    if (dl.dot(dr) < 0) std::reverse(corners[1].begin(), corners[1].end());
  }
  for (int i = 0; i < 2; ++i)
    if (!(r.edge_width_px[i] <= m.options.max_edge_width_px)) {
      r.verdict = ViewVerdict::kBlurred;
      r.reason = "blurred: the board's edges are " + num(r.edge_width_px[i], 1) + " px wide in the " + names[i] +
                 " image (at most " + num(m.options.max_edge_width_px, 1) + "): hold it still";
      *result = r;
      return Status::ok();
    }
  r.pose_change = 1.0;
  int nearest = -1;
  for (std::size_t k = 0; k < m.left.size(); ++k) {
    const double c = pose_change(corners[0], m.left[k]);
    if (c < r.pose_change) {
      r.pose_change = c;
      nearest = static_cast<int>(k);
    }
  }
  if (nearest >= 0 && r.pose_change < m.options.min_pose_change) {
    r.verdict = ViewVerdict::kDuplicate;
    r.reason = "duplicate: the board moved by " + num(100 * r.pose_change, 1) + " % of its size since view " +
               std::to_string(nearest + 1) + " (at least " + num(100 * m.options.min_pose_change, 0) +
               " %): move or tilt it";
    *result = r;
    return Status::ok();
  }
  r.verdict = ViewVerdict::kAccepted;
  r.index = static_cast<int>(m.left.size());
  r.reason = "accepted: view " + std::to_string(r.index + 1);
  impl_->left.push_back(corners[0]);
  impl_->right.push_back(corners[1]);
  impl_->left_flat.push_back(flat(corners[0]));
  impl_->right_flat.push_back(flat(corners[1]));
  *result = r;
  return Status::ok();
}

Status StereoCalibrator::add_side_by_side(ImageView<const std::uint8_t> pair, ViewResult* result) {
  const Impl& m = *impl_;
  if (pair.width != 2 * m.width || pair.height != m.height)
    return bad("pair", " image is " + std::to_string(pair.width) + "x" + std::to_string(pair.height) +
                           ", the calibration's raw pair is " + std::to_string(2 * m.width) + "x" +
                           std::to_string(m.height) + " (left and right side by side)");
  const ImageView<const std::uint8_t> left(pair.data, m.width, m.height, pair.channels, pair.stride);
  const ImageView<const std::uint8_t> right(pair.data + static_cast<std::ptrdiff_t>(m.width) * pair.channels, m.width,
                                            m.height, pair.channels, pair.stride);
  return add_view(left, right, result);
}

std::string summary(const CalibrationResult& r) {
  return "RMS " + num(r.rms_px, 3) + " px, rectified epipolar error " + num(r.epipolar_rms_px, 3) + " px RMS (max " +
         num(r.epipolar_max_px, 2) + "), f " + num(r.calibration.left.fx, 1) + " / " + num(r.calibration.right.fx, 1) +
         " px, baseline " + num(r.calibration.baseline_m(), 4) + " m, " + std::to_string(r.views) + " views";
}

Coverage StereoCalibrator::coverage() const {
  const Impl& m = *impl_;
  Coverage c;
  c.cols = m.options.grid_cols;
  c.rows = m.options.grid_rows;
  c.left.assign(static_cast<std::size_t>(c.cols) * c.rows, 0);
  c.right = c.left;
  auto count = [&](const std::vector<std::vector<cv::Point2f>>& views, std::vector<int>* cells) {
    for (const auto& v : views)
      for (const auto& p : v) {
        const int cx = std::clamp(static_cast<int>(p.x * c.cols / m.width), 0, c.cols - 1);
        const int cy = std::clamp(static_cast<int>(p.y * c.rows / m.height), 0, c.rows - 1);
        ++(*cells)[static_cast<std::size_t>(cy) * c.cols + cx];
      }
    return static_cast<double>(std::count_if(cells->begin(), cells->end(), [](int n) { return n > 0; })) /
           static_cast<double>(cells->size());
  };
  c.left_fraction = count(m.left, &c.left);
  c.right_fraction = count(m.right, &c.right);
  return c;
}

Status rectified_epipolar_error(const stereo::StereoCalibration& calibration, const std::vector<float>& left_xy,
                                const std::vector<float>& right_xy, double* rms_px, double* max_px) {
  if (left_xy.size() != right_xy.size() || left_xy.size() % 2 != 0)
    return bad("right_xy", " has " + std::to_string(right_xy.size()) + " values, left_xy " +
                               std::to_string(left_xy.size()) + " (x, y pairs, as many)");
  if (Status s = stereo::validate(calibration); !s.is_ok()) return s;
  try {
    cv::Mat k1, d1, k2, d2, r, t, r1, r2, p1, p2, q;
    to_mats(calibration, &k1, &d1, &k2, &d2, &r, &t);
    cv::stereoRectify(k1, d1, k2, d2, cv::Size(calibration.width, calibration.height), r, t, r1, r2, p1, p2, q,
                      cv::CALIB_ZERO_DISPARITY, 0.0);
    const int n = static_cast<int>(left_xy.size() / 2);
    double sum = 0, worst = 0;
    if (n > 0) {
      cv::Mat l(n, 1, CV_32FC2, const_cast<float*>(left_xy.data())), rr(n, 1, CV_32FC2, const_cast<float*>(right_xy.data()));
      std::vector<cv::Point2f> lu, ru;
      cv::undistortPoints(l, lu, k1, d1, r1, p1);
      cv::undistortPoints(rr, ru, k2, d2, r2, p2);
      for (int i = 0; i < n; ++i) {
        const double e = std::fabs(static_cast<double>(lu[i].y) - ru[i].y);
        sum += e * e;
        worst = std::max(worst, e);
      }
    }
    *rms_px = n > 0 ? std::sqrt(sum / n) : 0.0;
    *max_px = worst;
  } catch (const cv::Exception& e) {
    return {StatusCode::kInternal, std::string("rectification failed: ") + e.what()};
  }
  return Status::ok();
}

Status StereoCalibrator::calibrate(CalibrationResult* out) const {
  const Impl& m = *impl_;
  const int n = views();
  if (n < m.options.min_views)
    return {StatusCode::kFailedPrecondition, std::to_string(n) + (n == 1 ? " view" : " views") +
                                                 " accepted, calibration needs " + std::to_string(m.options.min_views)};
  std::vector<cv::Point3f> board;
  for (int j = 0; j < m.board.inner_rows; ++j)
    for (int i = 0; i < m.board.inner_cols; ++i)
      board.emplace_back(static_cast<float>(i * m.board.square_m), static_cast<float>(j * m.board.square_m), 0.0f);
  const std::vector<std::vector<cv::Point3f>> objects(static_cast<std::size_t>(n), board);
  const cv::Size size(m.width, m.height);
  const int dist_flags = m.options.estimate_k3 ? 0 : cv::CALIB_FIX_K3;
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-9);
  CalibrationResult res;
  try {
    // Each camera alone first, then both with R and T, every parameter refined.
    cv::Mat k1, d1, k2, d2, r, t, e, f;
    std::vector<cv::Mat> rv, tv;
    cv::calibrateCamera(objects, m.left, size, k1, d1, rv, tv, dist_flags, criteria);
    cv::calibrateCamera(objects, m.right, size, k2, d2, rv, tv, dist_flags, criteria);
    res.rms_px = cv::stereoCalibrate(objects, m.left, m.right, k1, d1, k2, d2, size, r, t, e, f,
                                     cv::CALIB_USE_INTRINSIC_GUESS | dist_flags, criteria);
    stereo::StereoCalibration& c = res.calibration;
    c.width = m.width;
    c.height = m.height;
    auto intr = [](const cv::Mat& k, const cv::Mat& d, stereo::CameraIntrinsics* i) {
      i->fx = k.at<double>(0, 0);
      i->fy = k.at<double>(1, 1);
      i->cx = k.at<double>(0, 2);
      i->cy = k.at<double>(1, 2);
      cv::Mat dd = d.reshape(1, 1);
      i->distortion.assign(dd.ptr<double>(), dd.ptr<double>() + std::min(5, dd.cols));
    };
    intr(k1, d1, &c.left);
    intr(k2, d2, &c.right);
    for (int i = 0; i < 9; ++i) c.rotation[i] = r.at<double>(i / 3, i % 3);
    for (int i = 0; i < 3; ++i) c.translation_m[i] = t.at<double>(i);
    c.rectified = false;
    c.source = "calibrated from " + std::to_string(n) + " chessboard views (RMS " + num(res.rms_px, 3) + " px)";
    cv::Mat r1, r2, p1, p2, q;
    cv::stereoRectify(k1, d1, k2, d2, size, r, t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, 0.0);
    res.rectified_focal_length_px = p1.at<double>(0, 0);
  } catch (const cv::Exception& ex) {
    return {StatusCode::kInternal, std::string("stereo calibration failed: ") + ex.what()};
  }
  if (Status s = stereo::validate(res.calibration); !s.is_ok())
    return {StatusCode::kInternal, "stereo calibration gave an invalid result: " + s.message()};
  std::vector<float> all_l, all_r;
  for (int k = 0; k < n; ++k) {
    all_l.insert(all_l.end(), m.left_flat[k].begin(), m.left_flat[k].end());
    all_r.insert(all_r.end(), m.right_flat[k].begin(), m.right_flat[k].end());
  }
  if (Status s = rectified_epipolar_error(res.calibration, all_l, all_r, &res.epipolar_rms_px, &res.epipolar_max_px);
      !s.is_ok())
    return s;
  res.views = n;
  *out = std::move(res);
  return Status::ok();
}

}  // namespace depthcue::calib
