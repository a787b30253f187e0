// Image files through OpenCV (depthcue/io/cv/image_file.h), palette PNGs included.
#include "depthcue/io/cv/image_file.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "../io_test_util.h"
#include "depthcue/io/file.h"
#include "png_fixture.h"

namespace depthcue::io {
namespace {

using test::ScratchDir;

ImageU8 pattern(int w, int h) {
  ImageU8 img(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      img.at(x, y, 0) = static_cast<std::uint8_t>(x * 7 + y);
      img.at(x, y, 1) = static_cast<std::uint8_t>(255 - x * 3);
      img.at(x, y, 2) = static_cast<std::uint8_t>((x / 4 + y / 4) % 2 ? 200 : 30);
    }
  return img;
}

TEST(ImageFile, PngRoundTripIsExactAndKeepsChannelOrder) {
  ScratchDir dir;
  const ImageU8 img = pattern(37, 21);
  ASSERT_TRUE(write_image(dir.file("a.png"), img.cview()).is_ok());
  ImageU8 back;
  ASSERT_TRUE(read_rgb8(dir.file("a.png"), &back).is_ok());
  ASSERT_EQ(back.width(), 37);
  ASSERT_EQ(back.height(), 21);
  ASSERT_EQ(back.channels(), 3);
  for (int y = 0; y < 21; ++y)
    for (int x = 0; x < 37; ++x)
      for (int c = 0; c < 3; ++c) ASSERT_EQ(back.at(x, y, c), img.at(x, y, c)) << x << "," << y << "," << c;
}

TEST(ImageFile, JpegRoundTripIsClose) {
  ScratchDir dir;
  ImageU8 img(64, 48, 3);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      img.at(x, y, 0) = static_cast<std::uint8_t>(200 - x);  // smooth, red-dominant
      img.at(x, y, 1) = static_cast<std::uint8_t>(60 + y);
      img.at(x, y, 2) = 40;
    }
  ASSERT_TRUE(write_image(dir.file("a.jpg"), img.cview(), 95).is_ok());
  ImageU8 back;
  ASSERT_TRUE(read_rgb8(dir.file("a.jpg"), &back).is_ok());
  double err = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x)
      for (int c = 0; c < 3; ++c) err += std::abs(back.at(x, y, c) - img.at(x, y, c));
  EXPECT_LT(err / (64 * 48 * 3), 2.0);
  EXPECT_GT(back.at(5, 5, 0), back.at(5, 5, 2) + 100) << "R and B must not be swapped";
}

TEST(ImageFile, GreyPngsKeepTheirSamples) {
  ScratchDir dir;
  Image<std::uint16_t> w16(5, 2, 1);
  for (int i = 0; i < 10; ++i) w16.at(i % 5, i / 5) = static_cast<std::uint16_t>(i * 6553 + 1);
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE(encode_image16(dir.file("w.png"), w16.cview(), &bytes).is_ok());
  ASSERT_TRUE(write_file_atomically(dir.file("w.png"), bytes).is_ok());
  GreyImage g;
  ASSERT_TRUE(read_grey(dir.file("w.png"), &g).is_ok());
  EXPECT_EQ(g.bits, 16);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(g.samples.at(i % 5, i / 5), w16.at(i % 5, i / 5));

  ImageU8 g8(3, 1, 1);
  g8.at(0, 0) = 0;
  g8.at(1, 0) = 17;
  g8.at(2, 0) = 255;
  ASSERT_TRUE(write_image(dir.file("g.png"), g8.cview()).is_ok());
  ASSERT_TRUE(read_grey(dir.file("g.png"), &g).is_ok());
  EXPECT_EQ(g.bits, 8);
  EXPECT_EQ(g.samples.at(1, 0), 17);
  ImageU8 rgb;  // grey read as RGB: replicated
  ASSERT_TRUE(read_rgb8(dir.file("g.png"), &rgb).is_ok());
  EXPECT_EQ(rgb.at(1, 0, 0), 17);
  EXPECT_EQ(rgb.at(1, 0, 2), 17);
}

// Palette PNGs: the value is the palette entry, never the raw index.
class PalettePng : public ::testing::TestWithParam<int> {};

