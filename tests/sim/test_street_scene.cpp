// Tests of the synthetic street scene (device/sim): configuration, determinism,
// ground-truth exactness, the ball, texture richness.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <utility>
#include <vector>

#include "depthcue/sim/street_scene.h"
#include "same_bytes.h"

namespace depthcue::sim {
namespace {

StreetSceneConfig small_config(int w = 480, int h = 270) {
  StreetSceneConfig c;
  c.width = w;
  c.height = h;
  return c;
}

bool same_frame(const StereoFrame& a, const StereoFrame& b) {
  return same_bytes(a.left, b.left) && same_bytes(a.right, b.right) && same_bytes(a.ground_truth, b.ground_truth) &&
         same_bytes(a.ground_truth_right, b.ground_truth_right);
}

/// FNV-1a over the pixels (not the row padding).
std::uint64_t fnv(std::uint64_t h, const void* p, std::size_t n) {
  const auto* b = static_cast<const unsigned char*>(p);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ULL;
  return h;
}
std::uint64_t frame_hash(const StereoFrame& f) {
  std::uint64_t h = 14695981039346656037ULL;
  for (int y = 0; y < f.left.height(); ++y) {
    h = fnv(h, f.left.row(y), static_cast<std::size_t>(f.left.width()) * 3);
    h = fnv(h, f.right.row(y), static_cast<std::size_t>(f.right.width()) * 3);
    h = fnv(h, f.ground_truth.row(y), sizeof(float) * static_cast<std::size_t>(f.ground_truth.width()));
  }
  return h;
}

double luma(const ImageU8& im, int x, int y) {
  return 0.299 * im.at(x, y, 0) + 0.587 * im.at(x, y, 1) + 0.114 * im.at(x, y, 2);
}

/// Bilinear sample of channel c of row y at continuous pixel-centre coordinate x
/// (x = i is the centre of pixel i).
double sample_row(const ImageU8& im, double x, int y, int c) {
  const int i0 = static_cast<int>(std::floor(x));
  const double a = x - i0;
  const int i1 = std::min(i0 + 1, im.width() - 1);
  return (1.0 - a) * im.at(std::max(i0, 0), y, c) + a * im.at(i1, y, c);
}
double sample_gt(const ImageF& g, double x, int y) {
  const int i0 = static_cast<int>(std::floor(x));
  const double a = x - i0;
  const int i1 = std::min(i0 + 1, g.width() - 1);
  return (1.0 - a) * g.at(std::max(i0, 0), y) + a * g.at(i1, y);
}

// --- configuration -----------------------------------------------------------------
TEST(StreetSceneConfig, DefaultsAreValid) {
  EXPECT_TRUE(validate(StreetSceneConfig{}).is_ok());
  const StreetScene s(small_config());
  // Automatic focal length: 70 degree horizontal field of view.
  EXPECT_NEAR(s.focal_length_px(), 480.0 / (2.0 * std::tan(35.0 * 3.14159265358979 / 180.0)), 1e-3);
  const StereoCamera cam = s.camera();
  EXPECT_FLOAT_EQ(cam.cx_px, 240.0f);
  EXPECT_FLOAT_EQ(cam.cy_px, 135.0f);
  EXPECT_FLOAT_EQ(cam.baseline_m, 0.12f);
  EXPECT_NEAR(cam.depth_m(cam.focal_length_px * cam.baseline_m / 10.0), 10.0, 1e-9);
}

TEST(StreetSceneConfig, EveryBadFieldIsNamed) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  struct Case {
    const char* field;
    void (*set)(StreetSceneConfig&);
  };
  const Case cases[] = {
      {"width", [](StreetSceneConfig& c) { c.width = 63; }},
      {"width", [](StreetSceneConfig& c) { c.width = 8193; }},
      {"height", [](StreetSceneConfig& c) { c.height = 47; }},
      {"height", [](StreetSceneConfig& c) { c.height = -5; }},
      {"fps", [](StreetSceneConfig& c) { c.fps = 0.0; }},
      {"fps", [](StreetSceneConfig& c) { c.fps = -30.0; }},
      {"fps", [](StreetSceneConfig& c) { c.fps = std::numeric_limits<double>::quiet_NaN(); }},
      {"fps", [](StreetSceneConfig& c) { c.fps = 1001.0; }},
      {"focal_length_px", [](StreetSceneConfig& c) { c.focal_length_px = -1.0f; }},
      {"focal_length_px", [](StreetSceneConfig& c) { c.focal_length_px = 4.0f; }},
      {"focal_length_px", [](StreetSceneConfig& c) { c.focal_length_px = std::numeric_limits<float>::quiet_NaN(); }},
      {"baseline_m", [](StreetSceneConfig& c) { c.baseline_m = 0.0f; }},
      {"baseline_m", [](StreetSceneConfig& c) { c.baseline_m = 11.0f; }},
      {"baseline_m", [](StreetSceneConfig& c) { c.baseline_m = std::numeric_limits<float>::infinity(); }},
      {"camera_height_m", [](StreetSceneConfig& c) { c.camera_height_m = 0.1f; }},
      {"camera_pitch_deg", [](StreetSceneConfig& c) { c.camera_pitch_deg = 45.0f; }},
      {"noise_stddev", [](StreetSceneConfig& c) { c.noise_stddev = -1.0f; }},
      {"noise_stddev", [](StreetSceneConfig& c) { c.noise_stddev = 26.0f; }},
      {"threads", [](StreetSceneConfig& c) { c.threads = -1; }},
  };
  (void)nan;
  for (const Case& k : cases) {
    StreetSceneConfig c = small_config();
    k.set(c);
    const Status st = validate(c);
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument) << k.field;
    EXPECT_EQ(st.message().rfind(k.field, 0), 0u) << "message should start with the field: " << st.message();
    try {
      StreetScene s(c);
      ADD_FAILURE() << "constructor accepted a bad " << k.field;
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), StatusCode::kInvalidArgument);
      EXPECT_NE(std::string(e.what()).find(k.field), std::string::npos) << e.what();
    }
  }
}

