// Refinement modes: the background fill's rule, density, and that valid pixels
// are kept where the mode says so.
#include <gtest/gtest.h>

#include <cmath>

#include "depthcue/cpu_reference.h"
#include "depthcue/fill_median.h"
#include "depthcue/pixel_formulas.h"
#include "depthcue/stereo/refine.h"

namespace depthcue::stereo {
namespace {

constexpr float M = px::kMissing;

TEST(BackgroundFill, HolesTakeTheSmallerNeighbourAndEndsExtrapolate) {
  ImageF raw(8, 3);
  const float rows[3][8] = {{M, 5, M, M, 9, 2, M, M},
                            {M, M, M, M, M, M, M, M},
                            {3, M, 7, NAN, -4, 8, 8, M}};
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 8; ++x) raw.at(x, y) = rows[y][x];
  ImageF f;
  background_fill(raw.cview(), &f);
  const float want0[8] = {5, 5, 5, 5, 9, 2, 2, 2};
  const float want2[8] = {3, 3, 7, 7, 7, 8, 8, 8};
  for (int x = 0; x < 8; ++x) {
    EXPECT_EQ(f.at(x, 0), want0[x]) << x;
    EXPECT_EQ(f.at(x, 1), want0[x]) << "an empty row takes the row above, " << x;
    EXPECT_EQ(f.at(x, 2), want2[x]) << x;
  }
  // An all-missing frame stays missing.
  ImageF none(4, 2);
  none.fill(M);
  background_fill(none.cview(), &f);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 4; ++x) EXPECT_EQ(f.at(x, y), M);
}

// A scene with a foreground square (d = 20) on a background (d = 5) whose
// colours differ, and a hole half in the foreground, half in its shadow.
struct Scene {
  ImageU8 rgb;
  ImageF raw, truth;
};
Scene scene() {
  Scene s;
  const int w = 64, h = 48;
  s.rgb.resize(w, h, 3);
  s.raw.resize(w, h);
  s.truth.resize(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const bool fg = x >= 24 && x < 44 && y >= 12 && y < 36;
      s.truth.at(x, y) = fg ? 20.0f : 5.0f;
      s.raw.at(x, y) = s.truth.at(x, y);
      for (int c = 0; c < 3; ++c) s.rgb.at(x, y, c) = static_cast<std::uint8_t>(fg ? 200 - 40 * c : 40 + 30 * c);
    }
  // Holes: the shadow left of the square and a blob inside the square.
  for (int y = 12; y < 36; ++y)
    for (int x = 18; x < 24; ++x) s.raw.at(x, y) = M;
  for (int y = 20; y < 26; ++y)
    for (int x = 30; x < 36; ++x) s.raw.at(x, y) = M;
  return s;
}

double bad(const ImageF& d, const ImageF& t, float thr) {
  long n = 0, b = 0;
  for (int y = 0; y < d.height(); ++y)
    for (int x = 0; x < d.width(); ++x) {
      ++n;
      b += !(d.at(x, y) >= 0) || std::fabs(d.at(x, y) - t.at(x, y)) > thr;
    }
  return static_cast<double>(b) / n;
}

TEST(Refine, EveryModeIsDenseOnTheScene) {
  Scene s = scene();
  for (RefineMode m : {RefineMode::kPaper, RefineMode::kBackground, RefineMode::kFillWeightedMedian,
                       RefineMode::kFillMedian, RefineMode::kFillMedianAll}) {
    RefineParams p;
    p.mode = m;
    ImageF out;
    ASSERT_TRUE(refine_disparity(s.rgb.cview(), s.raw.cview(), p, &out).is_ok()) << to_string(m);
    for (int y = 0; y < out.height(); ++y)
      for (int x = 0; x < out.width(); ++x) ASSERT_GE(out.at(x, y), 0.0f) << to_string(m) << " " << x << "," << y;
  }
}