TEST_P(PalettePng, ExpandsThroughThePalette) {
  const int bits = GetParam();
  const int entries = 1 << bits;
  std::vector<std::uint8_t> pal;
  for (int i = 0; i < entries; ++i) {
    const auto v = static_cast<std::uint8_t>(255 - (255 / (entries - 1)) * i);  // reversed greys
    pal.insert(pal.end(), {v, v, v});
  }
  const int w = 13, h = 3;  // odd width: the last byte of a row is partly padding
  std::vector<int> idx;
  for (int i = 0; i < w * h; ++i) idx.push_back((i * 5 + i / w) % entries);
  ScratchDir dir;
  test::write_bytes(dir.file("p.png"), test::palette_png(w, h, bits, idx, pal));
  GreyImage g;
  const Status s = read_grey(dir.file("p.png"), &g);
  ASSERT_TRUE(s.is_ok()) << s.to_string();
  ASSERT_EQ(g.samples.width(), w);
  EXPECT_EQ(g.bits, 8);
  for (int i = 0; i < w * h; ++i)
    ASSERT_EQ(g.samples.at(i % w, i / w), pal[static_cast<std::size_t>(3 * idx[static_cast<std::size_t>(i)])])
        << "pixel " << i << " index " << idx[static_cast<std::size_t>(i)];
}

INSTANTIATE_TEST_SUITE_P(IndexBits, PalettePng, ::testing::Values(1, 2, 4, 8));

