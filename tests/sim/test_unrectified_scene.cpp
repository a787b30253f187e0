// Tests of the unrectified synthetic camera (device/sim, unrectified_scene.h):
// the raw geometry is there (distortion at the corners, rows out of line), the
// calibration it writes undoes it (rectified images match the ideal render, rows
// aligned), the ground truth on the rectified grid is consistent with the
// rectified images, and a matcher's bad-2.0 with and without rectification.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <unistd.h>
#include <vector>

#include "depthcue/sim/unrectified_scene.h"
#include "depthcue/stereo/calibration_cv.h"
#include "depthcue/stereo/rectification_cv.h"
#include "depthcue/stereo/stereo_matcher.h"
#include "unrectified_helpers.h"

namespace depthcue::sim {
namespace {

using namespace test_unrectified;

StreetSceneConfig config(int w, int h) {
  StreetSceneConfig c;
  c.width = w;
  c.height = h;
  return c;
}

std::string temp_path(const char* name) {
  const char* t = std::getenv("TMPDIR");
  return std::string(t && *t ? t : "/tmp") + "/depthcue-test-" + std::to_string(::getpid()) + "-" + name;
}

TEST(UnrectifiedScene, RejectsBadRigNamingTheField) {
  RawRigConfig r;
  r.left.k1 = 0.9;
  Status s = validate(r);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("rig.left.k1"), std::string::npos) << s.message();
  r = {};
  r.roll_deg = 12;
  s = validate(r);
  EXPECT_NE(s.message().find("rig.roll_deg"), std::string::npos) << s.message();
  r = {};
  r.rectify_alpha = 2;
  EXPECT_NE(validate(r).message().find("rig.rectify_alpha"), std::string::npos);
  EXPECT_TRUE(validate(RawRigConfig{}).is_ok());
  r = {};
  r.right.focal_scale = 3;
  try {
    UnrectifiedStreetScene scene(config(320, 180), r);
    FAIL() << "a bad rig was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("rig.right.focal_scale"), std::string::npos) << e.what();
  }
}

// The raw geometry is really there: several px of distortion at the corners,
// the views' rows out of line by px, and the model's two directions agree.
TEST(UnrectifiedScene, RawGeometryIsDistortedRotatedAndOffset) {
  const int w = 1280, h = 720;
  UnrectifiedStreetScene scene(config(w, h));
  const double cxi = scene.ideal_scene().config().width * 0.5 - 0.5;
  const double cyi = scene.ideal_scene().config().height * 0.5 - 0.5;
  const double fi = scene.ideal_focal_length_px();
  EXPECT_NEAR(fi, 914.0, 0.1);
  EXPECT_GT(scene.ideal_scene().config().width, w);
  EXPECT_GT(scene.ideal_scene().config().height, h);
  const stereo::StereoCalibration& cal = scene.calibration();
  for (int view = 0; view < 2; ++view) {
    const stereo::CameraIntrinsics& k = view ? cal.right : cal.left;
    // The lens's distortion at the corners: how far OpenCV's model moves a corner's
    // ray (f |distort(x) - x|, evaluated at the corner's normalised position).
    double max_shift = 0;
    for (const auto& c : {std::pair<double, double>{0, 0}, {w - 1.0, 0}, {0, h - 1.0}, {w - 1.0, h - 1.0}}) {
      const double x = (c.first - k.cx) / k.fx, y = (c.second - k.cy) / k.fy;
      const auto& d = k.distortion;
      ASSERT_EQ(d.size(), 5u);
      const double r2 = x * x + y * y, rad = 1 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
      const double xd = x * rad + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
      const double yd = y * rad + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
      max_shift = std::max(max_shift, k.fx * std::hypot(xd - x, yd - y));
    }
    std::printf("view %d: distortion at the corners up to %.1f px\n", view, max_shift);
    EXPECT_GT(max_shift, 6.0) << "view " << view;
    EXPECT_LT(max_shift, 40.0) << "view " << view;
    for (int y = 0; y < h; y += 97)
      for (int x = 0; x < w; x += 101) {
        double ix = 0, iy = 0, u = 0, v = 0;
        ASSERT_TRUE(scene.raw_to_ideal(view, x, y, &ix, &iy));
        ASSERT_TRUE(scene.ideal_to_raw(view, ix, iy, &u, &v));
        ASSERT_NEAR(u, x, 1e-6);
        ASSERT_NEAR(v, y, 1e-6);
        EXPECT_NEAR(scene.map_x(view).at(x, y), ix, 2e-3);
        EXPECT_NEAR(scene.map_y(view).at(x, y), iy, 2e-3);
        // Every raw pixel has content: inside the canvas with both bilinear taps.
        EXPECT_GE(ix, 0.0);
        EXPECT_LE(ix, scene.ideal_scene().config().width - 1.0);
        EXPECT_GE(iy, 0.0);
        EXPECT_LE(iy, scene.ideal_scene().config().height - 1.0);
      }
  }
  // Rows out of line: a far point (the end of the street, disparity ~0) at the
  // centre of the ideal view appears at different raw rows in the two views.
  double ul = 0, vl = 0, ur = 0, vr = 0;
  ASSERT_TRUE(scene.ideal_to_raw(0, cxi, cyi, &ul, &vl));
  ASSERT_TRUE(scene.ideal_to_raw(1, cxi, cyi, &ur, &vr));
  // 3 px of principal points plus 0.2 degrees of pitch (3.2 px at f = 914).
  EXPECT_GT(std::fabs(vr - vl), 5.0) << vl << " " << vr;
  std::printf("raw rows of the ideal centre: left %.2f, right %.2f (%.2f px apart); columns %.2f, %.2f\n", vl, vr,
              vr - vl, ul, ur);
  // The calibration's R, T are what the model says: R is a rotation of
  // |(0.2, 0.6, 0.5)| degrees, T = -B along the right camera's view of the ideal x axis.
  const auto& r = cal.rotation;
  const double angle = std::acos(std::min(1.0, (r[0] + r[4] + r[8] - 1.0) / 2.0)) * 180.0 / M_PI;
  EXPECT_NEAR(angle, std::sqrt(0.2 * 0.2 + 0.6 * 0.6 + 0.5 * 0.5), 1e-6);
  EXPECT_NEAR(cal.baseline_m(), 0.12, 1e-6);
  EXPECT_FALSE(cal.rectified);
  EXPECT_TRUE(stereo::validate(cal).is_ok());
}

// The written calibration reads back to the same numbers, and rectifying with it
// gives back the ideal orientation: a rectified pixel shows the ideal pixel of a
// pure scaling about the principal points (f_rect / f_ideal), in both views.
TEST(UnrectifiedScene, CalibrationFileUndoesTheGeometry) {
  const int w = 960, h = 540;
  UnrectifiedStreetScene scene(config(w, h));
  const std::string path = temp_path("calib.yml");
  ASSERT_TRUE(scene.write_calibration(path).is_ok());
  stereo::StereoCalibration read;
  ASSERT_TRUE(stereo::read_opencv_calibration(path, &read).is_ok());
  std::remove(path.c_str());
  const stereo::StereoCalibration& cal = scene.calibration();
  EXPECT_EQ(read.width, w);
  EXPECT_EQ(read.height, h);
  EXPECT_FALSE(read.rectified);
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(read.rotation[i], cal.rotation[i], 1e-12);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(read.translation_m[i], cal.translation_m[i], 1e-12);
  EXPECT_NEAR(read.left.fx, cal.left.fx, 1e-9);
  EXPECT_NEAR(read.right.cy, cal.right.cy, 1e-9);
  ASSERT_EQ(read.right.distortion.size(), cal.right.distortion.size());
  for (std::size_t i = 0; i < cal.right.distortion.size(); ++i)
    EXPECT_NEAR(read.right.distortion[i], cal.right.distortion[i], 1e-12);

  stereo::RectificationMaps maps;
  ASSERT_TRUE(stereo::compute_rectification(read, 0.0, &maps).is_ok());
  const stereo::RectificationMaps& own = scene.rectification();
  EXPECT_NEAR(maps.focal_length_px, own.focal_length_px, 1e-9);
  EXPECT_NEAR(maps.baseline_m, 0.12, 1e-6);
  EXPECT_EQ(scene.camera_model().focal_length_px, static_cast<float>(own.focal_length_px));
  const Similarity sim = Similarity::of(scene, maps);
  double worst = 0;
  for (int view = 0; view < 2; ++view)
    for (int y = 0; y < h; y += 7)
      for (int x = 0; x < w; x += 7) {
        const float u = (view ? maps.right_x : maps.left_x).at(x, y), v = (view ? maps.right_y : maps.left_y).at(x, y);
        double ix = 0, iy = 0;
        ASSERT_TRUE(scene.raw_to_ideal(view, u, v, &ix, &iy));
        worst = std::max(worst, std::hypot(ix - sim.x(x), iy - sim.y(y)));
      }
  std::printf("rectified %dx%d: f %.3f (ideal %.3f), c (%.3f, %.3f); worst deviation from the scaled ideal %.4f px\n",
              w, h, maps.focal_length_px, scene.ideal_focal_length_px(), maps.cx, maps.cy, worst);
  // The float maps and cv::initUndistortRectifyMap's float arithmetic: ~1e-3 px.
  EXPECT_LT(worst, 0.02);
}

// Rectifying the raw pair with the calibration gives images that match the ideal
// render (resampled to the rectified grid) and whose rows are aligned; the raw
// pair's are not.
TEST(UnrectifiedScene, RectifiedPairMatchesTheIdealRenderRowsAligned) {
  const int w = 960, h = 540;
  UnrectifiedStreetScene scene(config(w, h));
  UnrectifiedFrame f;
  scene.render(40, f);
  ASSERT_EQ(f.left.width(), w);
  ASSERT_EQ(f.left.height(), h);
  ASSERT_EQ(f.left.channels(), 3);
  ASSERT_EQ(f.ground_truth.width(), w);
  const stereo::RectificationMaps& maps = scene.rectification();
  RectifiedPair rect = rectify(f, maps);
  const Similarity sim = Similarity::of(scene, maps);
  for (int view = 0; view < 2; ++view) {
    ImageU8 ideal = sim.resample(view ? f.ideal.right : f.ideal.left, w, h);
    const ImageU8& r = view ? rect.right : rect.left;
    const double mad = mean_abs_diff(r, ideal, 2);
    // The same ideal image shifted by 1 px: what a 1 px geometric error would cost.
    const double mad_shift = mean_abs_diff(r, ideal, 2, 1);
    std::printf("view %d: rectified vs ideal: mean |diff| %.2f levels (1 px shifted: %.2f)\n", view, mad, mad_shift);
    // Measured 1.1 (two bilinear interpolations blur the texture, against one);
    // a 1 px shift gives 3.6.
    EXPECT_LT(mad, 2.0);
    EXPECT_GT(mad_shift, 2.0 * mad);
  }
  // Rows aligned: textured patches of the left view found in the right one by a
  // 2-D search; their vertical offset.
  const ImageF grey_l = to_grey(rect.left), grey_r = to_grey(rect.right);
  const std::vector<double> dy = vertical_offsets(grey_l, grey_r, f.ground_truth, nonoccluded(f.ground_truth), 6);
  ASSERT_GT(dy.size(), 300u);
  const double med = percentile_abs(dy, 0.5), p90 = percentile_abs(dy, 0.9);
  std::printf("rectified: %zu patches, |dy| median %.3f px, 90th percentile %.3f px\n", dy.size(), med, p90);
  // Measured: median 0.05 px, 90th percentile 0.25 px (SSD parabolas on blurred
  // texture are biased by a few hundredths; the tail is repeated window patterns).
  EXPECT_LT(med, 0.15);
  EXPECT_LT(p90, 0.5);
  // The raw pair: the vertical offset of the true correspondences (model) and as
  // found by the same search.
  const RawTruth raw = raw_truth(scene, f);
  const double raw_med = percentile_abs(raw.dy, 0.5);
  const std::vector<double> raw_dy = vertical_offsets(to_grey(f.left), to_grey(f.right), raw.d, raw.nonocc, 8);
  std::printf("raw: model |dy| median %.2f px, max %.2f px; found |dy| median %.2f px over %zu patches\n", raw_med,
              percentile_abs(raw.dy, 1.0), percentile_abs(raw_dy, 0.5), raw_dy.size());
  // Measured: model median 4.8 px (max 12.3), found 3.3 px (the +-8 px search loses
  // the largest offsets).
  EXPECT_GT(raw_med, 2.0);
  EXPECT_GT(percentile_abs(raw_dy, 0.5), 1.5);
}

// The ground truth on the rectified grid is right: warping the rectified right
// view by it reproduces the rectified left view where not occluded, much better
// than with the ground truth off by 1 px; and it is the ideal ground truth scaled
// by f_rect / f_ideal.
TEST(UnrectifiedScene, GroundTruthIsOnTheRectifiedGrid) {
  const int w = 960, h = 540;
  UnrectifiedStreetScene scene(config(w, h));
  UnrectifiedFrame f;
  scene.render(40, f);
  const stereo::RectificationMaps& maps = scene.rectification();
  const RectifiedPair rect = rectify(f, maps);
  const ImageU8 nonocc = nonoccluded(f.ground_truth);
  std::size_t valid = 0, nonocc_n = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      valid += f.ground_truth.at(x, y) >= 0;
      nonocc_n += nonocc.at(x, y) != 0;
    }
  EXPECT_GT(valid, static_cast<std::size_t>(w) * h * 99 / 100);  // alpha 0: every rectified pixel is in the raw image
  EXPECT_GT(nonocc_n, static_cast<std::size_t>(w) * h * 3 / 4);
  const double err0 = warp_error(rect.left, rect.right, f.ground_truth, nonocc, 0.0f);
  const double err_p = warp_error(rect.left, rect.right, f.ground_truth, nonocc, 1.0f);
  const double err_m = warp_error(rect.left, rect.right, f.ground_truth, nonocc, -1.0f);
  std::printf("warp by GT: mean |diff| %.2f levels (GT + 1 px: %.2f, GT - 1 px: %.2f)\n", err0, err_p, err_m);
  // Measured 1.22 levels, and 3.1 / 3.2 with the GT 1 px off.
  EXPECT_LT(err0, 2.0);
  EXPECT_GT(err_p, 2.0 * err0);
  EXPECT_GT(err_m, 2.0 * err0);