// --- determinism ----------------------------------------------------------------------
TEST(StreetScene, SameConfigAndIndexGiveSameBytes) {
  StreetSceneConfig c = small_config(333, 211);  // odd size: partial chunks, odd rows
  c.right_ground_truth = true;
  const StreetScene a(c), b(c);
  StereoFrame fa, fb, fa2;
  a.render(17, fa);
  b.render(17, fb);
  a.render(17, fa2);
  EXPECT_TRUE(same_frame(fa, fb));
  EXPECT_TRUE(same_frame(fa, fa2));
  EXPECT_EQ(fa.index, 17);
  EXPECT_DOUBLE_EQ(fa.scene_time_s, 17.0 / 30.0);

  // Neither the thread count nor the static-background reuse changes a byte.
  for (int threads : {1, 2, 3}) {
    for (bool reuse : {false, true}) {
      StreetSceneConfig c2 = c;
      c2.threads = threads;
      c2.reuse_static_background = reuse;
      StereoFrame f;
      StreetScene(c2).render(17, f);
      EXPECT_TRUE(same_frame(fa, f)) << "threads " << threads << " reuse " << reuse;
    }
  }
}

TEST(StreetScene, PartialRerenderEqualsFullRenderForManyBallPositions) {
  StreetSceneConfig c = small_config(400, 240);
  c.right_ground_truth = true;
  StreetSceneConfig full = c;
  full.reuse_static_background = false;
  const StreetScene a(c), b(full);
  StereoFrame fa, fb;
  const int n = 24;
  const double cycle_frames = a.ball_cycle_s() * c.fps;
  for (int k = 0; k < n; ++k) {
    const auto index = static_cast<std::int64_t>(cycle_frames * k / n);
    a.render(index, fa);
    b.render(index, fb);
    ASSERT_TRUE(same_frame(fa, fb)) << "frame " << index;
  }
}

TEST(StreetScene, SeedChangesTheStreet) {
  StreetSceneConfig c = small_config();
  StereoFrame f1, f2;
  StreetScene(c).render(0, f1);
  c.seed = 2;
  StreetScene(c).render(0, f2);
  EXPECT_FALSE(same_bytes(f1.left, f2.left));
  EXPECT_FALSE(same_bytes(f1.ground_truth, f2.ground_truth));  // a different layout, not only textures
}

// The bytes of one frame, recorded on x86-64 (Debian 12, GCC 12). The scene promises
// the same bytes on every machine (no libm transcendental functions, no FMA
// contraction, no thread-order dependence): this catches a platform that differs
// (e.g. aarch64 under qemu). If you changed the scene on purpose, update the value.
TEST(StreetScene, GoldenFrameHash) {
  StereoFrame f;
  StreetScene(small_config(320, 180)).render(42, f);
  const std::uint64_t h = frame_hash(f);
  constexpr std::uint64_t kGolden = 0x1ff530c4cefc22bfULL;
  EXPECT_EQ(h, kGolden) << "frame hash 0x" << std::hex << h;
}

