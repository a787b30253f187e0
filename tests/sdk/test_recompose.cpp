// The recomposition (sec. 4): depth of field, local contrast, blend, unsharp mask
// of the depth buffer, desaturation; each effect on its own, and the errata.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "depthcue/cpu_reference.h"
#include "test_util.h"

namespace depthcue {
namespace {

using cpu::Decomposition;
using cpu::LabPlanes;

EffectSwitches only(bool dof, bool lc, bool usm, bool desat) { return {dof, lc, usm, desat}; }

// Focus by disparity at d0 = 60 px; with the default camera (f 1000 px, B 0.12 m),
// automatic scale and A = 100 mm, r = (0.1 / 0.12) |60 - d| px.
Params dof_params() {
  Params p;
  p.focus_mode = FocusMode::kDisparity;
  p.focus_disparity_px = 60.0f;
  p.aperture_mm = 100.0f;
  return p;
}
float disparity_for_radius(const Params& p, float r) {  // behind the focus plane
  const DofModel m = make_dof_model(p);
  return (m.inv_z0 - r / m.k_px) / m.inv_fb;
}

LabPlanes render(const LabPlanes& lab, const ImageF& disp, const Params& p, Decomposition* out_dec = nullptr) {
  ImageF d;
  cpu::sanitize_disparity(disp.cview(), d);
  Decomposition dec;
  cpu::decompose(lab, d, p, dec);
  LabPlanes out;
  cpu::recompose(lab, dec, p, out);
  if (out_dec) *out_dec = std::move(dec);
  return out;
}

// Standard deviation of the edge spread (the derivative of the profile) of the
// L plane along row y.
float edge_spread_std(const ImageF& L, int y) {
  double s = 0, sx = 0, sxx = 0;
  for (int x = 0; x + 1 < L.width(); ++x) {
    const double g = std::fabs(L.at(x + 1, y) - L.at(x, y));
    const double c = x + 0.5;
    s += g;
    sx += g * c;
    sxx += g * c * c;
  }
  const double mu = sx / s;
  return static_cast<float>(std::sqrt(std::max(0.0, sxx / s - mu * mu)));
}

LabPlanes edge_image(int w, int h) {
  return test::lab_from(w, h, [w](int x, int) { return px::Lab{x < w / 2 ? 20.0f : 80.0f, 0.0f, 0.0f}; });
}

TEST(DepthOfField, PixelsAtTheFocusDistanceAreUnchanged) {
  const int w = 61, h = 47;
  const LabPlanes lab = test::random_lab(w, h, 21);
  Params p = dof_params();
  p.effects = only(true, false, false, false);
  const ImageF disp = test::plane_from(w, h, [](int, int) { return 60.0f; });
  const LabPlanes out = render(lab, disp, p);
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) ASSERT_NEAR(out.plane(c).at(x, y), lab.plane(c).at(x, y), 2e-4f);
}

TEST(DepthOfField, EdgeBlurMatchesTheBlurRadius) {
  // The à trous pyramid at level k blurs with variance (4^k - 1) / 3 px^2: the
  // spread of a uniform blur of radius r = 2^k (std r / sqrt(3)) to within 15 %
  // for r >= 2. Tolerance stated: |std - r / sqrt 3| <= 15 % for r in [2, 24].
  const int w = 256, h = 9;
  const LabPlanes lab = edge_image(w, h);
  Params p = dof_params();
  p.effects = only(true, false, false, false);
  for (float r : {2.0f, 3.0f, 4.0f, 6.0f, 8.0f, 12.0f, 16.0f, 24.0f}) {
    const float d = disparity_for_radius(p, r);
    const ImageF disp = test::plane_from(w, h, [d](int, int) { return d; });
    const LabPlanes out = render(lab, disp, p);
    const float measured = edge_spread_std(out.L, h / 2);
    EXPECT_NEAR(measured / (r / std::sqrt(3.0f)), 1.0f, 0.15f) << "r = " << r << ", std " << measured;
  }
}

TEST(DepthOfField, BlurGrowsMonotonicallyWithDefocus) {
  // The corrected eq. 20. With the printed partial weight (eta - floor(eta)) the
  // blur jumps back inside every octave and this sweep fails.
  const int w = 256, h = 5;
  const LabPlanes lab = edge_image(w, h);
  Params p = dof_params();
  p.effects = only(true, false, false, false);
  float last = -1.0f;
  for (int k = 0; k <= 60; ++k) {
    const float r = 0.5f * std::pow(2.0f, k / 10.0f);  // 0.5 .. 32 px, 10 steps an octave
    const float d = disparity_for_radius(p, r);
    const ImageF disp = test::plane_from(w, h, [d](int, int) { return d; });
    const float s = edge_spread_std(render(lab, disp, p).L, h / 2);
    EXPECT_GE(s, last - 1e-4f) << "blur fell at r = " << r;
    last = s;
  }
  EXPECT_GT(last, 10.0f);
}

TEST(DepthOfField, DefocusedForegroundSpillsOverTheFocusedBackground) {
  // A near, defocused foreground (left, dark) against a focused background (right,
  // light), depth and colour edges together at x = 64. Screen-space DOF alone keeps
  // the background pixels at the edge perfectly sharp (r = 0), a hard silhouette;
  // with U_c deciding in front of the focus, the blur spreads over the background
  // beside the edge and fades out away from it.
  const int w = 128, h = 16;
  const LabPlanes lab = test::lab_from(w, h, [](int x, int) { return px::Lab{x < 64 ? 20.0f : 80.0f, 0.0f, 0.0f}; });
  Params p = dof_params();
  p.effects = only(true, false, false, false);
  const ImageF disp = test::plane_from(w, h, [](int x, int) { return x < 64 ? 100.0f : 60.0f; });
  Decomposition dec;
  ImageF d;
  cpu::sanitize_disparity(disp.cview(), d);
  cpu::decompose(lab, d, p, dec);
  LabPlanes with_removal, without;
  cpu::recompose(lab, dec, p, with_removal);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) dec.U_c.at(x, y) = dec.D_c.at(x, y);  // no removal
  cpu::recompose(lab, dec, p, without);
  const int y = 8;
  EXPECT_NEAR(without.L.at(64, y), 80.0f, 1e-3f) << "without removal the background edge stays sharp";
  EXPECT_LT(with_removal.L.at(64, y), 75.0f) << "with removal the foreground blur spills over";
  EXPECT_LT(with_removal.L.at(66, y), 80.0f - 1.0f);
  EXPECT_NEAR(with_removal.L.at(127, y), 80.0f, 1e-3f) << "far from the edge the background is sharp";
  // The spill-over fades monotonically with the distance from the edge.
  for (int x = 65; x < 100; ++x) EXPECT_GE(with_removal.L.at(x, y), with_removal.L.at(x - 1, y) - 1e-3f) << x;
}

