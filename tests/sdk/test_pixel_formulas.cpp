// The shared per-pixel formulas: exp, colour conversion, beta, theta, desaturation.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "depthcue/pixel_formulas.h"

namespace depthcue {
namespace {

TEST(PixelFormulas, ExpNegMatchesStdExpToFloatRounding) {
  double worst = 0.0;
  for (float x = -87.0f; x <= 0.0f; x += 0.0137f) {
    const double ref = std::exp(static_cast<double>(x));
    const double rel = std::fabs(px::exp_neg(x) - ref) / ref;
    worst = std::max(worst, rel);
  }
  EXPECT_LT(worst, 3e-7);
  EXPECT_EQ(px::exp_neg(0.0f), 1.0f);
  EXPECT_EQ(px::exp_neg(-100.0f), 0.0f);   // below the normal range: 0 (flush to zero)
  EXPECT_EQ(px::exp_neg(-std::numeric_limits<float>::infinity()), 0.0f);
  EXPECT_EQ(px::exp_neg(std::numeric_limits<float>::quiet_NaN()), 0.0f);
  EXPECT_EQ(px::exp_neg(5.0f), 1.0f);       // clamped: the weights never exceed 1
}

TEST(PixelFormulas, RangeWeightHasNoSquareOnSigma) {
  // eq. 3: w = exp(-||d||^2 / sigma), not / sigma^2.
  EXPECT_NEAR(px::range_weight(4.0f, 1.0f / 2.0f), std::exp(-2.0f), 1e-7);
  EXPECT_FLOAT_EQ(px::level_sigma(3.0f, 0), 3.0f);
  EXPECT_FLOAT_EQ(px::level_sigma(3.0f, 4), 48.0f);  // doubles per level
}

TEST(PixelFormulas, BsplineTapsSumToOne) {
  float s = 0.0f;
  for (int k = -2; k <= 2; ++k) s += px::bspline_tap(k);
  EXPECT_FLOAT_EQ(s, 1.0f);
  EXPECT_FLOAT_EQ(px::bspline_tap(0), 6.0f / 16.0f);
  EXPECT_FLOAT_EQ(px::bspline_tap(-1), 4.0f / 16.0f);
  EXPECT_FLOAT_EQ(px::bspline_tap(2), 1.0f / 16.0f);
}

TEST(PixelFormulas, LabOfKnownColours) {
  px::Lab white = px::srgb8_to_lab(255, 255, 255);
  EXPECT_NEAR(white.L, 100.0f, 1e-3);
  EXPECT_NEAR(white.a, 0.0f, 1e-2);
  EXPECT_NEAR(white.b, 0.0f, 1e-2);
  px::Lab black = px::srgb8_to_lab(0, 0, 0);
  EXPECT_NEAR(black.L, 0.0f, 1e-4);
  // sRGB red in CIELAB D65: (53.24, 80.09, 67.20).
  px::Lab red = px::srgb8_to_lab(255, 0, 0);
  EXPECT_NEAR(red.L, 53.24f, 0.02);
  EXPECT_NEAR(red.a, 80.09f, 0.05);
  EXPECT_NEAR(red.b, 67.20f, 0.05);
  // Mid grey 128: L = 53.59.
  EXPECT_NEAR(px::srgb8_to_lab(128, 128, 128).L, 53.59f, 0.02);
}

TEST(PixelFormulas, EightBitRoundTripIsExact) {
  // Every 8-bit colour (in steps of 3 per channel, plus the extremes) survives
  // sRGB -> Lab -> sRGB unchanged: the "effects off" pass-through rests on this.
  std::vector<int> v;
  for (int i = 0; i < 255; i += 3) v.push_back(i);
  v.push_back(254);
  v.push_back(255);
  long long bad = 0, n = 0;
  for (int r : v)
    for (int g : v)
      for (int b : v) {
        std::uint8_t o[3];
        px::lab_to_srgb8(px::srgb8_to_lab(r, g, b), o[0], o[1], o[2]);
        bad += (o[0] != r) || (o[1] != g) || (o[2] != b);
        ++n;
      }
  EXPECT_EQ(bad, 0) << "of " << n;
  EXPECT_GT(n, 600000);
}

TEST(PixelFormulas, OutOfGamutLabIsClamped) {
  std::uint8_t r, g, b;
  px::lab_to_srgb8({120.0f, 0.0f, 0.0f}, r, g, b);
  EXPECT_EQ(r, 255);
  px::lab_to_srgb8({-10.0f, 0.0f, 0.0f}, r, g, b);
  EXPECT_EQ(r, 0);
  px::lab_to_srgb8({std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f}, r, g, b);  // no UB, no crash
  SUCCEED();
}

TEST(PixelFormulas, MissingDisparity) {
  EXPECT_TRUE(px::is_valid_disparity(0.0f));
  EXPECT_TRUE(px::is_valid_disparity(12.5f));
  EXPECT_FALSE(px::is_valid_disparity(-1.0f));
  EXPECT_FALSE(px::is_valid_disparity(-0.001f));
  EXPECT_FALSE(px::is_valid_disparity(std::numeric_limits<float>::infinity()));
  EXPECT_FALSE(px::is_valid_disparity(std::numeric_limits<float>::quiet_NaN()));
}

TEST(PixelFormulas, BetaFollowsTheCorrectedEquation20) {
  // r < 1 (eta' = 0): every level kept.
  for (int i = 0; i < 8; ++i) EXPECT_FLOAT_EQ(px::level_beta(i, px::defocus_level(0.5f)), 1.0f);
  // eta = 2.25: levels 0, 1 removed, level 2 weighted 1 - 0.25 = 0.75, the rest kept.
  const float eta = 2.25f;
  EXPECT_FLOAT_EQ(px::level_beta(0, eta), 0.0f);
  EXPECT_FLOAT_EQ(px::level_beta(1, eta), 0.0f);
  EXPECT_FLOAT_EQ(px::level_beta(2, eta), 0.75f);  // the printed eq. 20 gives 0.25 here
  EXPECT_FLOAT_EQ(px::level_beta(3, eta), 1.0f);
  // Within an octave the kept weight falls as eta grows (more blur).
  EXPECT_GT(px::level_beta(2, 2.1f), px::level_beta(2, 2.9f));
  EXPECT_FLOAT_EQ(px::defocus_level(8.0f), 3.0f);
}

TEST(PixelFormulas, ThetaBlendsLocalContrastIntoTheFocalPlane) {
  EXPECT_NEAR(px::contrast_blend_theta(1.0f), 0.5f * (1.0f + std::tanh(2.5f)), 1e-6);
  EXPECT_FLOAT_EQ(px::contrast_blend_theta(0.5f), 0.5f);
  EXPECT_LT(px::contrast_blend_theta(0.0f), 0.01f);
}

TEST(PixelFormulas, DesaturationGrowsWithDefocus) {
  EXPECT_FLOAT_EQ(px::desaturation_factor(0.0f, 2.0f), 1.0f);  // in focus: untouched
  EXPECT_FLOAT_EQ(px::desaturation_factor(2.0f, 2.0f), 0.5f);
  EXPECT_LT(px::desaturation_factor(3.0f, 2.0f), px::desaturation_factor(1.0f, 2.0f));
}

TEST(PixelFormulas, BlurRadiusIsZeroAtTheFocusPlane) {
  DofModel m{10.0f, 0.25f, 1.0f / 100.0f};  // z0 = 4 m; d0 = 25 px
  EXPECT_FLOAT_EQ(px::blur_radius(25.0f, m), 0.0f);
  EXPECT_FLOAT_EQ(px::blur_radius(0.0f, m), 10.0f * 0.25f);  // at infinity
  EXPECT_TRUE(px::in_front_of_focus(30.0f, m));
  EXPECT_TRUE(px::in_front_of_focus(25.0f, m));
  EXPECT_FALSE(px::in_front_of_focus(20.0f, m));
}

}  // namespace
}  // namespace depthcue
