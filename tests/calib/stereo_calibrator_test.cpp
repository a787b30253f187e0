// Field calibration on the unrectified synthetic rig: a chessboard at varied
// poses, rendered through the rig's raw camera models, and what the calibrator
// recovers of the rig's true intrinsics and extrinsics (docs/FIELD.md).
#include "depthcue/calib/stereo_calibrator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "depthcue/sim/calibration_board.h"
#include "depthcue/sim/unrectified_scene.h"
#include "depthcue/stereo/rectification_cv.h"
#include "depthcue/stereo/stereo_matcher.h"
#include "unrectified_helpers.h"

namespace depthcue::calib {
namespace {

using sim::test_unrectified::bad_rate;
using sim::test_unrectified::nonoccluded;
using sim::test_unrectified::rectify;

// Moderate size keeps the test quick; the board's squares are 17-24 px here.
constexpr int kWidth = 640, kHeight = 360;
// 20 views put both focal lengths within 0.06 % (14 gave 0.24 %: margin for
// the 0.5 % bound on another platform's OpenCV).
constexpr int kViews = 20;

sim::StreetSceneConfig scene_config() {
  sim::StreetSceneConfig c;
  c.width = kWidth;
  c.height = kHeight;
  return c;
}

BoardSpec spec_of(const sim::ChessboardConfig& b) {
  BoardSpec s;
  s.inner_cols = b.inner_cols;
  s.inner_rows = b.inner_rows;
  s.square_m = b.square_m;
  return s;
}

// The ground truth of frame `f` on the rectified left grid of `maps` (any
// calibration's): each rectified pixel's raw left position, the ideal pixel its
// ray shows (nearest), that pixel's disparity scaled to the rectified focal
// length. The images' geometry is the true rig's, so this is the disparity a
// matcher should find in the pair rectified with `maps`; -1 where none.
ImageF ground_truth_on(const sim::UnrectifiedStreetScene& scene, const sim::UnrectifiedFrame& f,
                       const stereo::RectificationMaps& maps) {
  const int w = maps.width, h = maps.height;
  const ImageF& ideal = f.ideal.ground_truth;
  const float scale = static_cast<float>(maps.focal_length_px / scene.ideal_focal_length_px());
  ImageF gt(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      gt.at(x, y) = -1.0f;
      const double u = maps.left_x.at(x, y), v = maps.left_y.at(x, y);
      if (!(u >= 0.0 && u <= w - 1.0 && v >= 0.0 && v <= h - 1.0)) continue;
      double px = 0, py = 0;
      if (!scene.raw_to_ideal(0, u, v, &px, &py)) continue;
      const int nx = static_cast<int>(std::floor(px + 0.5)), ny = static_cast<int>(std::floor(py + 0.5));
      if (nx < 0 || ny < 0 || nx >= ideal.width() || ny >= ideal.height()) continue;
      const float d = ideal.at(nx, ny);
      if (d >= 0) gt.at(x, y) = d * scale;
    }
  return gt;
}

double bad2_with(const sim::UnrectifiedStreetScene& scene, const sim::UnrectifiedFrame& f,
                 const stereo::StereoCalibration& cal, stereo::StereoMatcher* matcher, double* density) {
  stereo::RectificationMaps maps;
  const Status s = stereo::compute_rectification(cal, 0.0, &maps);
  EXPECT_TRUE(s.is_ok()) << s.message();
  const auto pair = rectify(f, maps);
  const ImageF gt = ground_truth_on(scene, f, maps);
  ImageF d;
  const Status c = matcher->compute(stereo::StereoImage::from(pair.left.cview()),
                                    stereo::StereoImage::from(pair.right.cview()), &d);
  EXPECT_TRUE(c.is_ok()) << c.message();
  return bad_rate(d, gt, nonoccluded(gt), 2.0f, density);
}

// Points of the street's depth range (1-30 m) all over the picture, projected
// exactly into both raw views: correspondences none of the board views gave.
void scene_points(const sim::UnrectifiedStreetScene& scene, std::vector<float>* l, std::vector<float>* r) {
  const double f = scene.ideal_focal_length_px();
  const auto cam = scene.ideal_scene().camera();
  const double ccx = cam.cx_px - 0.5, ccy = cam.cy_px - 0.5, b = cam.baseline_m;
  for (double z : {1.0, 3.0, 10.0, 30.0})
    for (int gy = 0; gy < 9; ++gy)
      for (int gx = 0; gx < 13; ++gx) {
        const double u = (gx + 0.5) / 13 * kWidth, v = (gy + 0.5) / 9 * kHeight;  // roughly, in the raw left view
        double ix = 0, iy = 0;
        if (!scene.raw_to_ideal(0, u, v, &ix, &iy)) continue;
        const double X = (ix - ccx) / f * z, Y = (iy - ccy) / f * z;
        double lu = 0, lv = 0, ru = 0, rv = 0;
        if (!scene.ideal_to_raw(0, f * X / z + ccx, f * Y / z + ccy, &lu, &lv)) continue;
        if (!scene.ideal_to_raw(1, f * (X - b) / z + ccx, f * Y / z + ccy, &ru, &rv)) continue;
        if (ru < 0 || ru > kWidth - 1 || rv < 0 || rv > kHeight - 1) continue;
        l->insert(l->end(), {static_cast<float>(lu), static_cast<float>(lv)});
        r->insert(r->end(), {static_cast<float>(ru), static_cast<float>(rv)});
      }
}

TEST(FieldCalibration, RecoversTheSyntheticRigAndKeepsTheMatchersAccuracy) {
  const sim::UnrectifiedStreetScene scene(scene_config());
  const sim::ChessboardConfig board;
  const stereo::StereoCalibration& truth = scene.calibration();

  Status s;
  auto cal = StereoCalibrator::create(spec_of(board), CalibratorOptions{}, kWidth, kHeight, &s);
  ASSERT_TRUE(cal) << s.message();

  sim::UnrectifiedFrame street;
  scene.render(0, street);
  const std::vector<sim::BoardPose> poses = sim::calibration_poses(scene, board, kViews);
  ASSERT_EQ(poses.size(), static_cast<std::size_t>(kViews));
  sim::UnrectifiedFrame f;
  for (int k = 0; k < kViews; ++k) {
    f.left = ImageU8::copy_of(street.left.cview());
    f.right = ImageU8::copy_of(street.right.cview());
    ASSERT_TRUE(sim::draw_calibration_board(scene, board, poses[k], 0.0, &f)) << "pose " << k;
    ViewResult r;
    ASSERT_TRUE(cal->add_view(f.left.cview(), f.right.cview(), &r).is_ok());
    EXPECT_EQ(r.verdict, ViewVerdict::kAccepted) << "pose " << k << ": " << r.reason;
    std::printf("view %2d: %-9s edges %.2f / %.2f px, change %.2f\n", k, to_string(r.verdict), r.edge_width_px[0],
                r.edge_width_px[1], r.pose_change);
    if (k == 0) {
      // The same pose again is a duplicate; blurred, it is refused as blurred.
      ASSERT_TRUE(cal->add_view(f.left.cview(), f.right.cview(), &r).is_ok());
      EXPECT_EQ(r.verdict, ViewVerdict::kDuplicate) << r.reason;
      EXPECT_NE(r.reason.find("view 1"), std::string::npos) << r.reason;
      sim::UnrectifiedFrame blurred;
      blurred.left = ImageU8::copy_of(street.left.cview());
      blurred.right = ImageU8::copy_of(street.right.cview());
      // A blur of sigma 1.5 px keeps the board detectable (sharp edges measure
      // 1.7-2.0 px here, this one about 4.5, over the 3.0 allowed): the view is
      // refused as blurred, not as having no board.
      ASSERT_TRUE(sim::draw_calibration_board(scene, board, poses[1], 1.5, &blurred));
      ASSERT_TRUE(cal->add_view(blurred.left.cview(), blurred.right.cview(), &r).is_ok());
      EXPECT_EQ(r.verdict, ViewVerdict::kBlurred) << r.reason;
      EXPECT_NE(r.reason.find("hold it still"), std::string::npos) << r.reason;
      std::printf("blurred view: %s (%s)\n", to_string(r.verdict), r.reason.c_str());
      // The street alone has no board.
      ASSERT_TRUE(cal->add_view(street.left.cview(), street.right.cview(), &r).is_ok());
      EXPECT_EQ(r.verdict, ViewVerdict::kNoBoard) << r.reason;
    }
  }
  ASSERT_EQ(cal->views(), kViews);
  // The detector finds the corners where the rig's model puts them (the renderer
  // and the detector agree; measured 0.04-0.12 px RMS per view).
  for (int k = 0; k < kViews; ++k)
    for (int v = 0; v < 2; ++v) {
      std::vector<double> xy;
      ASSERT_TRUE(sim::project_board_corners(scene, board, poses[k], v, &xy));
      const auto& det = v ? cal->right_corners(k) : cal->left_corners(k);
      ASSERT_EQ(det.size(), xy.size());
      const std::size_t n = xy.size() / 2;
      double best = 1e300;
      for (int rev = 0; rev < 2; ++rev) {  // the detector may start at either end
        double ss = 0;
        for (std::size_t i = 0; i < n; ++i) {
          const std::size_t j = rev ? n - 1 - i : i;
          const double dx = det[2 * j] - xy[2 * i], dy = det[2 * j + 1] - xy[2 * i + 1];
          ss += dx * dx + dy * dy;
        }
        best = std::min(best, std::sqrt(ss / n));
      }
      EXPECT_LT(best, 0.25) << "view " << k << (v ? " right" : " left");
    }
  const Coverage cov = cal->coverage();
  std::printf("coverage: left %.0f %%, right %.0f %% of %dx%d cells\n", 100 * cov.left_fraction,
              100 * cov.right_fraction, cov.cols, cov.rows);
  EXPECT_GT(cov.left_fraction, 0.6);

  CalibrationResult res;
  ASSERT_TRUE(cal->calibrate(&res).is_ok());
  const stereo::StereoCalibration& got = res.calibration;
  auto rel = [](double a, double b) { return std::fabs(a - b) / std::fabs(b); };
  std::printf("RMS %.3f px; rectified epipolar error RMS %.3f px, max %.3f px (calibration views)\n", res.rms_px,
              res.epipolar_rms_px, res.epipolar_max_px);
  std::printf("fx left %.2f (true %.2f, %.3f %%), right %.2f (true %.2f, %.3f %%); baseline %.5f m (true %.5f, %.3f %%)\n",
              got.left.fx, truth.left.fx, 100 * rel(got.left.fx, truth.left.fx), got.right.fx, truth.right.fx,
              100 * rel(got.right.fx, truth.right.fx), got.baseline_m(), truth.baseline_m(),
              100 * rel(got.baseline_m(), truth.baseline_m()));
  EXPECT_LT(rel(got.left.fx, truth.left.fx), 0.005);
  EXPECT_LT(rel(got.left.fy, truth.left.fy), 0.005);
  EXPECT_LT(rel(got.right.fx, truth.right.fx), 0.005);
  EXPECT_LT(rel(got.right.fy, truth.right.fy), 0.005);
  EXPECT_LT(rel(got.baseline_m(), truth.baseline_m()), 0.01);
  EXPECT_LE(res.epipolar_rms_px, 0.3);
  EXPECT_LT(res.rms_px, 0.5);

  // On the street's own points, which no board view gave.
  std::vector<float> pl, pr;
  scene_points(scene, &pl, &pr);
  ASSERT_GT(pl.size(), 200u);
  double rms = 0, worst = 0, rms_true = 0, worst_true = 0;
  ASSERT_TRUE(rectified_epipolar_error(got, pl, pr, &rms, &worst).is_ok());
  ASSERT_TRUE(rectified_epipolar_error(truth, pl, pr, &rms_true, &worst_true).is_ok());
  std::printf("street points (%zu): epipolar RMS %.3f px, max %.3f px (true calibration %.4f, %.4f)\n", pl.size() / 2,
              rms, worst, rms_true, worst_true);
  EXPECT_LE(rms, 0.3);
  EXPECT_LT(rms_true, 0.01);  // the check itself: the true calibration aligns them

  // SGM on the street rectified with each: bad-2.0 within 1 point.
  stereo::SgmParams p;
  p.num_disparities = 64;
  p.opencv.pad_left = true;
  auto matcher = stereo::make_stereo_matcher("opencv", p, &s);
  if (!matcher) matcher = stereo::make_stereo_matcher("reference", p, &s);
  ASSERT_TRUE(matcher) << s.message();
  sim::UnrectifiedFrame frame;
  scene.render(40, frame);
  double dens_true = 0, dens_got = 0;
  const double b_true = bad2_with(scene, frame, truth, matcher.get(), &dens_true);
  const double b_got = bad2_with(scene, frame, got, matcher.get(), &dens_got);
  std::printf("%s bad-2.0 non-occluded, frame 40: true calibration %.2f %% (density %.1f %%), recovered %.2f %% (%.1f %%)\n",
              matcher->name(), 100 * b_true, 100 * dens_true, 100 * b_got, 100 * dens_got);
  EXPECT_LE(std::fabs(b_got - b_true), 0.01);
  EXPECT_LT(b_true, 0.05);  // the matcher works on this feed at all
}

TEST(FieldCalibration, RefusalsNameTheField) {
  Status s;
  BoardSpec b;
  b.inner_cols = 2;
  EXPECT_FALSE(StereoCalibrator::create(b, CalibratorOptions{}, 640, 360, &s));
  EXPECT_NE(s.message().find("board.inner_cols"), std::string::npos) << s.message();
  b = BoardSpec{};
  b.inner_rows = b.inner_cols;
  EXPECT_FALSE(StereoCalibrator::create(b, CalibratorOptions{}, 640, 360, &s));
  EXPECT_NE(s.message().find("board.inner_rows"), std::string::npos) << s.message();
  CalibratorOptions o;
  o.min_views = 1;
  EXPECT_FALSE(StereoCalibrator::create(BoardSpec{}, o, 640, 360, &s));
  EXPECT_NE(s.message().find("options.min_views"), std::string::npos) << s.message();
  auto cal = StereoCalibrator::create(BoardSpec{}, CalibratorOptions{}, 640, 360, &s);
  ASSERT_TRUE(cal);
  ImageU8 small(320, 180, 3), right(640, 360, 3);
  ViewResult r;
  s = cal->add_view(small.cview(), right.cview(), &r);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message().rfind("left", 0), 0u) << s.message();
  CalibrationResult res;
  s = cal->calibrate(&res);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("needs 8"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace depthcue::calib