TEST(Effects, AllOffPassesLabThrough) {
  const int w = 40, h = 30;
  const LabPlanes lab = test::random_lab(w, h, 1);
  const ImageF disp = test::plane_from(w, h, [](int x, int) { return x * 1.0f; });
  Params p = dof_params();
  p.effects = only(false, false, false, false);
  const LabPlanes out = render(lab, disp, p);
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) ASSERT_EQ(out.plane(c).at(x, y), lab.plane(c).at(x, y));
}

TEST(Effects, DesaturationLeavesLightnessAndFocusedPixelsAlone) {
  // Disparity falls from 90 (in front) to 0 (far): a, b shrink only behind the
  // focus plane, more with distance (the erratum of eq. 27: the printed beta
  // factor would desaturate the pixels just behind the focus most).
  const int w = 91, h = 8;
  const LabPlanes lab = test::lab_from(w, h, [](int, int) { return px::Lab{50.0f, 40.0f, -30.0f}; });
  const ImageF disp = test::plane_from(w, h, [](int x, int) { return 90.0f - x; });
  Params p = dof_params();
  p.effects = only(false, false, false, true);
  Decomposition dec;
  const LabPlanes out = render(lab, disp, p, &dec);
  const DofModel m = make_dof_model(p);
  for (int x = 0; x < w; ++x) {
    EXPECT_EQ(out.L.at(x, 4), 50.0f) << x;
    const float dc = dec.D_c.at(x, 4);
    if (px::in_front_of_focus(dc, m)) {
      EXPECT_EQ(out.a.at(x, 4), 40.0f) << "in front of / at the focus: untouched, x " << x;
      EXPECT_EQ(out.b.at(x, 4), -30.0f);
    } else {
      const float eta = px::defocus_level(px::blur_radius(dc, m));
      EXPECT_NEAR(out.a.at(x, 4), 40.0f / (1.0f + eta / p.xi), 1e-4f) << x;
    }
  }
  auto chroma = [&](int x) { return std::hypot(out.a.at(x, 4), out.b.at(x, 4)); };
  EXPECT_EQ(chroma(20), 50.0f);   // d = 70: in front
  EXPECT_LT(chroma(40), 50.0f);   // d = 50: just behind
  EXPECT_LT(chroma(60), chroma(40));
  EXPECT_LT(chroma(80), chroma(60));  // the farthest is the most desaturated
}