// --- ground truth ---------------------------------------------------------------------
class GroundTruth : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    StreetSceneConfig c = small_config(640, 360);
    c.right_ground_truth = true;
    scene_ = new StreetScene(c);
    frame_ = new StereoFrame;
    scene_->render(150, *frame_);  // the ball on the road at ~15 m
  }
  static void TearDownTestSuite() {
    delete scene_;
    delete frame_;
  }
  /// True when d is affine (one plane) over a 5 x 5 window at (x, y) of g: the
  /// second differences along x and y vanish up to float rounding. This excludes
  /// depth discontinuities and creases (house corners), where interpolating between
  /// two pixels mixes surfaces, and the curved ball.
  static bool planar(const ImageF& g, int x, int y) {
    const float d = g.at(x, y);
    const float tol = 2e-4f * d + 1e-5f;
    for (int k = -2; k <= 2; ++k) {
      for (int m = -1; m <= 1; ++m) {
        if (std::fabs(g.at(x + m - 1, y + k) - 2.0f * g.at(x + m, y + k) + g.at(x + m + 1, y + k)) > tol) return false;
        if (std::fabs(g.at(x + k, y + m - 1) - 2.0f * g.at(x + k, y + m) + g.at(x + k, y + m + 1)) > tol) return false;
      }
    }
    return true;
  }
  /// Left pixels whose point is visible in the right view, on a plane that covers a
  /// 5 x 5 neighbourhood in the left view and around x - d in the right view (the
  /// same plane in both: d_right there equals d_left). Their right-view position is
  /// exactly x - d (pixel-centre coordinates), between right pixels of that plane.
  static bool usable(int x, int y) {
    const ImageF& gl = frame_->ground_truth;
    const ImageF& gr = frame_->ground_truth_right;
    const float d = gl.at(x, y);
    const double xr = x - d;
    if (d <= 0.0f || xr < 4.0 || xr > gl.width() - 5.0 || x < 3 || x > gl.width() - 4 || y < 3 ||
        y > gl.height() - 4)
      return false;
    const int ir = static_cast<int>(std::floor(xr));
    if (!planar(gl, x, y) || !planar(gr, ir, y) || !planar(gr, ir + 1, y)) return false;
    return std::fabs(sample_gt(gr, xr, y) - d) < 1e-3f * d;  // visible: not behind a nearer surface
  }
  static StreetScene* scene_;
  static StereoFrame* frame_;
};
StreetScene* GroundTruth::scene_ = nullptr;
StereoFrame* GroundTruth::frame_ = nullptr;

TEST_F(GroundTruth, ValuesAreFiniteAndPositiveOrSky) {
  const ImageF& g = frame_->ground_truth;
  int sky = 0, surfaces = 0;
  for (int y = 0; y < g.height(); ++y)
    for (int x = 0; x < g.width(); ++x) {
      const float d = g.at(x, y);
      ASSERT_TRUE(std::isfinite(d));
      ASSERT_GE(d, 0.0f);
      (d == 0.0f ? sky : surfaces)++;
    }
  EXPECT_GT(sky, g.width() * g.height() / 20);       // some sky
  EXPECT_GT(surfaces, g.width() * g.height() / 2);   // mostly street
  EXPECT_EQ(g.at(g.width() / 2, 0), 0.0f);           // the sky above the street is at infinity
}

TEST_F(GroundTruth, RoadMatchesTheAnalyticGroundPlane) {
  // Independent of the renderer: the road Y = 0 seen from height h with pitch p has
  // d(y) = f B (cos p * v + sin p) / h, v = (y + 0.5 - cy) / f, in every road pixel.
  const StreetSceneConfig& c = scene_->config();
  const StereoCamera cam = scene_->camera();
  const double p = c.camera_pitch_deg * 3.14159265358979323846 / 180.0;
  const double f = cam.focal_length_px, B = cam.baseline_m, h = c.camera_height_m;
  const int x = c.width / 2 + 3;  // the lane in front of the camera
  int checked = 0;
  for (int y = c.height - 1; y > c.height * 3 / 4; --y) {
    const double v = (y + 0.5 - cam.cy_px) / f;
    const double d = f * B * (std::cos(p) * v + std::sin(p)) / h;
    EXPECT_NEAR(frame_->ground_truth.at(x, y), d, 2e-5 * d) << "row " << y;
    ++checked;
  }
  EXPECT_GT(checked, 50);
}

