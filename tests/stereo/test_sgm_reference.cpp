// The scalar reference SGM held to docs/STEREO.md: census bits, costs, the path
// recurrence, and the behaviour of the whole chain on synthetic pairs with a
// known disparity.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "depthcue/pixel_formulas.h"
#include "depthcue/stereo/sgm_formulas.h"
#include "depthcue/stereo/refine.h"
#include "depthcue/stereo/sgm_reference.h"
#include "stereo_test_util.h"

namespace depthcue::stereo {
namespace {

using test::make_pair;

SgmParams base_params(int n = 32) {
  SgmParams p;
  p.num_disparities = n;
  p.min_disparity = 0;
  return p;
}

// Fraction of pixels (inside a margin) whose disparity is within `tol` of the truth.
double fraction_correct(const ImageF& d, const ImageF& truth, float tol, int margin) {
  long ok = 0, n = 0;
  for (int y = margin; y < d.height() - margin; ++y)
    for (int x = margin; x < d.width() - margin; ++x) {
      ++n;
      if (d.at(x, y) >= 0 && std::fabs(d.at(x, y) - truth.at(x, y)) <= tol) ++ok;
    }
  return static_cast<double>(ok) / static_cast<double>(n);
}

TEST(Census, NineBySevenBitsAreNeighbourLessThanCentreInRowOrder) {
  // A window whose neighbours are all above the centre except one chosen pixel.
  for (int chosen = 0; chosen < 62; ++chosen) {
    auto at = [&](int dx, int dy) -> std::uint32_t {
      if (dx == 0 && dy == 0) return 100;
      int idx = (dy + 3) * 9 + (dx + 4);
      if (idx > 31) --idx;  // skip the centre (index 31 of 63)
      return idx == chosen ? 50u : 200u;
    };
    const std::uint64_t c = sgm::census_9x7(at);
    EXPECT_EQ(c, std::uint64_t{1} << (61 - chosen)) << "neighbour " << chosen;
  }
  // Equal values give 0 bits (strictly less).
  EXPECT_EQ(sgm::census_9x7([](int, int) { return 7u; }), 0u);
}

TEST(Census, CentreSymmetricComparesMirroredPairs) {
  // I(p+o) < I(p-o) for the first-half offsets: a ramp increasing in x and y sets
  // every bit (the first half lies up/left).
  auto ramp = [](int dx, int dy) -> std::uint32_t { return static_cast<std::uint32_t>(100 + dx + 10 * dy); };
  EXPECT_EQ(sgm::census_cs_9x7(ramp), (std::uint64_t{1} << 31) - 1);
  auto flat = [](int, int) -> std::uint32_t { return 5; };
  EXPECT_EQ(sgm::census_cs_9x7(flat), 0u);
}

TEST(Census, EdgesAreReplicated) {
  Image<std::uint16_t> g(5, 4, 1);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 5; ++x) g.at(x, y) = static_cast<std::uint16_t>(x * 10 + y);
  ref::CensusImage c;
  ref::census(g, CensusType::k9x7, &c);
  // Corner pixel (0, 0): neighbours at clamped coordinates.
  auto at = [&](int dx, int dy) -> std::uint32_t {
    return g.at(std::clamp(dx, 0, 4), std::clamp(dy, 0, 3));
  };
  EXPECT_EQ(c.at(0, 0), sgm::census_9x7(at));
}

TEST(Cost, HammingDistanceOrAThirdOfTheCensusOutside) {
  EXPECT_EQ(sgm::matching_cost(0b1011, 0b0001, true, 62), 2);
  EXPECT_EQ(sgm::matching_cost(0b1011, 0b0001, false, 62), 20);
  EXPECT_EQ(sgm::matching_cost(0b1011, 0b0001, false, 31), 10);
  ref::CensusImage l(4, 1, 1), r(4, 1, 1);
  for (int x = 0; x < 4; ++x) {
    l.at(x, 0) = 0xFull << x;
    r.at(x, 0) = 0x3ull << x;
  }
  ref::Volume<std::uint8_t> c;
  ref::cost_volume(l, r, -1, 3, 62, &c);
  // x = 3, k = 0: d = -1 -> xr = 4, outside.
  EXPECT_EQ(c.at(3, 0)[0], 20);
  // x = 2, k = 1: d = 0 -> xr = 2.
  EXPECT_EQ(c.at(2, 0)[1], sgm::popcount64(l.at(2, 0) ^ r.at(2, 0)));
  // x = 0, k = 2: d = 1 -> xr = -1, outside.
  EXPECT_EQ(c.at(0, 0)[2], 20);
}

TEST(Aggregation, OnePathFollowsTheRecurrence) {
  // One row, 3 disparities, the -> path only: hand-computed recurrence.
  ref::Volume<std::uint8_t> cost;
  cost.resize(3, 1, 3);
  const int c[3][3] = {{5, 0, 9}, {7, 7, 0}, {1, 9, 9}};
  for (int x = 0; x < 3; ++x)
    for (int k = 0; k < 3; ++k) cost.at(x, 0)[k] = static_cast<std::uint8_t>(c[x][k]);
  SgmParams p = base_params(16);
  p.p1 = 2;
  p.p2 = 6;
  Image<std::uint16_t> grey(3, 1, 1);
  grey.fill(0);
  const ref::PathDir right{1, 0};
  ref::Volume<std::uint16_t> s;
  ref::aggregate(cost, grey, false, p, &right, 1, &s);
  // x = 0: L = C.
  EXPECT_EQ(s.at(0, 0)[0], 5);
  EXPECT_EQ(s.at(0, 0)[1], 0);
  EXPECT_EQ(s.at(0, 0)[2], 9);
  // x = 1: prev = {5, 0, 9}, m = 0:
  //  k0: 7 + min(5, 0 + 2, 0 + 6) - 0 = 9;  k1: 7 + min(0, 5+2, 9+2, 6) = 7;  k2: 0 + min(9, 0+2, 6) = 2
  EXPECT_EQ(s.at(1, 0)[0], 9);
  EXPECT_EQ(s.at(1, 0)[1], 7);
  EXPECT_EQ(s.at(1, 0)[2], 2);
  // x = 2: prev = {9, 7, 2}, m = 2:
  //  k0: 1 + min(9, 7+2, 2+6) - 2 = 7;  k1: 9 + min(7, 9+2, 2+2, 8) - 2 = 11;  k2: 9 + min(2, 9, 8) - 2 = 9
  EXPECT_EQ(s.at(2, 0)[0], 7);
  EXPECT_EQ(s.at(2, 0)[1], 11);
  EXPECT_EQ(s.at(2, 0)[2], 9);
}

TEST(Aggregation, SumOfPathsIsTheSumOfEachPath) {
  auto pair = make_pair(40, 23, 3, 6, 11);
  Image<std::uint16_t> gl, gr;
  to_grey(StereoImage::from(pair.left.view()), &gl);
  to_grey(StereoImage::from(pair.right.view()), &gr);
  ref::CensusImage cl, cr;
  ref::census(gl, CensusType::k9x7, &cl);
  ref::census(gr, CensusType::k9x7, &cr);
  ref::Volume<std::uint8_t> cost;
  ref::cost_volume(cl, cr, 0, 16, 62, &cost);
  SgmParams p = base_params(16);
  ref::Volume<std::uint16_t> all, one;
  ref::aggregate(cost, gl, false, p, ref::kPaths8, 8, &all);
  std::vector<long> total(all.v.size(), 0);
  for (int i = 0; i < 8; ++i) {
    ref::aggregate(cost, gl, false, p, &ref::kPaths8[i], 1, &one);
    for (std::size_t j = 0; j < one.v.size(); ++j) total[j] += one.v[j];
    // Each path is bounded by C + P2.
    for (std::size_t j = 0; j < one.v.size(); ++j) ASSERT_LE(one.v[j], 62 + p.p2);
  }
  for (std::size_t j = 0; j < all.v.size(); ++j) ASSERT_EQ(all.v[j], total[j]) << j;
}

TEST(AdaptiveP2, FormulaAndBounds) {
  EXPECT_EQ(sgm::adaptive_p2(10, 120, 16, 0), 120);
  EXPECT_EQ(sgm::adaptive_p2(10, 120, 16, 16), 60);
  EXPECT_EQ(sgm::adaptive_p2(10, 120, 16, 255), 10);  // never below P1
}

TEST(ReferenceSgm, RecoversAKnownDisparityField) {
  auto pair = make_pair(160, 96, 5, 14, 1);
  SgmParams p = base_params(32);
  ImageF d, conf;
  ASSERT_TRUE(ref::compute(StereoImage::from(pair.left.view()), StereoImage::from(pair.right.view()), p, &d, &conf)
                  .is_ok());
  EXPECT_GT(fraction_correct(d, pair.truth, 0.5f, 8), 0.90);
  // Confidence is 0 exactly where rejected, in [0, 1] elsewhere.
  for (int y = 0; y < d.height(); ++y)
    for (int x = 0; x < d.width(); ++x) {
      if (d.at(x, y) == px::kMissing) {
        EXPECT_EQ(conf.at(x, y), 0.0f);
      } else {
        EXPECT_GE(conf.at(x, y), 0.0f);
        EXPECT_LE(conf.at(x, y), 1.0f);
      }
    }
}

TEST(ReferenceSgm, NegativeMinimumDisparity) {
  // The right view shifted the other way: d = -6, searched in [-16, 15].
  auto pair = make_pair(160, 96, 5, 12, 2);
  ImageU8 r(160, 96, 1);
  for (int y = 0; y < 96; ++y)
    for (int x = 0; x < 160; ++x) r.at(x, y) = pair.left.at(std::clamp(x - 6, 0, 159), y);
  SgmParams p = base_params(32);
  p.min_disparity = -16;
  ImageF d;
  ASSERT_TRUE(ref::compute(StereoImage::from(pair.left.view()), StereoImage::from(r.view()), p, &d, nullptr).is_ok());
  long neg = 0, n = 0;
  for (int y = 8; y < 88; ++y)
    for (int x = 8; x < 140; ++x) {
      ++n;
      if (std::fabs(d.at(x, y) + 6.0f) <= 0.5f) ++neg;
    }
  EXPECT_GT(static_cast<double>(neg) / n, 0.9);
}

TEST(ReferenceSgm, SixteenBitInputGivesTheSameMapAsEightBit) {
  auto pair = make_pair(96, 64, 4, 9, 3);
  Image<std::uint16_t> l16(96, 64, 1), r16(96, 64, 1);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 96; ++x) {
      l16.at(x, y) = static_cast<std::uint16_t>(pair.left.at(x, y) * 256 + 17);
      r16.at(x, y) = static_cast<std::uint16_t>(pair.right.at(x, y) * 256 + 17);
    }
  for (bool adaptive : {false, true}) {
    SgmParams p = base_params(16);
    p.adaptive_p2 = adaptive;
    ImageF d8, d16;
    ASSERT_TRUE(
        ref::compute(StereoImage::from(pair.left.view()), StereoImage::from(pair.right.view()), p, &d8, nullptr).is_ok());
    ASSERT_TRUE(ref::compute(StereoImage::from(l16.view()), StereoImage::from(r16.view()), p, &d16, nullptr).is_ok());
    EXPECT_EQ(test::first_difference(d8.data(), d16.data(), d8.stride() * d8.height(), static_cast<int>(d8.stride())),
              "");
  }
}

