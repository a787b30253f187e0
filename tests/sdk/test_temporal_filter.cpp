// The temporal disparity filter (depthcue/temporal_filter.h) held to the
// properties ALGORITHM.md, "Temporal filter (device path)", lists: it smooths
// where the scene is still, resets where the image changes or the disparity
// jumps, holds missing values for a bounded time, forgets on reset() and on a
// size change, refuses bad parameters and views by name, and allocates nothing
// after the first frame.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "../common/count_allocations.h"  // this binary counts its allocations
#include "depthcue/pixel_formulas.h"
#include "depthcue/temporal_filter.h"
#include "depthcue/temporal_filter_formulas.h"

namespace depthcue {
namespace {

constexpr int kW = 67;  // odd sizes: the 3x3 neighbourhood meets every border
constexpr int kH = 41;

ImageU8 grey_image(int w, int h, int value) {
  ImageU8 img(w, h, 3);
  img.fill(static_cast<std::uint8_t>(value));
  return img;
}

// A textured RGB image with per-frame sensor noise of about `noise` levels.
ImageU8 textured(int w, int h, std::mt19937* rng, float noise) {
  std::normal_distribution<float> n(0.0f, noise);
  ImageU8 img(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        const float base = 60.0f + 40.0f * ((x / 7 + y / 5 + c) % 3) + (noise > 0 ? n(*rng) : 0.0f);
        img.at(x, y, c) = static_cast<std::uint8_t>(std::lround(std::fmin(std::fmax(base, 0.0f), 255.0f)));
      }
  return img;
}

ImageF constant_disparity(int w, int h, float d) {
  ImageF img(w, h);
  img.fill(d);
  return img;
}

ImageF noisy_disparity(int w, int h, float d, float sigma, std::mt19937* rng) {
  std::normal_distribution<float> n(0.0f, sigma);
  ImageF img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img.at(x, y) = d + n(*rng);
  return img;
}

bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Runs `frames` identical still frames (the image and a constant disparity) so
// that F has converged to `d`.
void settle(TemporalDisparityFilter* f, const ImageU8& img, float d, int frames, ImageF* out) {
  const ImageF disp = constant_disparity(img.width(), img.height(), d);
  for (int i = 0; i < frames; ++i) ASSERT_TRUE(f->apply(disp.cview(), img.cview(), out));
}

TEST(TemporalFilterFormulas, BiweightIsOneAtZeroAndZeroFromTheThresholdOn) {
  EXPECT_EQ(temporal::biweight(0.0f, 16.0f), 1.0f);
  EXPECT_EQ(temporal::biweight(16.0f, 16.0f), 0.0f);
  EXPECT_EQ(temporal::biweight(1e30f, 16.0f), 0.0f);
  EXPECT_EQ(temporal::biweight(INFINITY, 16.0f), 0.0f);
  float last = 1.0f;
  for (float x = 0.0f; x <= 16.0f; x += 0.25f) {
    const float w = temporal::biweight(x, 16.0f);
    EXPECT_LE(w, last) << x;
    last = w;
  }
  EXPECT_FLOAT_EQ(temporal::biweight(4.0f, 16.0f), 0.5625f);  // (1 - 1/4)^2
}

TEST(TemporalFilterFormulas, TapChangeSumsTheChannelsAndGreyCountsThrice) {
  const std::uint8_t a[3] = {10, 200, 30}, b[3] = {13, 196, 30};
  EXPECT_EQ(temporal::rgb_change2(a, b), 9u + 16u);
  EXPECT_EQ(temporal::grey_change2(100, 96), 48u);
  const std::uint8_t g1[3] = {100, 100, 100}, g2[3] = {96, 96, 96};
  EXPECT_EQ(temporal::rgb_change2(g1, g2), temporal::grey_change2(100, 96));
  const std::uint8_t black[3] = {0, 0, 0}, white[3] = {255, 255, 255};
  EXPECT_EQ(temporal::rgb_change2(white, black), 3u * 255u * 255u);
}

TEST(TemporalFilterFormulas, ImageStillMeansHalfTheWeight) {
  const float tau = 1024.0f;
  // w_I >= 1/2 <=> the channel mean of the largest tap change <= (1 - 1/sqrt 2) tau = 299.9.
  EXPECT_TRUE(temporal::image_still(temporal::image_weight(3 * 299, tau)));
  EXPECT_FALSE(temporal::image_still(temporal::image_weight(3 * 301, tau)));
  EXPECT_EQ(temporal::image_weight(3 * 1024, tau), 0.0f);
  EXPECT_EQ(temporal::image_weight(0, tau), 1.0f);
}

TEST(TemporalFilter, FirstFramePassesTheDisparityThroughWithMissingAsMinusOne) {
  TemporalDisparityFilter f;
  ImageF d = constant_disparity(kW, kH, 12.5f);
  d.at(1, 1) = NAN;
  d.at(2, 1) = INFINITY;
  d.at(3, 1) = -INFINITY;
  d.at(4, 1) = -7.0f;
  d.at(5, 1) = -1.0f;
  d.at(6, 1) = 0.0f;  // valid: infinitely far
  ImageF out;
  ASSERT_TRUE(f.apply(d.cview(), grey_image(kW, kH, 90).cview(), &out));
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const bool missing = y == 1 && x >= 1 && x <= 5;
      if (missing)
        EXPECT_EQ(out.at(x, y), px::kMissing) << x;
      else
        EXPECT_TRUE(same_bits(out.at(x, y), d.at(x, y))) << x << "," << y;
    }
  EXPECT_EQ(f.frames_since_reset(), 1);
}

TEST(TemporalFilter, StillSceneSmoothsMatchingNoise) {
  std::mt19937 rng(7);
  TemporalDisparityFilter f;
  const ImageU8 img0 = textured(kW, kH, &rng, 0.0f);
  ImageF d[40], out[40];  // arrays: GCC 12 misreads std::vector's new/delete against count_allocations.h
  double change_in = 0, change_out = 0, err_in = 0, err_out = 0;
  long long n = 0;
  for (int t = 0; t < 40; ++t) {
    const ImageU8 img = textured(kW, kH, &rng, 2.0f);  // sensor noise, no motion
    d[t] = noisy_disparity(kW, kH, 20.0f, 0.3f, &rng);
    ASSERT_TRUE(f.apply(d[t].cview(), img.cview(), &out[t]));
    if (t < 20) continue;  // converged after ~1 / (1 - a) frames
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        change_in += std::fabs(d[t].at(x, y) - d[t - 1].at(x, y));
        change_out += std::fabs(out[t].at(x, y) - out[t - 1].at(x, y));
        err_in += std::fabs(d[t].at(x, y) - 20.0f);
        err_out += std::fabs(out[t].at(x, y) - 20.0f);
        ++n;
      }
  }
  // a_max 0.9 and the weights under this noise (~0.97 each), a ~ 0.87: for white
  // noise the frame-to-frame change of F is (1 - a) / sqrt(1 + a) ~ 0.1 of D's, its
  // error sqrt((1 - a) / (1 + a)) ~ 0.26 of D's.
  EXPECT_LT(change_out, 0.25 * change_in) << change_out / n << " px against " << change_in / n;
  EXPECT_LT(err_out, 0.5 * err_in);
}