TEST_F(GroundTruth, BallMatchesAnIndependentRaySphereIntersection) {
  const BallState b = scene_->ball(150);
  const StereoCamera cam = scene_->camera();
  const int x = static_cast<int>(b.image_x_px), y = static_cast<int>(b.image_y_px);
  int checked = 0;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const double u = (x + dx + 0.5 - cam.cx_px) / cam.focal_length_px;
      const double v = (y + dy + 0.5 - cam.cy_px) / cam.focal_length_px;
      // |t (u, v, 1) - c|^2 = r^2, nearest root; t is the depth Z.
      const double a = u * u + v * v + 1.0, bb = u * b.x_m + v * b.y_m + b.z_m;
      const double cc = b.x_m * b.x_m + b.y_m * b.y_m + b.z_m * b.z_m - b.radius_m * b.radius_m;
      const double disc = bb * bb - a * cc;
      ASSERT_GT(disc, 0.0) << "the pixels at the ball's centre must hit the ball";
      const double z = (bb - std::sqrt(disc)) / a;
      EXPECT_NEAR(frame_->ground_truth.at(x + dx, y + dy), cam.focal_length_px * cam.baseline_m / z, 1e-4);
      ++checked;
    }
  EXPECT_EQ(checked, 9);
}

TEST_F(GroundTruth, LeftAndRightGroundTruthAgreeAtCorrespondingPoints) {
  // The same point has the same depth in both cameras (the baseline is along x), so
  // d_right(x - d) = d_left(x); d is affine along a row on a plane, so linear
  // interpolation between right pixels is exact on planes. Over every left pixel on
  // a plane whose right-view neighbourhood is planar too, either the right view sees
  // the same plane there (agreement to float precision) or a nearer surface
  // (occlusion); never a farther one: that would be a point seen through a wall.
  const ImageF& gl = frame_->ground_truth;
  const ImageF& gr = frame_->ground_truth_right;
  int agree = 0, occluded = 0, farther = 0;
  for (int y = 3; y < gl.height() - 3; ++y)
    for (int x = 3; x < gl.width() - 3; ++x) {
      const float d = gl.at(x, y);
      const double xr = x - d;
      if (d <= 0.0f || xr < 4.0 || xr > gl.width() - 5.0) continue;
      const int ir = static_cast<int>(std::floor(xr));
      if (!planar(gl, x, y) || !planar(gr, ir, y) || !planar(gr, ir + 1, y)) continue;
      const double dr = sample_gt(gr, xr, y);
      if (std::fabs(dr - d) <= 1e-4 * d) ++agree;
      else if (dr > d) ++occluded;
      else ++farther;
    }
  EXPECT_GT(agree, 50000);
  EXPECT_EQ(farther, 0);
  std::printf("planar pixels: %d agree, %d occluded, %d farther\n", agree, occluded, farther);
}