TEST(ReferenceSgm, RgbIsMatchedThroughLuma) {
  auto pair = make_pair(64, 40, 3, 7, 4);
  ImageU8 lc(64, 40, 3), rc(64, 40, 3), lg(64, 40, 1), rg(64, 40, 1);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 64; ++x) {
      const std::uint8_t a = pair.left.at(x, y), b = pair.right.at(x, y);
      lc.at(x, y, 0) = a;
      lc.at(x, y, 1) = static_cast<std::uint8_t>(255 - a);
      lc.at(x, y, 2) = static_cast<std::uint8_t>(a / 2);
      rc.at(x, y, 0) = b;
      rc.at(x, y, 1) = static_cast<std::uint8_t>(255 - b);
      rc.at(x, y, 2) = static_cast<std::uint8_t>(b / 2);
      lg.at(x, y) = static_cast<std::uint8_t>(sgm::luma8(a, 255 - a, a / 2));
      rg.at(x, y) = static_cast<std::uint8_t>(sgm::luma8(b, 255 - b, b / 2));
    }
  SgmParams p = base_params(16);
  ImageF dc, dg;
  ASSERT_TRUE(ref::compute(StereoImage::from(lc.view()), StereoImage::from(rc.view()), p, &dc, nullptr).is_ok());
  ASSERT_TRUE(ref::compute(StereoImage::from(lg.view()), StereoImage::from(rg.view()), p, &dg, nullptr).is_ok());
  EXPECT_EQ(test::first_difference(dc.data(), dg.data(), dc.stride() * dc.height(), static_cast<int>(dc.stride())), "");
}