TEST(TemporalFilter, ImageStepResetsToTheDisparityWithinOneFrame) {
  TemporalDisparityFilter f;
  ImageU8 img = grey_image(kW, kH, 100);
  ImageF out;
  settle(&f, img, 20.0f, 10, &out);
  // The image changes in columns [30, 40); the disparity moves everywhere by 1 px
  // (a change the filter would smooth where the image is still).
  for (int y = 0; y < kH; ++y)
    for (int x = 30; x < 40; ++x)
      for (int c = 0; c < 3; ++c) img.at(x, y, c) = 160;
  const ImageF d = constant_disparity(kW, kH, 21.0f);
  ASSERT_TRUE(f.apply(d.cview(), img.cview(), &out));
  for (int y = 0; y < kH; ++y) {
    // The changed columns and their 3x3 neighbours reset exactly to D_t.
    for (int x = 29; x <= 40; ++x) EXPECT_TRUE(same_bits(out.at(x, y), 21.0f)) << x << "," << y << ": " << out.at(x, y);
    // Two columns away and more the image is still: F stays near F_{t-1}.
    for (int x : {0, 27, 42, kW - 1}) {
      EXPECT_LT(out.at(x, y), 20.5f) << x << "," << y;
      EXPECT_GT(out.at(x, y), 20.0f) << x << "," << y;
    }
  }
}