  // The GT is the ideal one, scaled, at the ideal pixel the rectified pixel shows.
  const Similarity sim = Similarity::of(scene, maps);
  const float scale = static_cast<float>(maps.focal_length_px / scene.ideal_focal_length_px());
  std::size_t same = 0, n = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int ix = static_cast<int>(std::floor(sim.x(x) + 0.5)), iy = static_cast<int>(std::floor(sim.y(y) + 0.5));
      ++n;
      same += f.ground_truth.at(x, y) == f.ideal.ground_truth.at(ix, iy) * scale;
    }
  // Nearest-pixel choices differ only where the scaled position lies within the
  // maps' ~1e-3 px of a pixel boundary.
  EXPECT_GT(same, n * 995 / 1000);
  // stereoRectify's focal length: the smaller one, shrunk for the barrel
  // distortion, then scaled so that alpha 0 keeps only valid pixels: near f_ideal.
  EXPECT_NEAR(scale, 1.0f, 0.05f);
}

TEST(UnrectifiedScene, Deterministic) {
  UnrectifiedStreetScene a(config(320, 180)), b(config(320, 180));
  UnrectifiedFrame fa, fb;
  a.render(7, fa);
  b.render(7, fb);
  a.render(7, fb);  // reused buffers
  a.render(7, fa);
  EXPECT_TRUE(same_bytes(fa.left, fb.left));
  EXPECT_TRUE(same_bytes(fa.right, fb.right));
  EXPECT_TRUE(same_bytes(fa.ground_truth, fb.ground_truth));
  b.render(7, fb);
  EXPECT_TRUE(same_bytes(fa.left, fb.left));
  EXPECT_TRUE(same_bytes(fa.ground_truth, fb.ground_truth));
  EXPECT_EQ(fa.index, 7);
  // The raw views are remap_cv of the ideal pair through the scene's maps (the
  // scene remaps with them in fixed-point form: the same bytes).
  EXPECT_TRUE(same_bytes(fa.left, remap(fa.ideal.left, a.map_x(0), a.map_y(0))));
  EXPECT_TRUE(same_bytes(fa.right, remap(fa.ideal.right, a.map_x(1), a.map_y(1))));
}

