// Camera pixels to RGB: Mono8, RGB8 and the four Bayer mosaics, one view of a
// side-by-side frame at a time, checked on real images (Middlebury 2003).
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "depthcue/io/cv/image_file.h"
#include "mosaic.h"
#include "pixel_convert.h"

namespace depthcue::capture {
namespace {

using detail::RawFrame;

ImageU8 load(const std::string& rel) {
  ImageU8 img;
  const Status st = io::read_rgb8(std::string(DEPTHCUE_TEST_DATA_DIR) + "/" + rel, &img);
  if (!st) ADD_FAILURE() << st.to_string();
  return img;
}

RawFrame raw_of(const std::vector<std::uint8_t>& bytes, int w, int h, AravisPixelFormat f, std::ptrdiff_t stride = 0) {
  RawFrame r;
  r.data = bytes.data();
  r.size = bytes.size();
  r.width = w;
  r.height = h;
  r.format = f;
  r.stride = stride > 0 ? stride : static_cast<std::ptrdiff_t>(w) * detail::bytes_per_pixel(f);
  return r;
}

TEST(PixelConvert, Rgb8IsCopiedBitExactFromEitherHalf) {
  const ImageU8 l = load("middlebury2003/cones/im2.png"), r = load("middlebury2003/cones/im6.png");
  const auto bytes = testing_util::side_by_side(l, r, AravisPixelFormat::kRgb8);
  const RawFrame raw = raw_of(bytes, 2 * l.width(), l.height(), AravisPixelFormat::kRgb8);
  ImageU8 out;
  ASSERT_TRUE(detail::convert_to_rgb(raw, 0, l.width(), &out).is_ok());
  EXPECT_TRUE(testing_util::equal(out, l));
  ASSERT_TRUE(detail::convert_to_rgb(raw, l.width(), l.width(), &out).is_ok());
  EXPECT_TRUE(testing_util::equal(out, r));
}

TEST(PixelConvert, Mono8IsReplicated) {
  const ImageU8 l = load("middlebury2003/teddy/im2.png");
  const auto bytes = testing_util::encode(l, AravisPixelFormat::kMono8);
  ImageU8 out;
  ASSERT_TRUE(detail::convert_to_rgb(raw_of(bytes, l.width(), l.height(), AravisPixelFormat::kMono8), 0, l.width(), &out)
                  .is_ok());
  EXPECT_TRUE(testing_util::equal(out, testing_util::grey_rgb(l)));
}

TEST(PixelConvert, RowPaddingIsSkipped) {
  const int w = 37, h = 11, pad = 5;
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>((w + pad) * h), 0xEE);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) bytes[y * (w + pad) + x] = static_cast<std::uint8_t>(x * 7 + y);
  ImageU8 out;
  ASSERT_TRUE(detail::convert_to_rgb(raw_of(bytes, w, h, AravisPixelFormat::kMono8, w + pad), 0, w, &out).is_ok());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) ASSERT_EQ(out.at(x, y, 1), static_cast<std::uint8_t>(x * 7 + y));
}

TEST(PixelConvert, BadWindowsAndShortFramesAreErrors) {
  std::vector<std::uint8_t> bytes(100);
  ImageU8 out;
  EXPECT_EQ(detail::convert_to_rgb(raw_of(bytes, 10, 10, AravisPixelFormat::kMono8), 6, 5, &out).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(detail::convert_to_rgb(raw_of(bytes, 10, 11, AravisPixelFormat::kMono8), 0, 10, &out).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(detail::convert_to_rgb(raw_of(bytes, 10, 10, AravisPixelFormat::kRgb8), 0, 10, &out).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(detail::convert_to_rgb(raw_of(bytes, 10, 10, AravisPixelFormat::kBayerRg8), 3, 4, &out).code(),
            StatusCode::kInvalidArgument);  // odd start column breaks the mosaic's phase
}

TEST(PixelConvert, CheckFrameNamesWhatCannotBeConverted) {
  std::vector<std::uint8_t> bytes(100);
  EXPECT_TRUE(detail::check_frame(raw_of(bytes, 10, 10, AravisPixelFormat::kMono8)).is_ok());
  const Status short_frame = detail::check_frame(raw_of(bytes, 10, 10, AravisPixelFormat::kRgb8));
  EXPECT_EQ(short_frame.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(short_frame.message(), "frame of 10x10 px needs more than its 100 bytes");
  EXPECT_FALSE(detail::check_frame(raw_of(bytes, 10, 10, AravisPixelFormat::kMono8, 11)).is_ok()) << "row padding";
  EXPECT_FALSE(detail::check_frame(raw_of(bytes, 10, 10, AravisPixelFormat::kCurrent)).is_ok());
  RawFrame none = raw_of(bytes, 10, 10, AravisPixelFormat::kMono8);
  none.data = nullptr;
  EXPECT_EQ(detail::check_frame(none).message(), "frame of 10x10 px has no image data");
}

class Bayer : public ::testing::TestWithParam<AravisPixelFormat> {};

TEST_P(Bayer, DemosaicKeepsEverySampleAndNeverBleedsAcrossTheSeam) {
  if (!detail::bayer_supported()) GTEST_SKIP() << "this build has no OpenCV to demosaic Bayer";
  const AravisPixelFormat f = GetParam();
  const ImageU8 l = load("middlebury2003/cones/im2.png"), r = load("middlebury2003/teddy/im6.png");
  const auto bytes = testing_util::side_by_side(l, r, f);
  const RawFrame raw = raw_of(bytes, 2 * l.width(), l.height(), f);
  for (int view = 0; view < 2; ++view) {
    const ImageU8& truth = view == 0 ? l : r;
    ImageU8 out;
    ASSERT_TRUE(detail::convert_to_rgb(raw, view * l.width(), l.width(), &out).is_ok());
    ASSERT_EQ(out.width(), l.width());
    // 1. At every pixel the colour the mosaic sampled there comes back exactly
    //    (which also proves the pattern's phase: a wrong one fails everywhere).
    long exact = 0, total = 0;
    double err = 0;
    for (int y = 1; y + 1 < out.height(); ++y)
      for (int x = 1; x + 1 < out.width(); ++x) {
        const int c = testing_util::bayer_channel(f, x, y);
        ++total;
        if (out.at(x, y, c) == truth.at(x, y, c)) ++exact;
        for (int k = 0; k < 3; ++k) err += std::abs(int(out.at(x, y, k)) - int(truth.at(x, y, k)));
      }
    EXPECT_EQ(exact, total) << to_string(f) << " view " << view;
    // 2. The interpolated colours are close to the original photograph.
    EXPECT_LT(err / (3.0 * total), 6.0) << to_string(f) << " view " << view;
    // 3. The view is demosaiced on its own: identical to demosaicing a copy of it alone.
    const auto alone = testing_util::encode(truth, f);
    ImageU8 ref;
    ASSERT_TRUE(detail::convert_to_rgb(raw_of(alone, l.width(), l.height(), f), 0, l.width(), &ref).is_ok());
    EXPECT_TRUE(testing_util::equal(out, ref)) << to_string(f) << " view " << view;
  }
}

INSTANTIATE_TEST_SUITE_P(AllPatterns, Bayer,
                         ::testing::Values(AravisPixelFormat::kBayerRg8, AravisPixelFormat::kBayerGr8,
                                           AravisPixelFormat::kBayerGb8, AravisPixelFormat::kBayerBg8),
                         [](const auto& p) { return std::string(to_string(p.param)); });

}  // namespace
}  // namespace depthcue::capture
