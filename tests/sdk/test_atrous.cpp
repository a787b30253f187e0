// The à trous transforms (eq. 1-5): exact reconstruction, edge preservation,
// the level-to-level doubling of sigma, border handling.
#include <gtest/gtest.h>

#include <cmath>

#include "depthcue/cpu_reference.h"
#include "test_util.h"

namespace depthcue {
namespace {

using cpu::Decomposition;
using cpu::LabPlanes;

// Max |c_0 - (c_N + sum_i d_i)| over a plane.
float reconstruction_error(const ImageF& c0, const ImageF& cN, const std::array<LabPlanes, kMaxLevels>& d,
                           int plane, int levels) {
  float worst = 0.0f;
  for (int y = 0; y < c0.height(); ++y)
    for (int x = 0; x < c0.width(); ++x) {
      float s = cN.at(x, y);
      for (int i = levels - 1; i >= 0; --i) s += d[i].plane(plane).at(x, y);
      worst = std::max(worst, std::fabs(s - c0.at(x, y)));
    }
  return worst;
}

ImageF random_disparity(int w, int h, unsigned seed, float missing_fraction) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> d(0.0f, 60.0f), u(0.0f, 1.0f);
  return test::plane_from(w, h, [&](int, int) { return u(rng) < missing_fraction ? -1.0f : d(rng); });
}

TEST(Atrous, ExactReconstructionForEveryLevelCount) {
  // Odd size; every level count 1..8. Details are d_i = c_i - c_{i+1} (erratum of
  // eq. 4): with the printed sign the sum would give c_N - (c_0 - c_N), not c_0.
  const int w = 67, h = 41;
  const LabPlanes lab = test::random_lab(w, h, 7);
  ImageF disp;
  cpu::sanitize_disparity(random_disparity(w, h, 8, 0.2f).cview(), disp);
  for (int n = 1; n <= kMaxLevels; ++n) {
    Params p;
    p.levels = n;
    Decomposition dec;
    cpu::decompose(lab, disp, p, dec);
    // Float rounding: the telescoping sum of n differences of values up to 100
    // loses at most a few ulps of 100 (7.6e-6) per level.
    const float tol = 2e-5f * static_cast<float>(n + 1) * 10.0f;
    for (int c = 0; c < 3; ++c) {
      EXPECT_LE(reconstruction_error(lab.plane(c), dec.B_c.plane(c), dec.B_d, c, n), tol)
          << "weighted, levels " << n << " plane " << c;
      EXPECT_LE(reconstruction_error(lab.plane(c), dec.G_c.plane(c), dec.G_d, c, n), tol)
          << "unweighted, levels " << n << " plane " << c;
    }
    // The unweighted disparity decomposition reconstructs D_c wherever it is valid.
    float worst = 0.0f;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        ASSERT_GE(dec.D_c.at(x, y), 0.0f) << "D_c must be dense here (20 % random holes)";
        float s = dec.U_c.at(x, y);
        for (int i = n - 1; i >= 0; --i) s += dec.U_d[i].at(x, y);
        worst = std::max(worst, std::fabs(s - dec.D_c.at(x, y)));
      }
    EXPECT_LE(worst, tol) << "unweighted disparity, levels " << n;
  }
}

// A vertical step edge in L at x = 40 (30 | 70) with mild texture.
LabPlanes step_image(int w, int h) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> n(-0.5f, 0.5f);
  return test::lab_from(w, h, [&](int x, int) { return px::Lab{(x < 40 ? 30.0f : 70.0f) + n(rng), 0.0f, 0.0f}; });
}

// Fraction of the 40-unit step that remains between x = 38 and x = 41.
float step_kept(const ImageF& L, int y) { return (L.at(41, y) - L.at(38, y)) / 40.0f; }

