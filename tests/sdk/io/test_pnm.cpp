// PGM/PPM read/write (depthcue/io/pnm.h): 8 and 16 bit, byte order, bad files.
#include "depthcue/io/pnm.h"

#include <gtest/gtest.h>

#include "io_test_util.h"

namespace depthcue::io {
namespace {

using test::ScratchDir;

PnmImage read_ok(const std::string& path) {
  PnmImage img;
  const Status s = read_pnm(path, &img);
  EXPECT_TRUE(s.is_ok()) << s.to_string();
  return img;
}

TEST(Pnm, SixteenBitSamplesAreBigEndian) {
  ScratchDir dir;
  test::write_bytes(dir.file("a.pgm"), std::string("P5\n2 1\n65535\n\x01\x02\xff\x00", 17));
  const PnmImage img = read_ok(dir.file("a.pgm"));
  ASSERT_EQ(img.pixels.width(), 2);
  EXPECT_TRUE(img.is_16bit());
  EXPECT_EQ(img.pixels.at(0, 0), 0x0102);
  EXPECT_EQ(img.pixels.at(1, 0), 0xff00);
}

TEST(Pnm, HeaderCommentsAndWhitespaceAreSkipped) {
  ScratchDir dir;
  test::write_bytes(dir.file("c.ppm"), "P6 # colour\n# a whole comment line\n1\t1 # size\n255\nabc");
  const PnmImage img = read_ok(dir.file("c.ppm"));
  ASSERT_EQ(img.channels(), 3);
  EXPECT_EQ(img.maxval, 255);
  EXPECT_EQ(img.pixels.at(0, 0, 0), 'a');
  EXPECT_EQ(img.pixels.at(0, 0, 1), 'b');
  EXPECT_EQ(img.pixels.at(0, 0, 2), 'c');
}

TEST(Pnm, AsciiFormsAreRead) {
  ScratchDir dir;
  test::write_bytes(dir.file("p2.pgm"), "P2\n3 2\n1000\n0 1 2\n# comment\n998 999 1000\n");
  PnmImage g = read_ok(dir.file("p2.pgm"));
  ASSERT_EQ(g.pixels.height(), 2);
  EXPECT_EQ(g.maxval, 1000);
  EXPECT_EQ(g.pixels.at(2, 0), 2);
  EXPECT_EQ(g.pixels.at(0, 1), 998);
  EXPECT_EQ(g.pixels.at(2, 1), 1000);
  test::write_bytes(dir.file("p3.ppm"), "P3\n1 2\n255\n1 2 3\n4 5 6\n");
  PnmImage c = read_ok(dir.file("p3.ppm"));
  ASSERT_EQ(c.channels(), 3);
  EXPECT_EQ(c.pixels.at(0, 1, 2), 6);
}

TEST(Pnm, EightBitRoundTrips) {
  ScratchDir dir;
  for (int channels : {1, 3}) {
    ImageU8 img(9, 4, channels);
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 9 * channels; ++x) img.row(y)[x] = static_cast<std::uint8_t>(x * 29 + y * 7);
    const std::string p = dir.file(channels == 1 ? "g.pgm" : "c.ppm");
    ASSERT_TRUE(write_pnm(p, img.cview()).is_ok());
    EXPECT_EQ(test::read_bytes(p).substr(0, 3), channels == 1 ? "P5\n" : "P6\n");
    const PnmImage back = read_ok(p);
    ASSERT_EQ(back.channels(), channels);
    EXPECT_EQ(back.maxval, 255);
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 9 * channels; ++x) ASSERT_EQ(back.pixels.row(y)[x], img.row(y)[x]);
  }
}

TEST(Pnm, SixteenBitRoundTrips) {
  ScratchDir dir;
  for (int maxval : {65535, 1000}) {
    for (int channels : {1, 3}) {
      Image<std::uint16_t> img(5, 3, channels);
      for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 5 * channels; ++x)
          img.row(y)[x] = static_cast<std::uint16_t>((x * 4099 + y * 13) % (maxval + 1));
      const std::string p = dir.file("w" + std::to_string(maxval) + "_" + std::to_string(channels) + ".pnm");
      ASSERT_TRUE(write_pnm(p, img.cview(), maxval).is_ok());
      const PnmImage back = read_ok(p);
      EXPECT_EQ(back.maxval, maxval);
      ASSERT_EQ(back.channels(), channels);
      for (int y = 0; y < 3; ++y)
        for (int x = 0; x < 5 * channels; ++x) ASSERT_EQ(back.pixels.row(y)[x], img.row(y)[x]);
    }
  }
}

TEST(Pnm, WriteRejectsSamplesAboveMaxval) {
  Image<std::uint16_t> img(2, 1, 1);
  img.at(0, 0) = 5;
  img.at(1, 0) = 1001;
  std::vector<std::uint8_t> b;
  const Status s = encode_pnm(img.cview(), 1000, &b);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("(1, 0)"), std::string::npos) << s.message();
  EXPECT_EQ(encode_pnm(img.cview(), 0, &b).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(encode_pnm(img.cview(), 70000, &b).code(), StatusCode::kInvalidArgument);
}

struct BadPnm {
  const char* name;
  std::string bytes;
  const char* expect;
};
class PnmBadFile : public ::testing::TestWithParam<BadPnm> {};

TEST_P(PnmBadFile, FailsNamingTheFile) {
  ScratchDir dir;
  const std::string p = dir.file(std::string(GetParam().name) + ".pgm");
  test::write_bytes(p, GetParam().bytes);
  PnmImage img;
  const Status s = read_pnm(p, &img);
  EXPECT_EQ(s.code(), StatusCode::kBadFormat) << s.to_string();
  EXPECT_NE(s.message().find(p), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(GetParam().expect), std::string::npos) << s.message();
}

INSTANTIATE_TEST_SUITE_P(
    Cases, PnmBadFile,
    ::testing::Values(BadPnm{"empty", "", "not a PGM/PPM"},
                      BadPnm{"pfm_magic", "Pf\n1 1\n-1\nabcd", "not a PGM/PPM"},
                      BadPnm{"p4_bitmap", "P4\n8 1\n\xff", "not a PGM/PPM"},
                      BadPnm{"truncated8", "P5\n4 4\n255\n0123456789", "truncated"},
                      BadPnm{"truncated16", "P5\n2 2\n65535\n0123456", "truncated"},
                      BadPnm{"truncated_ascii", "P2\n2 2\n255\n1 2 3", "truncated"},
                      BadPnm{"absurd_size", "P5\n70000 70000\n255\n", "out of range"},
                      BadPnm{"maxval_zero", "P5\n1 1\n0\nx", "maxval"},
                      BadPnm{"maxval_big", "P5\n1 1\n65536\nxx", "maxval"},
                      BadPnm{"sample_above_maxval", "P5\n2 1\n100\n\x05\xc8", "exceeds maxval"},
                      BadPnm{"ascii_garbage", "P2\n2 1\n255\n1 x\n", "is not an integer"},
                      BadPnm{"bad_width", "P5\nwide 1\n255\nx", "width"}),
    [](const auto& tp) { return std::string(tp.param.name); });

TEST(Pnm, MissingFileIsNotFound) {
  ScratchDir dir;
  PnmImage img;
  const Status s = read_pnm(dir.file("absent.pgm"), &img);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("absent.pgm"), std::string::npos);
}

}  // namespace
}  // namespace depthcue::io