TEST(TemporalFilter, DisparityJumpOnAStillImageResetsAfterConfirmFrames) {
  for (int confirm : {0, 1, 3}) {
    SCOPED_TRACE("confirm_frames " + std::to_string(confirm));
    TemporalDisparityFilter f;
    TemporalFilterParams p;
    p.confirm_frames = confirm;
    ASSERT_TRUE(f.set_params(p));
    const ImageU8 img = grey_image(kW, kH, 100);
    ImageF out;
    settle(&f, img, 20.0f, 10, &out);
    // A real depth change (|jump|^2 = 36 >= tau_disparity) with the image unchanged.
    const ImageF d = constant_disparity(kW, kH, 26.0f);
    for (int k = 0; k < confirm; ++k) {
      ASSERT_TRUE(f.apply(d.cview(), img.cview(), &out));
      EXPECT_EQ(out.at(kW / 2, kH / 2), 20.0f) << "held, frame " << k;
    }
    ASSERT_TRUE(f.apply(d.cview(), img.cview(), &out));
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) ASSERT_TRUE(same_bits(out.at(x, y), 26.0f)) << x << "," << y;
  }
}

TEST(TemporalFilter, OneFrameOutlierOnAStillImageIsHeldOff) {
  TemporalDisparityFilter f;  // default confirm_frames = 1
  const ImageU8 img = grey_image(kW, kH, 100);
  ImageF out;
  settle(&f, img, 20.0f, 10, &out);
  ImageF d = constant_disparity(kW, kH, 20.0f);
  d.at(10, 10) = 45.0f;  // a wrong match for one frame
  ASSERT_TRUE(f.apply(d.cview(), img.cview(), &out));
  EXPECT_EQ(out.at(10, 10), 20.0f);
  d.at(10, 10) = 20.0f;
  ASSERT_TRUE(f.apply(d.cview(), img.cview(), &out));
  EXPECT_EQ(out.at(10, 10), 20.0f);
}

TEST(TemporalFilter, DisparityJumpWhereTheImageChangesResetsAtOnce) {
  TemporalDisparityFilter f;
  TemporalFilterParams p;
  p.confirm_frames = 5;
  ASSERT_TRUE(f.set_params(p));
  ImageU8 img = grey_image(kW, kH, 100);
  ImageF out;
  settle(&f, img, 20.0f, 10, &out);
  img.fill(180);
  const ImageF d = constant_disparity(kW, kH, 26.0f);
  ASSERT_TRUE(f.apply(d.cview(), img.cview(), &out));
  EXPECT_TRUE(same_bits(out.at(kW / 2, kH / 2), 26.0f));
}

TEST(TemporalFilter, SmallDisparityChangeIsBlendedNotReset) {
  TemporalDisparityFilter f;
  const ImageU8 img = grey_image(kW, kH, 100);
  ImageF out;
  settle(&f, img, 20.0f, 10, &out);
  const ImageF d = constant_disparity(kW, kH, 21.0f);  // 1 px^2 < tau_disparity
  ASSERT_TRUE(f.apply(d.cview(), img.cview(), &out));
  // a = a_max (1 - 1 / tau_D)^2: F = 21 - a.
  const TemporalFilterParams p;
  const float a = p.a_max * (1.0f - 1.0f / p.tau_disparity) * (1.0f - 1.0f / p.tau_disparity);
  EXPECT_NEAR(out.at(5, 5), 21.0f - a, 1e-5f);
  // Followed over frames it converges to the new value.
  for (int i = 0; i < 200; ++i) ASSERT_TRUE(f.apply(d.cview(), img.cview(), &out));
  EXPECT_NEAR(out.at(5, 5), 21.0f, 1e-4f);
}