// A frame is the static street's raw frame with only the pixels that sample the
// ball's rectangles remapped again: the same bytes as remapping everything, over a
// whole cycle of the ball (high, low, near the borders).
TEST(UnrectifiedScene, IncrementalFramesEqualFullRemaps) {
  StreetSceneConfig c = config(480, 270);
  UnrectifiedStreetScene fast(c);
  c.reuse_static_background = false;
  UnrectifiedStreetScene full(c);
  UnrectifiedFrame a, b;
  const int cycle = static_cast<int>(fast.ideal_scene().ball_cycle_s() * c.fps);
  int with_ball = 0;
  for (int k = 0; k < 16; ++k) {
    const std::int64_t index = k * cycle / 16;
    fast.render(index, a);
    full.render(index, b);
    with_ball += !fast.ideal_scene().dynamic_region(index, 0).empty();
    ASSERT_TRUE(same_bytes(a.left, b.left)) << "frame " << index;
    ASSERT_TRUE(same_bytes(a.right, b.right)) << "frame " << index;
    ASSERT_TRUE(same_bytes(a.ground_truth, b.ground_truth)) << "frame " << index;
  }
  EXPECT_GT(with_ball, 8);
  // And the ball does change the raw views: a frame differs from the static one.
  StereoFrame st;
  fast.ideal_scene().render_static(st);
  UnrectifiedFrame s0;
  s0.ideal = std::move(st);
  EXPECT_FALSE(same_bytes(a.left, remap(s0.ideal.left, fast.map_x(0), fast.map_y(0))));
}

