// Colour-mapped disparity pictures (depthcue/io/cv/disparity_preview.h).
#include "depthcue/io/cv/disparity_preview.h"

#include <gtest/gtest.h>

#include "depthcue/pixel_formulas.h"

namespace depthcue::io {
namespace {

TEST(DisparityPreview, NearIsRedFarIsBlueMissingIsBlack) {
  ImageF d(4, 1);
  d.at(0, 0) = 2.0f;   // far
  d.at(1, 0) = 26.0f;  // middle
  d.at(2, 0) = 50.0f;  // near
  d.at(3, 0) = px::kMissing;
  ImageU8 rgb;
  DisparityPreviewRange r;
  ASSERT_TRUE(make_disparity_preview(d.cview(), &rgb, &r).is_ok());
  ASSERT_EQ(rgb.width(), 4);
  ASSERT_EQ(rgb.channels(), 3);
  EXPECT_EQ(r.min_px, 2.0f);
  EXPECT_EQ(r.max_px, 50.0f);
  EXPECT_EQ(r.valid, 3);
  EXPECT_GT(rgb.at(0, 0, 2), rgb.at(0, 0, 0)) << "far end is blue";
  EXPECT_GT(rgb.at(2, 0, 0), rgb.at(2, 0, 2)) << "near end is red";
  EXPECT_GT(rgb.at(1, 0, 1), 150) << "the middle of turbo is green-yellow";
  for (int c = 0; c < 3; ++c) EXPECT_EQ(rgb.at(3, 0, c), 0);
  for (int x = 0; x < 3; ++x) EXPECT_GT(rgb.at(x, 0, 0) + rgb.at(x, 0, 1) + rgb.at(x, 0, 2), 0);
}

TEST(DisparityPreview, FixedRangeGivesTheSameColoursForTheSameDisparity) {
  ImageF a(2, 1), b(2, 1);
  a.at(0, 0) = 10;
  a.at(1, 0) = 20;
  b.at(0, 0) = 10;
  b.at(1, 0) = 40;
  DisparityPreviewRange fixed;
  fixed.min_px = 0;
  fixed.max_px = 40;
  ImageU8 pa, pb;
  ASSERT_TRUE(make_disparity_preview(a.cview(), &pa, nullptr, &fixed).is_ok());
  ASSERT_TRUE(make_disparity_preview(b.cview(), &pb, nullptr, &fixed).is_ok());
  for (int c = 0; c < 3; ++c) EXPECT_EQ(pa.at(0, 0, c), pb.at(0, 0, c));
  fixed.max_px = -1;
  EXPECT_EQ(make_disparity_preview(a.cview(), &pa, nullptr, &fixed).code(), StatusCode::kInvalidArgument);
}

TEST(DisparityPreview, AllMissingIsBlackAndNotAnError) {
  ImageF d(3, 2);
  d.fill(px::kMissing);
  ImageU8 rgb;
  ASSERT_TRUE(make_disparity_preview(d.cview(), &rgb).is_ok());
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 9; ++x) EXPECT_EQ(rgb.row(y)[x], 0);
}

}  // namespace
}  // namespace depthcue::io
