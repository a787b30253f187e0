// The OpenCV-free bilinear remap (the formula the GPU remap is held to).
#include <gtest/gtest.h>

#include "depthcue/stereo/rectification.h"
#include "depthcue/stereo/sgm_formulas.h"

namespace depthcue::stereo {
namespace {

TEST(RemapReference, IdentityMapsCopy) {
  ImageU8 in(13, 7, 3);
  for (int y = 0; y < 7; ++y)
    for (int x = 0; x < 13; ++x)
      for (int c = 0; c < 3; ++c) in.at(x, y, c) = static_cast<std::uint8_t>(x * 17 + y * 5 + c * 40);
  ImageF mx(13, 7), my(13, 7);
  for (int y = 0; y < 7; ++y)
    for (int x = 0; x < 13; ++x) {
      mx.at(x, y) = static_cast<float>(x);
      my.at(x, y) = static_cast<float>(y);
    }
  StereoBuffer out;
  ASSERT_TRUE(remap_reference(StereoImage::from(in.view()), mx, my, &out).is_ok());
  for (int y = 0; y < 7; ++y)
    for (int x = 0; x < 13; ++x)
      for (int c = 0; c < 3; ++c) ASSERT_EQ(out.u8.at(x, y, c), in.at(x, y, c));
}

TEST(RemapReference, HalfPixelShiftAveragesAndOutsideIsZero) {
  Image<std::uint16_t> in(4, 1, 1);
  const std::uint16_t v[4] = {100, 200, 300, 1000};
  for (int x = 0; x < 4; ++x) in.at(x, 0) = v[x];
  ImageF mx(5, 1), my(5, 1);
  const float sx[5] = {0.5f, 1.25f, 3.0f, 3.5f, -2.0f};
  for (int x = 0; x < 5; ++x) {
    mx.at(x, 0) = sx[x];
    my.at(x, 0) = 0.0f;
  }
  StereoBuffer out;
  ASSERT_TRUE(remap_reference(StereoImage::from(in.view()), mx, my, &out).is_ok());
  EXPECT_EQ(out.u16.at(0, 0), 150);
  EXPECT_EQ(out.u16.at(1, 0), 225);
  EXPECT_EQ(out.u16.at(2, 0), 1000);
  EXPECT_EQ(out.u16.at(3, 0), 500);  // half of the last pixel, half outside (0)
  EXPECT_EQ(out.u16.at(4, 0), 0);
}

TEST(RemapReference, BadMaps) {
  ImageU8 in(4, 4, 1);
  ImageF mx(4, 4), my(3, 4);
  StereoBuffer out;
  EXPECT_EQ(remap_reference(StereoImage::from(in.view()), mx, my, &out).code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace depthcue::stereo