TEST(ReferenceSgm, UniquenessRatioRejectsAmbiguousMatches) {
  // Winner-takes-all on a hand-made volume: pixel 0 has one clear minimum,
  // pixel 1 two nearly equal minima 5 apart, pixel 2 a minimum and its direct
  // neighbour (never a reason to reject).
  ref::Volume<std::uint16_t> s;
  s.resize(3, 1, 16);
  for (int x = 0; x < 3; ++x)
    for (int k = 0; k < 16; ++k) s.at(x, 0)[k] = 500;
  s.at(0, 0)[7] = 100;
  s.at(1, 0)[3] = 100;
  s.at(1, 0)[8] = 105;
  s.at(2, 0)[10] = 100;
  s.at(2, 0)[11] = 101;
  SgmParams p = base_params(16);
  ref::WtaResult w;
  p.uniqueness_ratio = 0;
  ref::winner_takes_all(s, p, &w);
  EXPECT_EQ(w.best.at(0, 0), 7);
  EXPECT_EQ(w.best.at(1, 0), 3);
  EXPECT_EQ(w.best.at(2, 0), 10);
  p.uniqueness_ratio = 10;
  ref::winner_takes_all(s, p, &w);
  EXPECT_EQ(w.best.at(0, 0), 7);
  EXPECT_EQ(w.best.at(1, 0), -1) << "105 * 90 < 100 * 100: ambiguous";
  EXPECT_EQ(w.disparity.at(1, 0), px::kMissing);
  EXPECT_EQ(w.best.at(2, 0), 10) << "a direct neighbour is not a competitor";
  // Confidence = (s2 - s0) / s2.
  EXPECT_FLOAT_EQ(w.confidence.at(0, 0), 400.0f / 500.0f);
  EXPECT_FLOAT_EQ(w.confidence.at(1, 0), 5.0f / 105.0f);
  // The rule itself.
  EXPECT_TRUE(sgm::is_unique(100, 120, 15));   // 120 * 85 = 10200 >= 10000
  EXPECT_FALSE(sgm::is_unique(100, 117, 15));  // 117 * 85 = 9945 < 10000
  EXPECT_TRUE(sgm::is_unique(100, 0xFFFFFFFFu, 50));

  // On a pair without any true match (independent noise) the test rejects much.
  ImageU8 l(96, 48, 1), r(96, 48, 1);
  std::mt19937 rng(3);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 96; ++x) {
      l.at(x, y) = static_cast<std::uint8_t>(rng());
      r.at(x, y) = static_cast<std::uint8_t>(rng());
    }
  p = base_params(32);
  p.lr_check = false;
  p.median = false;
  ref::Intermediates m0, m1;
  ImageF d;
  p.uniqueness_ratio = 0;
  ASSERT_TRUE(ref::compute(StereoImage::from(l.view()), StereoImage::from(r.view()), p, &d, nullptr, &m0).is_ok());
  p.uniqueness_ratio = 15;
  ASSERT_TRUE(ref::compute(StereoImage::from(l.view()), StereoImage::from(r.view()), p, &d, nullptr, &m1).is_ok());
  long rej0 = 0, rej1 = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 96; ++x) {
      rej0 += m0.wta.best.at(x, y) < 0;
      rej1 += m1.wta.best.at(x, y) < 0;
    }
  EXPECT_EQ(rej0, 0) << "u = 0 rejects nothing";
  EXPECT_GT(rej1, 96 * 48 / 10) << "u = 15 rejects a good part of pure noise";
}