TEST(Refine, WeightedMedianKeepsValidPixelsAndFollowsColour) {
  Scene s = scene();
  RefineParams p;
  p.mode = RefineMode::kFillWeightedMedian;
  ImageF wm, bg;
  ASSERT_TRUE(refine_disparity(s.rgb.cview(), s.raw.cview(), p, &wm).is_ok());
  background_fill(s.raw.cview(), &bg);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      if (s.raw.at(x, y) >= 0) {
        ASSERT_EQ(wm.at(x, y), s.raw.at(x, y));
      }
    }
  // The hole inside the square is foreground: the background fill gets it right
  // too here (both neighbours are 20); the shadow is background for both.
  EXPECT_LE(bad(wm, s.truth, 1.0f), bad(bg, s.truth, 1.0f));
  EXPECT_EQ(bad(wm, s.truth, 1.0f), 0.0);
}

// fill_median_all is the fill median followed by px::fill_median_at over every pixel,
// pass after pass: the definition the GPU twin must reproduce bit for bit.
TEST(Refine, MedianOverEveryPixelIsTheFillMedianThenThePerPixelMedianPerPass) {
  Scene s = scene();
  // Sub-pixel noise on both surfaces, so that the passes have something to change.
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x)
      if (s.raw.at(x, y) >= 0) s.raw.at(x, y) += 0.25f * static_cast<float>((x * 7 + y * 13) % 5 - 2);
  RefineParams p;
  p.mode = RefineMode::kFillMedianAll;
  FillMedianTables t;
  make_fill_median_tables(p.pipeline.fill_median.radius, p.pipeline.fill_median.sigma_color,
                          p.pipeline.fill_median.sigma_space, &t);
  ImageF filled, want;
  cpu::fill_median(s.rgb.cview(), s.raw.cview(), t, &filled, &want);
  for (int passes = 1; passes <= 3; ++passes) {
    p.all_passes = passes;
    ImageF next(64, 48);
    float vals[kFillMedianMaxTaps];
    std::int32_t wts[kFillMedianMaxTaps];
    for (int y = 0; y < 48; ++y)
      for (int x = 0; x < 64; ++x)
        next.at(x, y) = px::fill_median_at(want.row(0), static_cast<int>(want.stride()), s.rgb.cview().data,
                                           static_cast<int>(s.rgb.stride()), 64, 48, x, y, t.space, t.colour,
                                           t.radius, vals, wts);
    want = ImageF::copy_of(next.cview());
    ImageF got;
    ASSERT_TRUE(refine_disparity(s.rgb.cview(), s.raw.cview(), p, &got).is_ok());
    int changed = 0;
    for (int y = 0; y < 48; ++y)
      for (int x = 0; x < 64; ++x) {
        ASSERT_EQ(got.at(x, y), want.at(x, y)) << passes << " passes at " << x << "," << y;
        changed += s.raw.at(x, y) >= 0 && got.at(x, y) != s.raw.at(x, y);
      }
    EXPECT_GT(changed, 100) << "valid pixels are filtered too";
  }
}

// An outline the matcher put 2 px into the background (foreground fattening) moves
// back onto the colour edge; an isolated wrong pixel takes its surface's value.
TEST(Refine, MedianOverEveryPixelMovesAnOutlineOntoTheColourEdge) {
  Scene s = scene();
  for (int y = 12; y < 36; ++y)
    for (int x = 44; x < 46; ++x) s.raw.at(x, y) = 20.0f;  // fattened right outline
  s.raw.at(10, 40) = 30.0f;                              // a lone mismatch on the background
  RefineParams fm, all;
  all.mode = RefineMode::kFillMedianAll;
  all.all_passes = 1;
  ImageF a, b;
  ASSERT_TRUE(refine_disparity(s.rgb.cview(), s.raw.cview(), fm, &a).is_ok());
  ASSERT_TRUE(refine_disparity(s.rgb.cview(), s.raw.cview(), all, &b).is_ok());
  EXPECT_EQ(a.at(44, 20), 20.0f) << "the fill median keeps valid pixels";
  EXPECT_EQ(a.at(10, 40), 30.0f);
  for (int y = 12; y < 36; ++y) {
    EXPECT_EQ(b.at(44, y), 5.0f) << y;
    EXPECT_EQ(b.at(45, y), 5.0f) << y;
    EXPECT_EQ(b.at(43, y), 20.0f) << y;
  }
  EXPECT_EQ(b.at(10, 40), 5.0f);
  EXPECT_LT(bad(b, s.truth, 0.5f), bad(a, s.truth, 0.5f));
}