// The matcher on this feed: bad-2.0 (non-occluded, valid GT, 2 px; a missing
// pixel counts as bad) of the raw pair matched as if rectified, of the pair
// rectified with the written calibration, and of the ideal rectified render of the
// same scene (the plain synthetic source).
TEST(UnrectifiedScene, MatcherBad2WithAndWithoutRectification) {
  const int w = 960, h = 540;
  UnrectifiedStreetScene scene(config(w, h));
  const std::string path = temp_path("bad2.yml");
  ASSERT_TRUE(scene.write_calibration(path).is_ok());
  stereo::StereoCalibration cal;
  ASSERT_TRUE(stereo::read_opencv_calibration(path, &cal).is_ok());
  std::remove(path.c_str());
  stereo::RectificationMaps maps;
  ASSERT_TRUE(stereo::compute_rectification(cal, 0.0, &maps).is_ok());

  stereo::SgmParams p;
  p.num_disparities = 64;
  p.opencv.pad_left = true;
  Status s;
  auto matcher = stereo::make_stereo_matcher("opencv", p, &s);
  if (!matcher) matcher = stereo::make_stereo_matcher("reference", p, &s);
  ASSERT_TRUE(matcher) << s.message();

  UnrectifiedFrame f;
  scene.render(40, f);
  auto bad2 = [&](const ImageU8& l, const ImageU8& r, const ImageF& gt, const ImageU8& mask, double* density) {
    ImageF d;
    const Status c = matcher->compute(stereo::StereoImage::from(l.cview()), stereo::StereoImage::from(r.cview()), &d);
    EXPECT_TRUE(c.is_ok()) << c.message();
    return bad_rate(d, gt, mask, 2.0f, density);
  };
  // Without rectification: the raw pair as if it were rectified, against the true
  // horizontal offset of each raw left pixel's correspondence in the raw right view.
  const RawTruth raw = raw_truth(scene, f);
  double dens_raw = 0, dens_rect = 0, dens_ideal = 0;
  const double b_raw = bad2(f.left, f.right, raw.d, raw.nonocc, &dens_raw);
  // With rectification (the written calibration, remap_cv), against the source's GT.
  const RectifiedPair rect = rectify(f, maps);
  const double b_rect = bad2(rect.left, rect.right, f.ground_truth, nonoccluded(f.ground_truth), &dens_rect);
  // The ideal rectified render of the same scene at the output size.
  StreetScene ideal(config(w, h));
  StereoFrame fi;
  ideal.render(40, fi);
  const double b_ideal = bad2(fi.left, fi.right, fi.ground_truth, nonoccluded(fi.ground_truth), &dens_ideal);
  std::printf("matcher %s, %dx%d, %d disparities, frame 40: bad-2.0 non-occluded: raw pair %.2f %% (density %.1f %%), "
              "rectified %.2f %% (%.1f %%), ideal render %.2f %% (%.1f %%)\n",
              matcher->name(), w, h, p.num_disparities, 100 * b_raw, 100 * dens_raw, 100 * b_rect, 100 * dens_rect,
              100 * b_ideal, 100 * dens_ideal);
  // With the opencv matcher at frame 40: raw pair 78.7 % (density 36.5 %: most raw
  // pixels fail the LR check or uniqueness, their rows being 2-12 px apart),
  // rectified 1.09 %, ideal render 0.82 %. The bounds leave wide margins: the raw
  // pair must be far worse (it is 70 times worse), the rectified pair within 1
  // percentage point of the ideal render (the two bilinear resamplings blur the
  // texture a little and the GT's nearest-pixel resampling moves depth edges by up
  // to half a pixel).
  EXPECT_GT(b_raw, 0.40);
  EXPECT_GT(b_raw, 10.0 * b_rect);
  EXPECT_LT(b_rect, b_ideal + 0.01);
  EXPECT_LT(b_rect, 0.03);
}

}  // namespace
}  // namespace depthcue::sim