// A near surface (disparity dn) at the left border, columns [0, x1), in front of a
// far one (df); the near surface's texture has `contrast` grey levels over a base
// of 96, the far one's the full range. The near surface's first dn columns have
// their match outside the right image.
struct BorderScene {
  ImageU8 left, right;
  static constexpr int w = 160, h = 96, dn = 20, df = 4, x1 = 48, y0 = 16, y1 = 80;
};
BorderScene border_scene(int contrast, std::uint32_t seed) {
  BorderScene sc;
  constexpr int w = BorderScene::w, h = BorderScene::h, dn = BorderScene::dn, df = BorderScene::df;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> full(0, 255), low(0, contrast);
  // The far texture spans the left view's columns shifted by df and the right
  // view's by 2 df (w + 2 df a row).
  constexpr int fw = w + 2 * df;
  std::vector<std::uint8_t> near_tex(static_cast<std::size_t>(w) * h), far_tex(static_cast<std::size_t>(fw) * h);
  for (auto& v : near_tex) v = static_cast<std::uint8_t>(96 + low(rng));
  for (auto& v : far_tex) v = static_cast<std::uint8_t>(full(rng));
  auto in_near = [&](int x, int y) { return x >= 0 && x < BorderScene::x1 && y >= BorderScene::y0 && y < BorderScene::y1; };
  sc.left.resize(w, h, 1);
  sc.right.resize(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      sc.left.at(x, y) = in_near(x, y) ? near_tex[static_cast<std::size_t>(y) * w + x]
                                       : far_tex[static_cast<std::size_t>(y) * fw + x + df];
      // The right camera sees left pixel x at x - d: the near surface where x + dn
      // is one of its pixels, the far one behind it elsewhere.
      sc.right.at(x, y) = in_near(x + dn, y) ? near_tex[static_cast<std::size_t>(y) * w + x + dn]
                                             : far_tex[static_cast<std::size_t>(y) * fw + x + 2 * df];
    }
  return sc;
}