TEST(Atrous, StepEdgeSurvivesTheWeightedTransformAndIsBlurredByTheUnweighted) {
  const int w = 80, h = 32;
  const LabPlanes lab = step_image(w, h);
  ImageF disp = test::plane_from(w, h, [](int, int) { return 10.0f; });
  Params p;  // defaults: 5 levels, sigma_image 40
  Decomposition dec;
  cpu::decompose(lab, disp, p, dec);
  const int y = h / 2;
  EXPECT_GT(step_kept(dec.B_c.L, y), 0.9f) << "edge-avoiding coarse image";
  EXPECT_LT(step_kept(dec.G_c.L, y), 0.3f) << "Gaussian coarse image";
  // ... while the fine texture on each side is smoothed away: differences between
  // rows, along the edge (the coarse levels' doubled sigma lets some of the step
  // leak in as a slow ramp across it, which this measure ignores).
  float tex_in = 0, tex_out = 0;
  for (int yy = 4; yy + 1 < h - 4; ++yy)
    for (int x = 5; x < 30; ++x) {
      tex_in += std::pow(lab.L.at(x, yy + 1) - lab.L.at(x, yy), 2.0f);
      tex_out += std::pow(dec.B_c.L.at(x, yy + 1) - dec.B_c.L.at(x, yy), 2.0f);
    }
  EXPECT_LT(tex_out, 0.05f * tex_in);
}

TEST(Atrous, SigmaDoublesFromLevelToLevel) {
  // A constant image of L = delta with one pixel of L = 0: after one level the
  // centre becomes (h_c * 0 + (1 - h_c) w delta) / (h_c + (1 - h_c) w), w the range
  // weight of the level. Solving for w gives sigma_i = -delta^2 / ln w.
  const int w = 81, h = 81, cx = 40, cy = 40;
  const float delta = 6.0f, sigma0 = 20.0f;
  LabPlanes lab = test::lab_from(w, h, [&](int x, int y) {
    return px::Lab{(x == cx && y == cy) ? 0.0f : delta, 0.0f, 0.0f};
  });
  ImageF disp = test::plane_from(w, h, [](int, int) { return 5.0f; });
  const float hc = px::bspline_tap(0) * px::bspline_tap(0);
  for (int level = 0; level < 5; ++level) {
    LabPlanes next;
    ImageF dnext;
    cpu::joint_level(lab, disp, level, sigma0, 1.0f, 0.25f, next, dnext);
    const float v = next.L.at(cx, cy) / delta;  // = (1-hc) w / (hc + (1-hc) w)
    const float wgt = v * hc / ((1.0f - hc) * (1.0f - v));
    const float sigma = -delta * delta / std::log(wgt);
    EXPECT_NEAR(sigma / (sigma0 * std::ldexp(1.0f, level)), 1.0f, 1e-3) << "level " << level;
  }
}

TEST(Atrous, TapsOutsideTheImageAreSkipped) {
  // A constant image stays constant up to the border at every level (the 1/k
  // normalisation makes skipping exact), weighted and unweighted.
  const int w = 13, h = 9;  // smaller than the reach of level 3 (spacing 8)
  LabPlanes lab = test::lab_from(w, h, [](int, int) { return px::Lab{42.0f, -3.0f, 7.0f}; });
  ImageF disp = test::plane_from(w, h, [](int, int) { return 12.0f; });
  Params p;
  p.levels = 6;
  Decomposition dec;
  cpu::decompose(lab, disp, p, dec);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      EXPECT_NEAR(dec.B_c.L.at(x, y), 42.0f, 1e-4);
      EXPECT_NEAR(dec.G_c.a.at(x, y), -3.0f, 1e-4);
      EXPECT_NEAR(dec.G_c.b.at(x, y), 7.0f, 1e-4);
      EXPECT_NEAR(dec.D_c.at(x, y), 12.0f, 1e-4);
      EXPECT_NEAR(dec.U_c.at(x, y), 12.0f, 1e-4);
    }
}

TEST(Atrous, UnweightedLevelIsTheNormalisedBspline) {
  // One level on an impulse gives the 2-D B-spline at spacing 2^level.
  const int w = 33, h = 33;
  ImageF in = test::plane_from(w, h, [](int x, int y) { return (x == 16 && y == 16) ? 256.0f : 0.0f; });
  ImageF out, tmp;
  cpu::unweighted_level(in, 2, out, tmp);
  EXPECT_FLOAT_EQ(out.at(16, 16), 256.0f * 0.375f * 0.375f);
  EXPECT_FLOAT_EQ(out.at(20, 16), 256.0f * 0.25f * 0.375f);
  EXPECT_FLOAT_EQ(out.at(24, 24), 256.0f * 0.0625f * 0.0625f);
  EXPECT_FLOAT_EQ(out.at(17, 16), 0.0f);  // not a tap at spacing 4
  // The masked variant agrees where nothing is missing.
  ImageF masked;
  cpu::unweighted_level_masked(in, 2, masked);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) EXPECT_NEAR(masked.at(x, y), out.at(x, y), 1e-5);
}

}  // namespace
}  // namespace depthcue
