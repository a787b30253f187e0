// The disparity decomposition (ALGORITHM.md, decomposition 3): gap filling with
// background, outline refinement of border bleeding, the underflow-safe numerics
// and the all-missing frame.
#include <gtest/gtest.h>

#include <cmath>

#include "depthcue/cpu_reference.h"
#include "test_util.h"

namespace depthcue {
namespace {

using cpu::Decomposition;
using cpu::LabPlanes;

// Scene: background (grey, disparity `bg`) with a foreground box (red, disparity
// `fg`) over x in [fx0, fx1), and a stereo shadow (missing disparity) of width
// `hole` to the right of it.
struct BoxScene {
  int w = 96, h = 48, fx0 = 30, fx1 = 50, hole = 8;
  float bg = 10.0f, fg = 40.0f;
  bool textured = true;
  LabPlanes lab() const {
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> n(-1.0f, 1.0f);
    return test::lab_from(w, h, [&](int x, int) {
      const float t = textured ? n(rng) : 0.0f;
      return x >= fx0 && x < fx1 ? px::Lab{45.0f + t, 60.0f, 40.0f} : px::Lab{60.0f + t, 0.0f, 0.0f};
    });
  }
  ImageF disparity() const {
    return test::plane_from(w, h, [&](int x, int) {
      if (x >= fx0 && x < fx1) return fg;
      if (x >= fx1 && x < fx1 + hole) return -1.0f;
      return bg;
    });
  }
};

Decomposition run(const LabPlanes& lab, const ImageF& disparity, const Params& p) {
  ImageF d;
  cpu::sanitize_disparity(disparity.cview(), d);
  Decomposition dec;
  cpu::decompose(lab, d, p, dec);
  return dec;
}

TEST(DisparityRefinement, StereoShadowFillsWithBackgroundNotForeground) {
  // The two shadow pixels next to the foreground have only foreground taps at
  // level 0 and are filled with it; the outline refinement (background colour,
  // background disparity around them) puts them back at the next levels.
  BoxScene s;
  Params p;
  const Decomposition dec = run(s.lab(), s.disparity(), p);
  for (int y = 0; y < s.h; ++y)
    for (int x = s.fx1; x < s.fx1 + s.hole; ++x)
      EXPECT_NEAR(dec.D_c.at(x, y), s.bg, 0.5f) << "hole pixel " << x << "," << y;
  // And the foreground stays foreground, away from its edges.
  for (int x = s.fx0 + 4; x < s.fx1 - 4; ++x) EXPECT_NEAR(dec.D_c.at(x, s.h / 2), s.fg, 0.5f);
}

TEST(DisparityRefinement, FillingIsSafeWhereEveryExponentUnderflows) {
  // Neighbours at 60 and 90 px: with sigma = 1 px^2 every exp(-(0 - d)^2 / sigma)
  // underflows float32; without subtracting the largest exponent the fill is 0/0.
  BoxScene s;
  s.bg = 60.0f;
  s.fg = 90.0f;
  Params p;
  p.sigma_disparity = 1.0f;
  const Decomposition dec = run(s.lab(), s.disparity(), p);
  for (int y = 0; y < s.h; ++y)
    for (int x = s.fx1; x < s.fx1 + s.hole; ++x) {
      ASSERT_TRUE(std::isfinite(dec.D_c.at(x, y))) << x << "," << y;
      EXPECT_NEAR(dec.D_c.at(x, y), s.bg, 0.5f) << x << "," << y;
    }
}

class BorderBleeding : public ::testing::TestWithParam<int> {};

TEST_P(BorderBleeding, MovesBackOntoTheImageEdge) {
  // The disparity edge lies `bleed` px right of the colour edge (the SGM's
  // smoothness bleeds the foreground into the background): the refinement moves
  // it back. epsilon = 0.1: the symmetric test k' > epsilon sees "similar colour,
  // different disparity" on both sides of a bleed; at 0.1 bleeds of 1..6 px go
  // back exactly, at the default 0.25 only 1 px does (next test), which is what
  // real SGBM maps favour (docs/ALGORITHM.md).
  BoxScene s;
  s.hole = 0;
  const int bleed = GetParam();
  ImageF disp = test::plane_from(s.w, s.h, [&](int x, int) {
    return (x >= s.fx0 && x < s.fx1 + bleed) ? s.fg : s.bg;
  });
  Params p;
  p.epsilon = 0.1f;
  const Decomposition dec = run(s.lab(), disp, p);
  const int y = s.h / 2;
  for (int x = s.fx1; x < s.fx1 + bleed; ++x)
    EXPECT_NEAR(dec.D_c.at(x, y), s.bg, 2.0f) << "bled pixel " << x << " not corrected";
  for (int x = s.fx1 - 6; x < s.fx1; ++x)
    EXPECT_NEAR(dec.D_c.at(x, y), s.fg, 2.0f) << "foreground pixel " << x << " eroded";

  // With the refinement disabled (epsilon = 1: k' never exceeds it) the bleeding stays.
  p.epsilon = 1.0f;
  const Decomposition plain = run(s.lab(), disp, p);
  EXPECT_GT(plain.D_c.at(s.fx1, y), 0.5f * (s.fg + s.bg)) << "the test scene must bleed";
}

INSTANTIATE_TEST_SUITE_P(Widths, BorderBleeding, ::testing::Values(1, 2, 3, 4, 6));

TEST(DisparityRefinement, DefaultEpsilonCorrectsAOnePixelBleed) {
  BoxScene s;
  s.hole = 0;
  ImageF disp = test::plane_from(s.w, s.h, [&](int x, int) { return (x >= s.fx0 && x <= s.fx1) ? s.fg : s.bg; });
  const Decomposition dec = run(s.lab(), disp, Params{});
  EXPECT_NEAR(dec.D_c.at(s.fx1, s.h / 2), s.bg, 2.0f);
  EXPECT_NEAR(dec.D_c.at(s.fx1 - 1, s.h / 2), s.fg, 2.0f);
}

TEST(DisparityRefinement, RefinedMapIsDenseWithinReach) {
  // 60 % random holes: everything is filled after 5 levels (reach 62 px).
  const int w = 70, h = 50;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  ImageF disp = test::plane_from(w, h, [&](int x, int) { return u(rng) < 0.6f ? -1.0f : 5.0f + x * 0.2f; });
  const Decomposition dec = run(test::random_lab(w, h, 2), disp, Params{});
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) ASSERT_GE(dec.D_c.at(x, y), 0.0f) << x << "," << y;
}

TEST(DisparityRefinement, HoleBeyondReachStaysMissing) {
  // One valid column at x = 0 and 1 level (reach 2 px): pixels farther than the
  // reach stay missing at the output, with the documented sentinel.
  const int w = 20, h = 8;
  ImageF disp = test::plane_from(w, h, [](int x, int) { return x == 0 ? 7.0f : -1.0f; });
  Params p;
  p.levels = 1;
  const Decomposition dec = run(test::random_lab(w, h, 1), disp, p);
  EXPECT_NEAR(dec.D_c.at(2, 3), 7.0f, 1e-5);
  EXPECT_EQ(dec.D_c.at(3, 3), px::kMissing);
  EXPECT_EQ(dec.D_c.at(19, 3), px::kMissing);
}

TEST(DisparityRefinement, AllMissingFrameStaysMissingWithoutNaN) {
  const int w = 31, h = 17;
  ImageF disp = test::plane_from(w, h, [](int x, int) {
    return x % 3 == 0 ? std::numeric_limits<float>::quiet_NaN()
                      : (x % 3 == 1 ? -5.0f : std::numeric_limits<float>::infinity());
  });
  const Decomposition dec = run(test::random_lab(w, h, 4), disp, Params{});
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      EXPECT_EQ(dec.D_c.at(x, y), px::kMissing);
      EXPECT_EQ(dec.U_c.at(x, y), px::kMissing);
    }
}

TEST(DisparityRefinement, SanitizeCountsAndMarks) {
  ImageF in = test::plane_from(4, 1, [](int x, int) {
    const float v[] = {3.0f, -0.5f, std::numeric_limits<float>::infinity(), 0.0f};
    return v[x];
  });
  ImageF out;
  EXPECT_EQ(cpu::sanitize_disparity(in.cview(), out), 2);
  EXPECT_EQ(out.at(0, 0), 3.0f);
  EXPECT_EQ(out.at(1, 0), px::kMissing);
  EXPECT_EQ(out.at(2, 0), px::kMissing);
  EXPECT_EQ(out.at(3, 0), 0.0f);  // zero disparity = infinitely far, valid
}

}  // namespace
}  // namespace depthcue