struct BandStats {
  double far = 0;          ///< band pixels valid and within 1.5 px of the far surface
  double near_filled = 0;  ///< band pixels within 1.5 px of the near surface after the background fill
  double beside_ok = 0;    ///< matchable near pixels within 0.5 px
};
// The chain on the scene; with `outside` >= 0 the outside costs are replaced by it.
BandStats border_stats(const BorderScene& sc, int outside) {
  using S = BorderScene;
  SgmParams p = base_params(32);
  ImageF d, filled;
  ref::Intermediates m;
  EXPECT_TRUE(ref::compute(StereoImage::from(sc.left.view()), StereoImage::from(sc.right.view()), p, &d, nullptr, &m)
                  .is_ok());
  if (outside >= 0) {
    for (int y = 0; y < S::h; ++y)
      for (int x = 0; x < S::w; ++x)
        for (int k = x + 1; k < p.num_disparities; ++k) m.cost.at(x, y)[k] = static_cast<std::uint8_t>(outside);
    ref::aggregate(m.cost, m.grey_left, false, p, ref::kPaths8, 8, &m.sum);
    ref::winner_takes_all(m.sum, p, &m.wta);
    ref::finish(m.wta, p, &d, nullptr);
  }
  background_fill(d.cview(), &filled);
  long band = 0, far = 0, near_filled = 0, beside = 0, beside_ok = 0;
  for (int y = S::y0 + 4; y < S::y1 - 4; ++y) {
    for (int x = 0; x < S::dn - 2; ++x) {
      ++band;
      far += d.at(x, y) >= 0 && std::fabs(d.at(x, y) - S::df) <= 1.5f;
      near_filled += std::fabs(filled.at(x, y) - S::dn) <= 1.5f;
    }
    for (int x = S::dn + 4; x < S::x1 - 4; ++x) {
      ++beside;
      beside_ok += std::fabs(d.at(x, y) - S::dn) <= 0.5f;
    }
  }
  return {static_cast<double>(far) / band, static_cast<double>(near_filled) / band,
          static_cast<double>(beside_ok) / beside};
}