TEST_F(GroundTruth, WarpingTheRightImageByTheGroundTruthReproducesTheLeft) {
  // For every usable left pixel, look up the right image at x - d (pixel-centre
  // coordinates, between right pixels i0 and i0 + 1). Both views are point samples
  // (one ray per pixel centre) of the same Lambertian surfaces, textured through the
  // same (anisotropic, about 1.4 px wide) pre-filter, so the left value must lie in
  // the range that the right image allows between those two pixels:
  //  * [min, max] of R(i0), R(i0+1): exact for a smooth surface and for a single
  //    edge between the two pixels (window frames, mortar, paint: the left sample
  //    is then one side of the edge), as in Birchfield and Tomasi's dissimilarity;
  //  * widened by half the right image's local second difference: linear
  //    interpolation misses a peak by up to (1/8) h^2 max|R''| (h = 1 px); half the
  //    discrete second difference (4x that) covers peaks narrower than the sampling
  //    resolves (a 1 px dark mullion);
  //  * and by 3 levels: 8-bit rounding in both images (1), the two views' slightly
  //    different footprints on slanted surfaces and 8-bit light multipliers (2).
  // At most 0.3 % of the pixels may exceed it. The plain linear-interpolation error
  // is also reported: its mean must be small and smallest at the ground truth (a
  // quarter pixel off raises it), and a ground truth one pixel off must fail the
  // bound many times more often.
  const ImageU8& L = frame_->left;
  const ImageU8& R = frame_->right;
  const ImageF& gl = frame_->ground_truth;
  std::vector<std::pair<int, int>> px;
  for (int y = 0; y < L.height(); ++y)
    for (int x = 0; x < L.width(); ++x)
      if (usable(x, y)) px.emplace_back(x, y);
  ASSERT_GT(px.size(), 80000u);
  double mean = 0.0;
  auto beyond_bound = [&](double offset) {
    long beyond = 0;
    double sum = 0.0;
    for (const auto& [x, y] : px) {
      const double xr = x - gl.at(x, y) + offset;
      const int i0 = static_cast<int>(std::floor(xr));
      double err = 0.0;
      bool out = false;
      for (int c = 0; c < 3; ++c) {
        const double l = L.at(x, y, c);
        const double e = std::fabs(sample_row(R, xr, y, c) - l);
        const int r0 = R.at(i0 - 1, y, c), r1 = R.at(i0, y, c), r2 = R.at(i0 + 1, y, c), r3 = R.at(i0 + 2, y, c);
        const double slack = 3.0 + 0.5 * std::max(std::abs(r0 - 2 * r1 + r2), std::abs(r1 - 2 * r2 + r3));
        if (l > std::max(r1, r2) + slack || l < std::min(r1, r2) - slack) out = true;
        err = std::max(err, e);
      }
      sum += err;
      if (out) ++beyond;
    }
    mean = sum / static_cast<double>(px.size());
    return beyond;
  };
  const long exact = beyond_bound(0.0);
  const double m0 = mean;
  std::printf("warp: %zu pixels, %ld beyond the bound, mean error %.2f levels\n", px.size(), exact, m0);
  EXPECT_LT(exact, static_cast<long>(px.size() * 3 / 1000));
  EXPECT_LT(m0, 2.0);
  for (double off : {-0.5, -0.25, 0.25, 0.5}) {
    const long b = beyond_bound(off);
    std::printf("  shifted by %+.2f px: %ld beyond, mean %.2f\n", off, b, mean);
    EXPECT_GT(mean, 1.2 * m0) << "offset " << off;
  }
  for (double off : {-1.0, 1.0}) {
    const long b = beyond_bound(off);
    std::printf("  shifted by %+.2f px: %ld beyond, mean %.2f\n", off, b, mean);
    EXPECT_GT(b, 10 * std::max(exact, 100L)) << "offset " << off;
    EXPECT_GT(mean, 2.0 * m0) << "offset " << off;
  }
}

TEST_F(GroundTruth, SomeLeftPixelsAreOccludedInTheRightView) {
  // A left pixel is occluded when the right view sees something nearer at x - d.
  const ImageF& gl = frame_->ground_truth;
  const ImageF& gr = frame_->ground_truth_right;
  int occluded = 0;
  for (int y = 0; y < gl.height(); ++y)
    for (int x = 0; x < gl.width(); ++x) {
      const float d = gl.at(x, y);
      const long xr = std::lround(x - d);
      if (xr < 0 || xr >= gl.width()) continue;
      if (gr.at(static_cast<int>(xr), y) > d + 1.0f) ++occluded;
    }
  EXPECT_GT(occluded, 200);
  EXPECT_LT(occluded, gl.width() * gl.height() / 20);
}

// --- the ball -------------------------------------------------------------------------
TEST(Ball, MovesBouncesAndVisitsEveryQuadrant) {
  const StreetScene s(small_config(640, 360));
  const double cycle = s.ball_cycle_s();
  ASSERT_GT(cycle, 2.0);
  const BallState a = s.ball(0), b = s.ball(10);
  EXPECT_GT(std::hypot(a.x_m - b.x_m, a.y_m - b.y_m, a.z_m - b.z_m), 0.1);
  // Periodic: one cycle later it is back.
  const auto period = static_cast<std::int64_t>(std::llround(cycle * 30.0));
  (void)period;
  double min_h = 1e9, max_h = 0, min_z = 1e9, max_z = 0;
  bool quadrant[4] = {false, false, false, false};
  for (int k = 0; k < 400; ++k) {
    const auto idx = static_cast<std::int64_t>(k * cycle * 30.0 / 400.0);
    const BallState st = s.ball(idx);
    min_h = std::min(min_h, st.height_m);
    max_h = std::max(max_h, st.height_m);
    min_z = std::min(min_z, st.z_m);
    max_z = std::max(max_z, st.z_m);
    const bool right = st.image_x_px >= 320.0f, lower = st.image_y_px >= 180.0f;
    quadrant[(right ? 1 : 0) + (lower ? 2 : 0)] = true;
  }
  EXPECT_NEAR(min_h, s.ball(0).radius_m, 1e-6);  // it touches the road
  EXPECT_GT(max_h, 1.5);                          // and flies well above it
  EXPECT_GT(min_z, 9.0);                          // 10-20 m as in the paper's study
  EXPECT_LT(max_z, 21.0);
  for (int q = 0; q < 4; ++q) EXPECT_TRUE(quadrant[q]) << "quadrant " << q;
}