// min_confidence makes raw pixels of low matcher confidence holes before the fill.
TEST(Refine, LowConfidencePixelsAreHoles) {
  Scene s = scene();
  ImageF conf(64, 48);
  conf.fill(0.9f);
  // A foreground-valued blob on the background that the matcher was unsure of.
  for (int y = 0; y < 11; ++y)
    for (int x = 2; x < 20; ++x) {
      s.raw.at(x, y) = 20.0f;
      conf.at(x, y) = 0.05f;
    }
  RefineParams p;
  p.mode = RefineMode::kFillMedianAll;
  p.all_passes = 1;
  ImageF kept, rejected;
  ASSERT_TRUE(refine_disparity(s.rgb.cview(), s.raw.cview(), conf.cview(), p, &kept).is_ok());
  p.min_confidence = 0.1f;
  ASSERT_TRUE(refine_disparity(s.rgb.cview(), s.raw.cview(), conf.cview(), p, &rejected).is_ok());
  EXPECT_EQ(kept.at(10, 5), 20.0f) << "without min_confidence the blob stays";
  for (int y = 0; y < 11; ++y)
    for (int x = 2; x < 20; ++x) ASSERT_EQ(rejected.at(x, y), 5.0f) << x << "," << y;
  // Confident pixels are unaffected by the threshold.
  EXPECT_EQ(rejected.at(30, 30), 20.0f);
}

TEST(Refine, MedianOverEveryPixelRefusals) {
  Scene s = scene();
  RefineParams p;
  p.mode = RefineMode::kFillMedianAll;
  ImageF out;
  for (int passes : {0, 9, -1}) {
    p.all_passes = passes;
    const Status st = refine_disparity(s.rgb.cview(), s.raw.cview(), p, &out);
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(st.message().find("all_passes"), std::string::npos) << st.message();
  }
  p = {};
  p.mode = RefineMode::kFillMedianAll;
  for (float c : {-0.1f, 1.0f, NAN}) {
    p.min_confidence = c;
    const Status st = refine_disparity(s.rgb.cview(), s.raw.cview(), p, &out);
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(st.message().find("min_confidence"), std::string::npos) << st.message();
  }
  p.min_confidence = 0.2f;
  Status st = refine_disparity(s.rgb.cview(), s.raw.cview(), p, &out);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("confidence map"), std::string::npos) << st.message();
  ImageF small(10, 10), two(64, 48, 2);
  st = refine_disparity(s.rgb.cview(), s.raw.cview(), small.cview(), p, &out);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("confidence (10x10x1)"), std::string::npos) << st.message();
  st = refine_disparity(s.rgb.cview(), s.raw.cview(), two.cview(), p, &out);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("confidence (64x48x2)"), std::string::npos) << st.message();
  RefineMode m;
  ASSERT_TRUE(parse_refine_mode("fill_median_all", &m).is_ok());
  EXPECT_EQ(m, RefineMode::kFillMedianAll);
  EXPECT_STREQ(to_string(RefineMode::kFillMedianAll), "fill_median_all");
}

TEST(Refine, ParseAndValidate) {
  RefineMode m;
  EXPECT_TRUE(parse_refine_mode("fill_wm", &m).is_ok());
  EXPECT_EQ(m, RefineMode::kFillWeightedMedian);
  EXPECT_EQ(parse_refine_mode("magic", &m).code(), StatusCode::kInvalidArgument);
  RefineParams p;
  p.wm_radius = 0;
  EXPECT_NE(validate(p).message().find("wm_radius"), std::string::npos);
  p = {};
  p.pipeline.levels = 0;
  EXPECT_NE(validate(p).message().find("pipeline.levels"), std::string::npos);
  Scene s = scene();
  ImageF out, small(10, 10);
  EXPECT_EQ(refine_disparity(s.rgb.cview(), small.cview(), {}, &out).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace depthcue::stereo