TEST(ReferenceSgm, ANearSurfaceAtTheLeftBorderTakesItsDepthFromBesideIt) {
  // A weakly textured near surface (2 grey levels) at the border, eight textures.
  // With a third of the census length as the outside cost the band is rejected and
  // filled from the near surface on every one. The census length (the old rule,
  // replayed on the same cost volume) leaves most of the band with a wrong disparity
  // that passes the left-right check, so the fill cannot reach it, on most of them
  // (7 of these 8 when this was written).
  int old_fails = 0;
  for (std::uint32_t seed = 1; seed <= 8; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const BorderScene sc = border_scene(2, seed);
    const BandStats now = border_stats(sc, -1), old = border_stats(sc, 62);
    EXPECT_GT(now.beside_ok, 0.9) << "where it matches, the near surface is found";
    EXPECT_LT(now.far, 0.05) << "the band is not taken for the far surface";
    EXPECT_GT(now.near_filled, 0.9) << "filled, the band takes the near surface beside it";
    old_fails += old.near_filled < 0.8;
  }
  EXPECT_GE(old_fails, 4) << "the scenes show the failure of the old rule";
}

TEST(ReferenceSgm, LeftRightCheckRejectsTheOcclusionShadow) {
  auto pair = make_pair(160, 96, 4, 16, 5);
  SgmParams p = base_params(32);
  p.median = false;
  ImageF with, without;
  p.lr_check = true;
  ASSERT_TRUE(ref::compute(StereoImage::from(pair.left.view()), StereoImage::from(pair.right.view()), p, &with, nullptr)
                  .is_ok());
  p.lr_check = false;
  ASSERT_TRUE(
      ref::compute(StereoImage::from(pair.left.view()), StereoImage::from(pair.right.view()), p, &without, nullptr)
          .is_ok());
  // The shadow: left pixels just left of the foreground, 12 px wide, are seen by
  // the left camera only.
  const int x0 = 160 / 3, y0 = 96 / 4, y1 = 3 * 96 / 4;
  long rejected = 0, total = 0, wrong_without = 0;
  for (int y = y0 + 4; y < y1 - 4; ++y)
    for (int x = x0 - 10; x < x0 - 2; ++x) {
      ++total;
      rejected += with.at(x, y) == px::kMissing;
      wrong_without += without.at(x, y) >= 0 && std::fabs(without.at(x, y) - 4.0f) > 1.0f;
    }
  EXPECT_GT(static_cast<double>(rejected) / total, 0.6) << "the LR check rejects most of the shadow";
  // Outside the shadow it keeps what is right.
  long kept = 0, n = 0;
  for (int y = 10; y < 86; ++y)
    for (int x = 90; x < 150; ++x) {
      if (x >= 2 * 160 / 3 - 1 && x < 2 * 160 / 3 + 2) continue;
      ++n;
      kept += with.at(x, y) >= 0;
    }
  EXPECT_GT(static_cast<double>(kept) / n, 0.9);
  (void)wrong_without;
}