TEST(TemporalFilter, MissingIsHeldForAtMostMaxHoldFramesWhileTheImageIsStill) {
  for (int hold : {0, 1, 4}) {
    SCOPED_TRACE("max_hold_frames " + std::to_string(hold));
    TemporalDisparityFilter f;
    TemporalFilterParams p;
    p.max_hold_frames = hold;
    ASSERT_TRUE(f.set_params(p));
    const ImageU8 img = grey_image(kW, kH, 100);
    ImageF out;
    settle(&f, img, 20.0f, 10, &out);
    const ImageF missing = constant_disparity(kW, kH, -1.0f);
    for (int k = 0; k < hold; ++k) {
      ASSERT_TRUE(f.apply(missing.cview(), img.cview(), &out));
      EXPECT_EQ(out.at(3, 3), 20.0f) << "frame " << k;
    }
    ASSERT_TRUE(f.apply(missing.cview(), img.cview(), &out));
    EXPECT_EQ(out.at(3, 3), px::kMissing);
    // Once missing, the next valid D_t is taken as it is.
    const ImageF d = constant_disparity(kW, kH, 33.0f);
    ASSERT_TRUE(f.apply(d.cview(), img.cview(), &out));
    EXPECT_TRUE(same_bits(out.at(3, 3), 33.0f));
  }
}

TEST(TemporalFilter, ValidDisparityEndsAHoldAndRestartsTheCount) {
  TemporalDisparityFilter f;
  TemporalFilterParams p;
  p.max_hold_frames = 2;
  ASSERT_TRUE(f.set_params(p));
  const ImageU8 img = grey_image(kW, kH, 100);
  ImageF out;
  settle(&f, img, 20.0f, 10, &out);
  const ImageF missing = constant_disparity(kW, kH, NAN), d = constant_disparity(kW, kH, 20.0f);
  for (int round = 0; round < 3; ++round) {
    for (int k = 0; k < 2; ++k) {
      ASSERT_TRUE(f.apply(missing.cview(), img.cview(), &out));
      EXPECT_EQ(out.at(3, 3), 20.0f);
    }
    ASSERT_TRUE(f.apply(d.cview(), img.cview(), &out));
    EXPECT_EQ(out.at(3, 3), 20.0f);
  }
}

TEST(TemporalFilter, MissingWhereTheImageChangesIsNotHeld) {
  TemporalDisparityFilter f;
  ImageU8 img = grey_image(kW, kH, 100);
  ImageF out;
  settle(&f, img, 20.0f, 10, &out);
  img.fill(140);
  const ImageF missing = constant_disparity(kW, kH, -1.0f);
  ASSERT_TRUE(f.apply(missing.cview(), img.cview(), &out));
  EXPECT_EQ(out.at(3, 3), px::kMissing);
}

TEST(TemporalFilter, ResetForgetsTheHistory) {
  TemporalDisparityFilter f;
  const ImageU8 img = grey_image(kW, kH, 100);
  ImageF out;
  settle(&f, img, 20.0f, 10, &out);
  f.reset();
  EXPECT_EQ(f.frames_since_reset(), 0);
  const ImageF d = constant_disparity(kW, kH, 20.75f);  // would be blended without the reset
  ASSERT_TRUE(f.apply(d.cview(), img.cview(), &out));
  EXPECT_TRUE(same_bits(out.at(7, 7), 20.75f));
  // Missing after a reset is missing (nothing to hold).
  f.reset();
  const ImageF missing = constant_disparity(kW, kH, -1.0f);
  ASSERT_TRUE(f.apply(missing.cview(), img.cview(), &out));
  EXPECT_EQ(out.at(7, 7), px::kMissing);
}