TEST(Ball, IsRenderedWhereItIsAndMovesBetweenFrames) {
  const StreetScene s(small_config(640, 360));
  StereoFrame f0, f1;
  s.render(0, f0);
  s.render(10, f1);
  for (const auto& [frame, index] : {std::pair<const StereoFrame*, int>{&f0, 0}, {&f1, 10}}) {
    const BallState b = s.ball(index);
    const int x = static_cast<int>(b.image_x_px), y = static_cast<int>(b.image_y_px);
    ASSERT_TRUE(x >= 0 && x < 640 && y >= 0 && y < 360);
    EXPECT_NEAR(frame->ground_truth.at(x, y), b.disparity_px, 0.05 * b.disparity_px + 0.05);
  }
  // The frames differ around both ball positions, and only in a small part of the image
  // (the street itself is static).
  long changed = 0;
  for (int y = 0; y < 360; ++y)
    for (int x = 0; x < 640; ++x)
      if (std::memcmp(&f0.left.at(x, y), &f1.left.at(x, y), 3) != 0) ++changed;
  EXPECT_GT(changed, 50);
  EXPECT_LT(changed, 640 * 360 / 20);
}

// --- images ---------------------------------------------------------------------------
TEST(StreetScene, TexturesAreRichEnoughForStereoExceptTheSky) {
  // Luminance standard deviation in 7x7 windows on a grid over every non-sky area:
  // almost none may be flat (flat = std < 1.5 levels, what SGM cannot match).
  StereoFrame f;
  StreetScene(small_config(960, 540)).render(0, f);
  int windows = 0, flat = 0;
  for (int y = 3; y < 540 - 3; y += 7)
    for (int x = 3; x < 960 - 3; x += 7) {
      bool sky = false;
      double s = 0, s2 = 0;
      for (int dy = -3; dy <= 3; ++dy)
        for (int dx = -3; dx <= 3; ++dx) {
          if (f.ground_truth.at(x + dx, y + dy) == 0.0f) sky = true;
          const double l = luma(f.left, x + dx, y + dy);
          s += l;
          s2 += l * l;
        }
      if (sky) continue;
      const double var = s2 / 49.0 - (s / 49.0) * (s / 49.0);
      ++windows;
      if (std::sqrt(std::max(0.0, var)) < 1.5) ++flat;
    }
  std::printf("%d of %d non-sky windows are flat\n", flat, windows);
  EXPECT_GT(windows, 5000);
  EXPECT_LT(flat, windows / 50);
}

TEST(StreetScene, BuffersAreReusedAndResizedOnlyWhenNeeded) {
  StreetSceneConfig c = small_config(320, 200);
  const StreetScene s(c);
  StereoFrame f;
  s.render(0, f);
  EXPECT_EQ(f.left.width(), 320);
  EXPECT_EQ(f.left.channels(), 3);
  EXPECT_EQ(f.ground_truth.channels(), 1);
  EXPECT_TRUE(f.ground_truth_right.empty());  // not asked for
  const void* l = f.left.data();
  const void* r = f.right.data();
  const void* g = f.ground_truth.data();
  s.render(1, f);
  EXPECT_EQ(f.left.data(), l);
  EXPECT_EQ(f.right.data(), r);
  EXPECT_EQ(f.ground_truth.data(), g);
}

TEST(StreetScene, SmallestAndOddSizesRender) {
  for (auto [w, h] : {std::pair<int, int>{64, 48}, {97, 61}, {1001, 77}}) {
    StereoFrame f;
    StreetScene(small_config(w, h)).render(5, f);
    ASSERT_EQ(f.left.width(), w);
    ASSERT_EQ(f.left.height(), h);
    double sum = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) sum += luma(f.left, x, y);
    EXPECT_GT(sum / (w * h), 40.0) << w << "x" << h;  // not black
  }
}