TEST(Effects, DepthUnsharpMaskChangesOnlyLightnessAtDepthEdges) {
  // Near (left) and far (right) objects of different colour, edge at x = 128.
  const int w = 256, h = 12;
  const LabPlanes lab = test::lab_from(w, h, [](int x, int) {
    return x < 128 ? px::Lab{50.0f, 40.0f, 20.0f} : px::Lab{50.0f, -40.0f, -20.0f};
  });
  const ImageF disp = test::plane_from(w, h, [](int x, int) { return x < 128 ? 40.0f : 10.0f; });
  Params p = dof_params();
  p.effects = only(false, false, true, false);
  p.rho = 2.0f;
  const LabPlanes out = render(lab, disp, p);
  for (int x = 0; x < w; ++x) {
    EXPECT_EQ(out.a.at(x, 6), lab.a.at(x, 6)) << x;
    EXPECT_EQ(out.b.at(x, 6), lab.b.at(x, 6)) << x;
  }
  EXPECT_GT(out.L.at(126, 6), 52.0f) << "near side of the depth edge lightened";
  EXPECT_LT(out.L.at(129, 6), 48.0f) << "far side darkened";
  // Beyond the transform's reach (62 px at 5 levels) nothing changes.
  EXPECT_NEAR(out.L.at(40, 6), 50.0f, 1e-4f);
  EXPECT_NEAR(out.L.at(220, 6), 50.0f, 1e-4f);
}

TEST(Effects, LocalContrastGainsActPerLevel) {
  // In focus (all beta = 1) with gamma = (0, 1, 1, ...): the output is the input
  // without its finest edge-avoiding detail, c_0 - B_d^0 (eq. 23 with the gain
  // inside the sum).
  const int w = 50, h = 40;
  const LabPlanes lab = test::random_lab(w, h, 9);
  const ImageF disp = test::plane_from(w, h, [](int, int) { return 60.0f; });
  Params p = dof_params();
  p.effects = only(false, true, false, false);
  for (int i = 0; i < kMaxLevels; ++i) p.gamma[i] = i == 0 ? 0.0f : 1.0f;
  Decomposition dec;
  const LabPlanes out = render(lab, disp, p, &dec);
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        ASSERT_NEAR(out.plane(c).at(x, y), lab.plane(c).at(x, y) - dec.B_d[0].plane(c).at(x, y), 2e-4f);
}

TEST(Effects, FarRegionLosesDetailInFocusRegionGainsContrast) {
  const int w = 128, h = 64;
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> n(-4.0f, 4.0f);
  // Two objects of different colour: focused (left), far (right). (Where a depth
  // edge has no colour edge the outline refinement takes it for border bleeding.)
  const LabPlanes lab = test::lab_from(w, h, [&](int x, int) {
    return x < 64 ? px::Lab{50.0f + n(rng), 20.0f, 0.0f} : px::Lab{50.0f + n(rng), -20.0f, 30.0f};
  });
  const ImageF disp = test::plane_from(w, h, [](int x, int) { return x < 64 ? 60.0f : 0.0f; });  // focus | far
  Params p = dof_params();
  p.effects = only(false, true, false, false);  // defaults: gammas > 1 at fine levels
  const LabPlanes out = render(lab, disp, p);
  auto var = [&](const ImageF& L, int x0, int x1) {
    double s = 0, ss = 0, k = 0;
    for (int y = 8; y < h - 8; ++y)
      for (int x = x0; x < x1; ++x) {
        s += L.at(x, y);
        ss += L.at(x, y) * L.at(x, y);
        ++k;
      }
    return ss / k - (s / k) * (s / k);
  };
  EXPECT_GT(var(out.L, 8, 50), 1.2 * var(lab.L, 8, 50)) << "in focus: contrast boosted";
  EXPECT_LT(var(out.L, 80, 120), 0.5 * var(lab.L, 80, 120)) << "far: dull and textureless";
}

TEST(Effects, BlendFollowsTheTanhWeight) {
  const int w = 40, h = 30;
  const LabPlanes lab = test::random_lab(w, h, 17);
  Params p = dof_params();
  const float d = disparity_for_radius(p, 1.6f);  // eta = log2 1.6: beta_0 = 0.32
  const ImageF disp = test::plane_from(w, h, [d](int, int) { return d; });
  p.effects = only(true, true, false, false);
  const LabPlanes both = render(lab, disp, p);
  p.effects = only(true, false, false, false);
  const LabPlanes dof = render(lab, disp, p);
  p.effects = only(false, true, false, false);
  const LabPlanes lc = render(lab, disp, p);
  const float th = px::contrast_blend_theta(px::level_beta(0, std::log2(1.6f)));
  ASSERT_GT(th, 0.05f);
  ASSERT_LT(th, 0.95f);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      ASSERT_NEAR(both.L.at(x, y), th * lc.L.at(x, y) + (1 - th) * dof.L.at(x, y), 5e-3f);
}

}  // namespace
}  // namespace depthcue