TEST(TemporalFilter, SizeChangeResets) {
  TemporalDisparityFilter f;
  ImageF out;
  settle(&f, grey_image(kW, kH, 100), 20.0f, 10, &out);
  const ImageU8 small = grey_image(kW - 10, kH - 6, 100);
  const ImageF d = constant_disparity(kW - 10, kH - 6, 20.75f);
  ASSERT_TRUE(f.apply(d.cview(), small.cview(), &out));
  EXPECT_EQ(out.width(), kW - 10);
  EXPECT_TRUE(same_bits(out.at(4, 4), 20.75f));
  EXPECT_EQ(f.frames_since_reset(), 1);
}

TEST(TemporalFilter, AMaxZeroPassesEveryValidValueThrough) {
  std::mt19937 rng(3);
  TemporalDisparityFilter f;
  TemporalFilterParams p;
  p.a_max = 0.0f;
  p.confirm_frames = 0;
  ASSERT_TRUE(f.set_params(p));
  const ImageU8 img = grey_image(kW, kH, 100);
  ImageF out;
  for (int t = 0; t < 5; ++t) {
    const ImageF d = noisy_disparity(kW, kH, 20.0f, 3.0f, &rng);
    ASSERT_TRUE(f.apply(d.cview(), img.cview(), &out));
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) ASSERT_TRUE(same_bits(out.at(x, y), d.at(x, y)));
  }
}

TEST(TemporalFilter, GreyRgbAndItsOneChannelCopyGiveTheSameResult) {
  std::mt19937 rng(11);
  TemporalDisparityFilter rgb_filter, grey_filter;
  ImageF a, b;
  for (int t = 0; t < 6; ++t) {
    const ImageU8 img = textured(kW, kH, &rng, 6.0f);
    ImageU8 grey(kW, kH, 1), grey_rgb(kW, kH, 3);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        grey.at(x, y) = img.at(x, y, 1);
        for (int c = 0; c < 3; ++c) grey_rgb.at(x, y, c) = img.at(x, y, 1);
      }
    const ImageF d = noisy_disparity(kW, kH, 20.0f, 0.5f, &rng);
    ASSERT_TRUE(rgb_filter.apply(d.cview(), grey_rgb.cview(), &a));
    ASSERT_TRUE(grey_filter.apply(d.cview(), grey.cview(), &b));
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) ASSERT_TRUE(same_bits(a.at(x, y), b.at(x, y)));
  }
}

TEST(TemporalFilter, ChannelCountChangeResets) {
  TemporalDisparityFilter f;
  ImageF out;
  settle(&f, grey_image(kW, kH, 100), 20.0f, 10, &out);
  ImageU8 grey(kW, kH, 1);
  grey.fill(100);
  const ImageF d = constant_disparity(kW, kH, 20.75f);
  ASSERT_TRUE(f.apply(d.cview(), grey.cview(), &out));
  EXPECT_TRUE(same_bits(out.at(4, 4), 20.75f));
  EXPECT_EQ(f.frames_since_reset(), 1);
}

TEST(TemporalFilter, InPlaceEqualsOutOfPlace) {
  std::mt19937 rng(5);
  TemporalDisparityFilter f1, f2;
  ImageF out;
  for (int t = 0; t < 6; ++t) {
    const ImageU8 img = textured(kW, kH, &rng, 6.0f);
    ImageF d = noisy_disparity(kW, kH, 20.0f, 1.5f, &rng);
    ASSERT_TRUE(f1.apply(d.cview(), img.cview(), &out));
    ASSERT_TRUE(f2.apply(d.cview(), img.cview(), d.view()));
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) ASSERT_TRUE(same_bits(out.at(x, y), d.at(x, y)));
  }
}