TEST(ReferenceSgm, MedianRemovesAnIsolatedOutlierAndKeepsHoles) {
  ref::WtaResult w;
  w.best.resize(5, 5, 1);
  w.disparity.resize(5, 5, 1);
  w.confidence.resize(5, 5, 1);
  w.right_best.resize(5, 5, 1);
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 5; ++x) {
      w.best.at(x, y) = 3;
      w.disparity.at(x, y) = 3.0f;
      w.confidence.at(x, y) = 0.5f;
    }
  w.disparity.at(2, 2) = 20.0f;
  w.best.at(2, 2) = 20;
  w.best.at(4, 4) = -1;  // rejected
  w.disparity.at(4, 4) = px::kMissing;
  SgmParams p = base_params(32);
  p.lr_check = false;
  p.median = true;
  p.speckle_window = 0;
  ImageF d, c;
  ref::finish(w, p, &d, &c);
  EXPECT_EQ(d.at(2, 2), 3.0f);
  EXPECT_EQ(d.at(4, 4), px::kMissing);
  EXPECT_EQ(c.at(4, 4), 0.0f);
  EXPECT_EQ(c.at(1, 1), 0.5f);
}

TEST(ReferenceSgm, SpeckleFilterRemovesSmallRegionsOnly) {
  // A 12x10 map: a 2x2 blob at 9 px inside a large region at 3 px, a 3-pixel blob
  // at 6 px, and a ramp whose steps of 1 px keep it one region.
  ImageF d(12, 10);
  Image<std::uint8_t> ok(12, 10, 1);
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 12; ++x) {
      d.at(x, y) = 3.0f;
      ok.at(x, y) = 1;
    }
  for (int y = 2; y < 4; ++y)
    for (int x = 2; x < 4; ++x) d.at(x, y) = 9.0f;
  d.at(8, 1) = d.at(9, 1) = d.at(10, 1) = 6.0f;
  for (int x = 0; x < 12; ++x) d.at(x, 8) = 10.0f + 0.9f * x;  // a ramp row, steps 0.9 <= 1
  for (int x = 0; x < 12; ++x) d.at(x, 9) = 10.0f + 0.9f * x;
  ok.at(5, 5) = 0;  // a rejected pixel stays rejected and separates nothing here
  ref::remove_speckles(d, 4, 1, &ok);
  EXPECT_EQ(ok.at(2, 2), 0);
  EXPECT_EQ(ok.at(3, 3), 0);
  EXPECT_EQ(ok.at(9, 1), 0);
  EXPECT_EQ(ok.at(0, 0), 1);
  EXPECT_EQ(ok.at(11, 9), 1) << "the ramp is one region of 24 pixels";
  EXPECT_EQ(ok.at(5, 5), 0);
  // Window 3: the 3-pixel blob goes (<= window), the 4-pixel one stays.
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 12; ++x) ok.at(x, y) = 1;
  ref::remove_speckles(d, 3, 1, &ok);
  EXPECT_EQ(ok.at(9, 1), 0);
  EXPECT_EQ(ok.at(2, 2), 1);
}

TEST(ReferenceSgm, SubpixelParabola) {
  EXPECT_FLOAT_EQ(sgm::subpixel_offset(10, 5, 10), 0.0f);
  EXPECT_FLOAT_EQ(sgm::subpixel_offset(20, 5, 10), 10.0f / 40.0f);  // towards the lower neighbour's side
  EXPECT_LE(std::fabs(sgm::subpixel_offset(6, 5, 5)), 0.5f);
  // A linear ramp in the true sub-pixel position: cost = (k - 4.3)^2 * 8.
  std::uint32_t s[9];
  for (int k = 0; k < 9; ++k) s[k] = static_cast<std::uint32_t>(std::lround((k - 4.3) * (k - 4.3) * 8));
  EXPECT_NEAR(4 + sgm::subpixel_offset(s[3], s[4], s[5]), 4.3, 0.05);
}

TEST(ReferenceSgm, RejectsBadInput) {
  auto pair = make_pair(40, 30, 2, 4, 6);
  ImageF d;
  SgmParams p = base_params(16);
  p.num_disparities = 8;
  Status s = ref::compute(StereoImage::from(pair.left.view()), StereoImage::from(pair.right.view()), p, &d, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("num_disparities"), std::string::npos) << s.message();
  ImageU8 small(20, 30, 1);
  s = ref::compute(StereoImage::from(pair.left.view()), StereoImage::from(small.view()), base_params(16), &d, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("differ in size"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace depthcue::stereo