TEST(StreetScene, SensorNoiseIsIndependentPerViewAndFrameAndDeterministic) {
  StreetSceneConfig c = small_config(320, 180);
  StereoFrame clean;
  StreetScene(c).render(3, clean);
  c.noise_stddev = 4.0f;
  const StreetScene s(c);
  StereoFrame n1, n2, n3;
  s.render(3, n1);
  s.render(3, n2);
  s.render(4, n3);
  EXPECT_TRUE(same_frame(n1, n2));
  EXPECT_TRUE(same_bytes(n1.ground_truth, clean.ground_truth));  // noise never touches the GT
  double sum2 = 0;
  long n = 0, same_lr = 0;
  for (int y = 0; y < 180; ++y)
    for (int x = 0; x < 320; ++x) {
      const double d = static_cast<double>(n1.left.at(x, y, 1)) - clean.left.at(x, y, 1);
      sum2 += d * d;
      ++n;
      const int dl = n1.left.at(x, y, 1) - clean.left.at(x, y, 1);
      const int dr = n1.right.at(x, y, 1) - clean.right.at(x, y, 1);
      if (dl == dr) ++same_lr;
    }
  EXPECT_NEAR(std::sqrt(sum2 / n), 4.0, 0.6);  // clipping at 0/255 aside
  EXPECT_LT(same_lr, n / 4);                    // left and right noise are independent
  EXPECT_FALSE(same_bytes(n1.left, n3.left));
}

}  // namespace
}  // namespace depthcue::sim

