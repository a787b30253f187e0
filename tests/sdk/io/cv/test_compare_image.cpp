// Side-by-side before/after pictures (depthcue/io/cv/compare_image.h).
#include "depthcue/io/cv/compare_image.h"

#include <gtest/gtest.h>

namespace depthcue::io {
namespace {

TEST(CompareImage, PutsBeforeLeftAndAfterRight) {
  const int w = 120, h = 90;
  ImageU8 before(w, h, 3), after(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        before.at(x, y, c) = static_cast<std::uint8_t>(x + c);
        after.at(x, y, c) = static_cast<std::uint8_t>(200 - y - c);
      }
  ImageU8 out;
  ASSERT_TRUE(make_compare_image(before.cview(), after.cview(), &out).is_ok());
  ASSERT_EQ(out.width(), 2 * w + kCompareGapPx);
  ASSERT_EQ(out.height(), h);
  ASSERT_EQ(out.channels(), 3);
  // Below the labels (top-left corners) every pixel is copied unchanged.
  for (int y = h / 2; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        ASSERT_EQ(out.at(x, y, c), before.at(x, y, c));
        ASSERT_EQ(out.at(w + kCompareGapPx + x, y, c), after.at(x, y, c));
      }
  for (int y = 0; y < h; ++y) EXPECT_EQ(out.at(w + 1, y, 0), 48) << "the gap";
  // The labels change a few pixels near the top-left corners.
  int changed = 0;
  for (int y = 0; y < h / 3; ++y)
    for (int x = 0; x < w / 2; ++x) changed += out.at(x, y, 0) != before.at(x, y, 0);
  EXPECT_GT(changed, 20);
  ImageU8 plain;
  ASSERT_TRUE(make_compare_image(before.cview(), after.cview(), &plain, "", "").is_ok());
  EXPECT_EQ(plain.at(10, 10, 0), before.at(10, 10, 0));
}

TEST(CompareImage, SizesMustMatch) {
  ImageU8 a(10, 10, 3), b(11, 10, 3), g(10, 10, 1);
  a.fill(0);
  b.fill(0);
  g.fill(0);
  ImageU8 out;
  EXPECT_EQ(make_compare_image(a.cview(), b.cview(), &out).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(make_compare_image(a.cview(), g.cview(), &out).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace depthcue::io
