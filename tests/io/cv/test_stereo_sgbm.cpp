// OpenCV StereoSGBM disparity (depthcue/io/cv/stereo_sgbm.h).
#include "depthcue/io/cv/stereo_sgbm.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "../io_test_util.h"
#include "depthcue/io/cv/disparity_png.h"
#include "depthcue/io/cv/image_file.h"
#include "depthcue/pixel_formulas.h"

namespace depthcue::io {
namespace {

// A random-texture pair: background at disparity 6, a square at disparity 14.
// right(x - d(x), y) = left(x, y) for the visible pixels.
void make_pair(int w, int h, ImageU8* left, ImageU8* right, ImageF* truth) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> u(0, 255);
  ImageU8 far_tex(w + 64, h, 3), near_tex(w + 64, h, 3);
  for (auto* t : {&far_tex, &near_tex})
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < (w + 64) * 3; ++x) t->row(y)[x] = static_cast<std::uint8_t>(u(rng));
  auto in_square = [&](int x, int y) { return x >= w / 3 && x < 2 * w / 3 && y >= h / 4 && y < 3 * h / 4; };
  left->resize(w, h, 3);
  right->resize(w, h, 3);
  truth->resize(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const bool near = in_square(x, y);
      truth->at(x, y) = near ? 14.0f : 6.0f;
      for (int c = 0; c < 3; ++c) left->at(x, y, c) = (near ? near_tex : far_tex).at(x, y, c);
    }
  // The right view sees the square shifted left by 14 and the background by 6.
  for (int y = 0; y < h; ++y)
    for (int xr = 0; xr < w; ++xr) {
      const int xn = xr + 14;  // left-view x of a square pixel seen here
      const bool near = xn < w && in_square(xn, y);
      for (int c = 0; c < 3; ++c)
        right->at(xr, y, c) = near ? near_tex.at(xn, y, c) : far_tex.at(xr + 6, y, c);
    }
}

TEST(StereoSgbm, RecoversKnownDisparitiesAndMarksRejectsMissing) {
  ImageU8 l, r;
  ImageF truth, d;
  make_pair(160, 120, &l, &r, &truth);
  SgbmOptions o;
  o.num_disparities = 32;
  ASSERT_TRUE(compute_sgbm_disparity(l.cview(), r.cview(), o, &d).is_ok());
  ASSERT_EQ(d.width(), 160);
  long long valid = 0, good = 0, other = 0;
  for (int y = 8; y < 112; ++y)
    for (int x = 40; x < 152; ++x) {
      const float v = d.at(x, y);
      if (v == px::kMissing) continue;
      ASSERT_GE(v, 0.0f) << "missing is exactly -1";
      ++valid;
      good += std::fabs(v - truth.at(x, y)) <= 0.5f;
    }
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) {
      const float v = d.at(x, y);
      if (v != px::kMissing && v < 0) ++other;
    }
  EXPECT_EQ(other, 0);
  EXPECT_GT(valid, 104 * 112 * 8 / 10);
  EXPECT_GT(good, valid * 95 / 100);
  // No match can lie left of the right view: x < d is always missing.
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x)
      if (d.at(x, y) != px::kMissing) {
        ASSERT_LE(d.at(x, y), static_cast<float>(x)) << x << "," << y;
      }
  // The left margin (x < num_disparities), which StereoSGBM alone leaves
  // unmatched, is matched too where the match lies inside the right view.
  long long margin = 0, margin_good = 0;
  for (int y = 8; y < 112; ++y)
    for (int x = 8; x < 32; ++x) {
      ++margin;
      margin_good += std::fabs(d.at(x, y) - truth.at(x, y)) <= 0.5f;
    }
  EXPECT_GT(margin_good, margin * 8 / 10);
}

TEST(StereoSgbm, OnConesMostPixelsMatchTheGroundTruth) {
  ImageU8 l, r;
  ASSERT_TRUE(read_rgb8(test::test_data_file("middlebury2003/cones/im2.png"), &l).is_ok());
  ASSERT_TRUE(read_rgb8(test::test_data_file("middlebury2003/cones/im6.png"), &r).is_ok());
  DisparityCoding c;
  c.scale = 4;
  ImageF gt, d;
  ASSERT_TRUE(cv_disparity_files().load(test::test_data_file("middlebury2003/cones/disp2.png"), c, &gt).is_ok());
  ASSERT_TRUE(compute_sgbm_disparity(l.cview(), r.cview(), {}, &d).is_ok());
  long long both = 0, bad = 0, gt_valid = 0;
  for (int y = 0; y < gt.height(); ++y)
    for (int x = 64; x < gt.width(); ++x) {
      if (gt.at(x, y) < 0) continue;
      ++gt_valid;
      if (d.at(x, y) < 0) continue;
      ++both;
      bad += std::fabs(d.at(x, y) - gt.at(x, y)) > 1.0f;
    }
  const double density = static_cast<double>(both) / gt_valid, bad_rate = static_cast<double>(bad) / both;
  RecordProperty("density", std::to_string(density));
  RecordProperty("bad1", std::to_string(bad_rate));
  EXPECT_GT(density, 0.80);
  EXPECT_LT(bad_rate, 0.12);
}

TEST(StereoSgbm, BadOptionsNameTheField) {
  ImageU8 a(64, 32, 3), b(64, 32, 3), c(65, 32, 3);
  a.fill(1);
  b.fill(1);
  c.fill(1);
  ImageF d;
  SgbmOptions o;
  o.num_disparities = 20;
  Status s = compute_sgbm_disparity(a.cview(), b.cview(), o, &d);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("num_disparities"), std::string::npos);
  o = {};
  o.block_size = 4;
  s = compute_sgbm_disparity(a.cview(), b.cview(), o, &d);
  EXPECT_NE(s.message().find("block_size"), std::string::npos);
  s = compute_sgbm_disparity(a.cview(), c.cview(), {}, &d);
  EXPECT_NE(s.message().find("differ in size"), std::string::npos);
  EXPECT_EQ(sgbm_auto_num_disparities(450), 64);
  EXPECT_EQ(sgbm_auto_num_disparities(40), 16);
  EXPECT_EQ(sgbm_auto_num_disparities(1242), 160);
}

}  // namespace
}  // namespace depthcue::io