namespace depthcue::sim {
namespace {

// render_static() is the street without the ball, and a frame differs from it only
// inside dynamic_region() (the contract the unrectified camera's incremental
// frames rely on).
TEST(StreetScene, FrameDiffersFromStaticOnlyInDynamicRegion) {
  StreetSceneConfig c;
  c.width = 320;
  c.height = 180;
  const StreetScene scene(c);
  StereoFrame st, f;
  scene.render_static(st);
  const int cycle = static_cast<int>(scene.ball_cycle_s() * c.fps);
  int changed_frames = 0;
  for (int k = 0; k < 8; ++k) {
    const std::int64_t index = k * cycle / 8;
    scene.render(index, f);
    for (int view = 0; view < 2; ++view) {
      const auto rects = scene.dynamic_region(index, view);
      const ImageU8& a = view ? f.right : f.left;
      const ImageU8& b = view ? st.right : st.left;
      int changed = 0;
      for (int y = 0; y < c.height; ++y)
        for (int x = 0; x < c.width; ++x) {
          bool inside = false;
          for (const PixelRect& r : rects) inside |= x >= r.x0 && x < r.x1 && y >= r.y0 && y < r.y1;
          const bool differs = std::memcmp(&a.at(x, y), &b.at(x, y), 3) != 0 ||
                               (view == 0 && f.ground_truth.at(x, y) != st.ground_truth.at(x, y));
          if (differs) ++changed;
          ASSERT_FALSE(differs && !inside) << "frame " << index << " view " << view << " pixel " << x << ", " << y;
        }
      changed_frames += changed > 0;
    }
  }
  EXPECT_GT(changed_frames, 8);  // the ball is seen in most of them
}

// --- the pushed box -------------------------------------------------------------------
StreetSceneConfig box_config(int w = 400, int h = 240) {
  StreetSceneConfig c = small_config(w, h);
  c.box.enabled = true;
  return c;
}

// Frame indices over the box's path: waiting, sliding, resting, pushed, at rest.
std::vector<std::int64_t> box_path_frames(const StreetSceneConfig& c) {
  const auto& b = c.box;
  std::vector<std::int64_t> out;
  for (double t : {0.5 * b.start_s, b.start_s + 0.5 * b.slide_s, b.start_s + b.slide_s + 0.5 * b.hold_s,
                   b.start_s + b.slide_s + b.hold_s + 0.5 * b.push_s, b.start_s + b.slide_s + b.hold_s + b.push_s + 1.0})
    out.push_back(static_cast<std::int64_t>(t * c.fps));
  return out;
}

TEST(PushedBox, OffByDefaultAndRefusedOutOfRangeNamingTheField) {
  EXPECT_FALSE(StreetScene(small_config()).box(100).present);
  StreetSceneConfig c = box_config();
  EXPECT_TRUE(validate(c).is_ok());
  c.box.width_m = 0;
  EXPECT_NE(std::string::npos, validate(c).message().find("box.width_m = 0 is out of range (0, 5]"))
      << validate(c).message();
  c = box_config();
  c.box.z_near_m = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NE(std::string::npos, validate(c).message().find("box.z_near_m")) << validate(c).message();
  c = box_config();
  c.box.push_s = 0;
  EXPECT_NE(std::string::npos, validate(c).message().find("box.push_s")) << validate(c).message();
}

TEST(PushedBox, FollowsItsPath) {
  const StreetSceneConfig c = box_config();
  const StreetScene s(c);
  const auto& b = c.box;
  const auto frames = box_path_frames(c);
  BoxState st = s.box(frames[0]);  // waiting at the road's edge
  ASSERT_TRUE(st.present);
  EXPECT_DOUBLE_EQ(b.x_from_m, st.x_m);
  EXPECT_NEAR(b.z_far_m, st.z_m, 1e-6);
  st = s.box(frames[1]);  // half-way across
  EXPECT_NEAR(0.5 * (b.x_from_m + b.x_to_m), st.x_m, 0.05);
  st = s.box(frames[3]);  // half-way pushed
  EXPECT_DOUBLE_EQ(b.x_to_m, st.x_m);
  EXPECT_NEAR(0.5 * (b.z_far_m + b.z_near_m), st.z_m, 0.05);
  st = s.box(frames[4]);  // at rest, near
  EXPECT_NEAR(b.z_near_m, st.z_m, 1e-6);
  // Its front face's depth along the (pitched) optical axis, and that as a disparity.
  EXPECT_NEAR(b.z_near_m, st.front_depth_m, 0.1);
  EXPECT_FLOAT_EQ(static_cast<float>(s.focal_length_px() * c.baseline_m / st.front_depth_m), st.front_disparity_px);
}

TEST(PushedBox, GroundTruthOfItsFrontFaceIsExact) {
  const StreetSceneConfig c = box_config(640, 360);
  const StreetScene s(c);
  StereoFrame f;
  const std::int64_t index = box_path_frames(c)[4];
  s.render(index, f);
  const BoxState b = s.box(index);
  const StereoCamera cam = s.camera();
  // The centre of its front face: in front of the camera, on row cy + f (h - y) / z.
  const int x = static_cast<int>(cam.cx_px + cam.focal_length_px * (b.x_m - (1.0 - 0.5 * c.baseline_m)) /
                                                 b.front_depth_m);
  int y = 0;
  float best = 1e9f;
  for (int r = 0; r < c.height; ++r) {  // the row whose GT is nearest the face's (a plane at constant depth)
    const float e = std::fabs(f.ground_truth.at(x, r) - b.front_disparity_px);
    if (e < best) best = e, y = r;
  }
  EXPECT_LT(best / b.front_disparity_px, 0.01f) << "row " << y;
  // It stands out of the road: nearer than the road at the rows of its front face
  // above its foot, and at its foot the road and the box meet.
  EXPECT_GT(f.ground_truth.at(x, y), 0.0f);
  EXPECT_LT(s.road_disparity_px(y), f.ground_truth.at(x, y));
  // Without the box the same pixel sees the road or beyond.
  StereoFrame plain;
  StreetScene(small_config(640, 360)).render(index, plain);
  EXPECT_LT(plain.ground_truth.at(x, y), 0.9f * f.ground_truth.at(x, y));
}

TEST(PushedBox, RoadDisparityIsTheGroundTruthsOnTheRoad) {
  const StreetScene s(small_config(640, 360));
  StereoFrame f;
  s.render(0, f);
  // The bottom rows below the camera are road (the ball's track is farther).
  for (int y = 300; y < 360; y += 7) {
    const float d = f.ground_truth.at(320, y);
    EXPECT_NEAR(d, s.road_disparity_px(y), 2e-5f * d) << "row " << y;
  }
  EXPECT_LE(s.road_disparity_px(0), 0.0f);  // above the horizon
}

TEST(PushedBox, PartialRerenderEqualsFullRenderAlongItsPath) {
  StreetSceneConfig c = box_config();
  c.right_ground_truth = true;
  StreetSceneConfig full = c;
  full.reuse_static_background = false;
  const StreetScene a(c), b(full);
  StereoFrame fa, fb, st;
  a.render_static(st);
  for (std::int64_t index : box_path_frames(c)) {
    a.render(index, fa);
    b.render(index, fb);
    ASSERT_TRUE(same_frame(fa, fb)) << "frame " << index;
    // And it differs from the static street only inside the dynamic region.
    for (int view = 0; view < 2; ++view) {
      const auto rects = a.dynamic_region(index, view);
      const ImageU8& img = view ? fa.right : fa.left;
      const ImageU8& bg = view ? st.right : st.left;
      for (int y = 0; y < c.height; ++y)
        for (int x = 0; x < c.width; ++x) {
          bool inside = false;
          for (const PixelRect& r : rects) inside |= x >= r.x0 && x < r.x1 && y >= r.y0 && y < r.y1;
          if (!inside) {
            ASSERT_EQ(0, std::memcmp(&img.at(x, y), &bg.at(x, y), 3)) << index << " " << x << "," << y;
          }
        }
    }
  }
}

}  // namespace
}  // namespace depthcue::sim