TEST(TemporalFilter, BadParametersAreRefusedNamingTheField) {
  struct Case {
    const char* field;
    TemporalFilterParams p;
  };
  std::vector<Case> cases;
  auto add = [&](const char* field, auto set) {
    TemporalFilterParams p;
    set(&p);
    cases.push_back({field, p});
  };
  add("a_max", [](TemporalFilterParams* p) { p->a_max = -0.1f; });
  add("a_max", [](TemporalFilterParams* p) { p->a_max = 1.0f; });
  add("a_max", [](TemporalFilterParams* p) { p->a_max = NAN; });
  add("tau_image", [](TemporalFilterParams* p) { p->tau_image = 0.0f; });
  add("tau_image", [](TemporalFilterParams* p) { p->tau_image = 70000.0f; });
  add("tau_disparity", [](TemporalFilterParams* p) { p->tau_disparity = -1.0f; });
  add("tau_disparity", [](TemporalFilterParams* p) { p->tau_disparity = INFINITY; });
  add("max_hold_frames", [](TemporalFilterParams* p) { p->max_hold_frames = -1; });
  add("max_hold_frames", [](TemporalFilterParams* p) { p->max_hold_frames = 256; });
  add("confirm_frames", [](TemporalFilterParams* p) { p->confirm_frames = 300; });
  TemporalDisparityFilter f;
  for (const Case& c : cases) {
    const Status s = f.set_params(c.p);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << c.field;
    EXPECT_NE(s.message().find(c.field), std::string::npos) << s.message();
    EXPECT_EQ(validate(c.p).code(), StatusCode::kInvalidArgument);
  }
  EXPECT_EQ(f.params().a_max, TemporalFilterParams{}.a_max);  // unchanged by the refusals
  EXPECT_TRUE(validate(TemporalFilterParams{}));
}

TEST(TemporalFilter, BadViewsAreRefusedNamingThemAndChangeNothing) {
  TemporalDisparityFilter f;
  const ImageU8 img = grey_image(kW, kH, 100);
  ImageF out;
  settle(&f, img, 20.0f, 10, &out);
  const ImageF d = constant_disparity(kW, kH, 20.5f);
  ImageF wrong_out(kW + 1, kH);
  wrong_out.fill(-3.0f);
  const ImageU8 two_channels(kW, kH, 2);
  const ImageU8 small = grey_image(kW, kH - 1, 100);
  const ImageF d2(kW, kH, 2);
  struct Case {
    const char* what;
    Status s;
  } cases[] = {
      {"output", f.apply(d.cview(), img.cview(), wrong_out.view())},
      {"left image", f.apply(d.cview(), two_channels.cview(), wrong_out.view())},
      {"left image", f.apply(d.cview(), small.cview(), &out)},
      {"disparity", f.apply(d2.cview(), img.cview(), &out)},
      {"disparity", f.apply(ImageView<const float>(), img.cview(), &out)},
      {"output", f.apply(d.cview(), img.cview(), static_cast<ImageF*>(nullptr))},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(c.s.code(), StatusCode::kInvalidArgument) << c.what;
    EXPECT_NE(c.s.message().find(c.what), std::string::npos) << c.s.message();
  }
  EXPECT_EQ(wrong_out.at(0, 0), -3.0f);
  // The state is the settled one: the next good frame blends as if nothing happened.
  ASSERT_TRUE(f.apply(d.cview(), img.cview(), &out));
  EXPECT_GT(out.at(5, 5), 20.0f);
  EXPECT_LT(out.at(5, 5), 20.5f);
}

TEST(TemporalFilter, NoAllocationAfterTheFirstFrame) {
  std::mt19937 rng(9);
  TemporalDisparityFilter f;
  const ImageU8 a = textured(640, 360, &rng, 2.0f), b = textured(640, 360, &rng, 2.0f);
  const ImageF d = noisy_disparity(640, 360, 20.0f, 0.5f, &rng);
  ImageF out(640, 360);
  ASSERT_TRUE(f.apply(d.cview(), a.cview(), out.view()));
  ASSERT_TRUE(f.apply(d.cview(), b.cview(), out.view()));  // OpenMP's pool is up
  const long long before = testing::allocations();
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(f.apply(d.cview(), (i % 2 ? a : b).cview(), out.view()));
  EXPECT_EQ(testing::allocations(), before);
}

}  // namespace
}  // namespace depthcue
