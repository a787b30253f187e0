// Refinement modes: the background fill's rule, density, and that valid pixels
// are kept where the mode says so.
#include <gtest/gtest.h>

#include <cmath>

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
  for (RefineMode m : {RefineMode::kPaper, RefineMode::kBackground, RefineMode::kFillWeightedMedian}) {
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