TEST(ImageFile, ColourPaletteIsNotAGreyMap) {
  ScratchDir dir;
  test::write_bytes(dir.file("c.png"), test::palette_png(2, 1, 1, {0, 1}, {10, 10, 10, 200, 0, 0}));
  GreyImage g;
  const Status s = read_grey(dir.file("c.png"), &g);
  EXPECT_EQ(s.code(), StatusCode::kBadFormat);
  EXPECT_NE(s.message().find("(1, 0)"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("c.png"), std::string::npos) << s.message();
  ImageU8 rgb;  // ... but it is a valid colour image
  ASSERT_TRUE(read_rgb8(dir.file("c.png"), &rgb).is_ok());
  EXPECT_EQ(rgb.at(1, 0, 0), 200);
  EXPECT_EQ(rgb.at(1, 0, 1), 0);
}

// The palette PNGs of the real data that tests/data holds (always present).
TEST(ImageFile, MiddleburyNonoccMaskIsZeroOr255) {
  for (const char* scene : {"cones", "teddy"}) {
    const std::string base = test::test_data_file(std::string("middlebury2003/") + scene + "/");
    GreyImage mask, gt;
    ASSERT_TRUE(read_grey(base + "nonocc.png", &mask).is_ok()) << scene;
    ASSERT_TRUE(read_grey(base + "disp2.png", &gt).is_ok()) << scene;
    long long ones = 0;
    for (int y = 0; y < mask.samples.height(); ++y)
      for (int x = 0; x < mask.samples.width(); ++x) {
        const int m = mask.samples.at(x, y);
        ASSERT_TRUE(m == 0 || m == 255) << scene << " (" << x << ", " << y << ") = " << m;
        if (m == 255) {
          ++ones;
          ASSERT_GT(gt.samples.at(x, y), 0) << "an evaluated pixel has ground truth";
        }
      }
    EXPECT_GT(ones, mask.samples.width() * mask.samples.height() * 8 / 10) << scene;
  }
}

// The other palette files the data README lists (shared data; skipped where absent).
TEST(ImageFile, SharedPaletteFilesDecodeToTheirGreyLevels) {
  const std::string gt_path = test::shared_stereo_file("middlebury2001/tsukuba/groundtruth.png");
  if (gt_path.empty()) GTEST_SKIP() << "shared stereo data not on this machine";
  GreyImage gt, all, aloe, disc;
  ASSERT_TRUE(read_grey(gt_path, &gt).is_ok());
  ASSERT_TRUE(read_grey(test::shared_stereo_file("middlebury2001/tsukuba/all.png"), &all).is_ok());
  ASSERT_TRUE(read_grey(test::shared_stereo_file("opencv_aloe/disp1.png"), &aloe).is_ok());
  ASSERT_TRUE(read_grey(test::shared_stereo_file("middlebury2003/cones/disc.png"), &disc).is_ok());
  // tsukuba GT (4-bit palette): d = value / 16, max 14 px; raw indices would be < 16.
  int mx = 0;
  for (int y = 0; y < gt.samples.height(); ++y)
    for (int x = 0; x < gt.samples.width(); ++x) {
      const int v = gt.samples.at(x, y);
      ASSERT_EQ(v % 16, 0) << "(" << x << ", " << y << ")";
      mx = std::max(mx, v);
      ASSERT_EQ(all.samples.at(x, y), v > 0 ? 255 : 0) << "tsukuba all.png marks the pixels with GT";
    }
  EXPECT_EQ(mx, 224);
  int amx = 0;
  for (int y = 0; y < aloe.samples.height(); ++y)
    for (int x = 0; x < aloe.samples.width(); ++x) amx = std::max<int>(amx, aloe.samples.at(x, y));
  EXPECT_EQ(amx, 211);  // 105.5 px at scale 2
  for (int y = 0; y < disc.samples.height(); ++y)
    for (int x = 0; x < disc.samples.width(); ++x) {
      const int v = disc.samples.at(x, y);
      ASSERT_TRUE(v == 0 || v == 128 || v == 255) << v;
    }
}

TEST(ImageFile, BadFilesFailNamingTheFile) {
  ScratchDir dir;
  ImageU8 rgb;
  Status s = read_rgb8(dir.file("missing.png"), &rgb);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("missing.png"), std::string::npos);

  test::write_bytes(dir.file("text.png"), "this is not a picture");
  s = read_rgb8(dir.file("text.png"), &rgb);
  EXPECT_EQ(s.code(), StatusCode::kBadFormat);
  EXPECT_NE(s.message().find("text.png"), std::string::npos);

  test::write_bytes(dir.file("empty.png"), "");
  EXPECT_EQ(read_rgb8(dir.file("empty.png"), &rgb).code(), StatusCode::kBadFormat);

  const ImageU8 img = pattern(40, 30);
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE(encode_image("x.png", img.cview(), &bytes).is_ok());
  test::write_bytes(dir.file("cut.png"), std::string(bytes.begin(), bytes.begin() + 30));
  s = read_rgb8(dir.file("cut.png"), &rgb);
  EXPECT_EQ(s.code(), StatusCode::kBadFormat);
  EXPECT_NE(s.message().find("cut.png"), std::string::npos);

  GreyImage g;
  EXPECT_EQ(read_grey(dir.file("text.png"), &g).code(), StatusCode::kBadFormat);

  // A PNG whose header claims 60000 x 60000 px is refused before any pixel is
  // allocated.
  std::string ihdr = test::be32(60000) + test::be32(60000) + std::string("\x08\x00\x00\x00\x00", 5);
  test::write_bytes(dir.file("huge.png"),
                    std::string("\x89PNG\r\n\x1a\n", 8) + test::png_chunk("IHDR", ihdr) + test::png_chunk("IEND", ""));
  s = read_grey(dir.file("huge.png"), &g);
  EXPECT_EQ(s.code(), StatusCode::kBadFormat);
  EXPECT_NE(s.message().find("huge.png"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("out of range"), std::string::npos) << s.message();
  EXPECT_EQ(read_rgb8(dir.file("huge.png"), &rgb).code(), StatusCode::kBadFormat);
}

TEST(ImageFile, WriteErrorsNameTheFile) {
  ScratchDir dir;
  const ImageU8 img = pattern(4, 4);
  Status s = write_image(dir.file("out.nosuchformat"), img.cview());
  EXPECT_FALSE(s.is_ok());
  EXPECT_NE(s.message().find("out.nosuchformat"), std::string::npos) << s.message();
  s = write_image(dir.file("noext"), img.cview());
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  s = write_image(dir.file("a/b.png"), img.cview());
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("a/b.png"), std::string::npos);
  EXPECT_EQ(write_image(dir.file("q.jpg"), img.cview(), 0).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(can_write_image("a/b.PNG"));
  EXPECT_TRUE(can_write_image("b.jpg"));
  EXPECT_FALSE(can_write_image("b.nosuchformat"));
  EXPECT_FALSE(can_write_image("noext"));
  EXPECT_TRUE(dir.files().empty());
}

}  // namespace
}  // namespace depthcue::io
