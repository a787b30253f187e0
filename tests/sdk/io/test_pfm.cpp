// PFM read/write (depthcue/io/pfm.h): byte order, row order, bad files.
#include "depthcue/io/pfm.h"

#include <cmath>
#include <cstring>
#include <limits>

#include <gtest/gtest.h>

#include "io_test_util.h"

namespace depthcue::io {
namespace {

using test::float_bytes;
using test::ScratchDir;

bool same_bits(float a, float b) { return std::memcmp(&a, &b, 4) == 0; }

// A 2x2 file whose rows are stored bottom-to-top: file order 1 2 / 3 4 means
// the top row in memory is 3 4.
std::string pfm_2x2(bool little) {
  std::string s = std::string("Pf\n2 2\n") + (little ? "-1.0" : "1.0") + "\n";
  for (float v : {1.0f, 2.0f, 3.0f, 4.0f}) s += float_bytes(v, little);
  return s;
}

class PfmOrder : public ::testing::TestWithParam<bool> {};

TEST_P(PfmOrder, HandWrittenFileReadsBottomToTop) {
  ScratchDir dir;
  test::write_bytes(dir.file("a.pfm"), pfm_2x2(GetParam()));
  ImageF img;
  ASSERT_TRUE(read_pfm(dir.file("a.pfm"), &img).is_ok());
  ASSERT_EQ(img.width(), 2);
  ASSERT_EQ(img.height(), 2);
  ASSERT_EQ(img.channels(), 1);
  EXPECT_EQ(img.at(0, 0), 3.0f);
  EXPECT_EQ(img.at(1, 0), 4.0f);
  EXPECT_EQ(img.at(0, 1), 1.0f);
  EXPECT_EQ(img.at(1, 1), 2.0f);
}

TEST_P(PfmOrder, WrittenBytesAreBottomToTopInTheGivenByteOrder) {
  const bool little = GetParam();
  ImageF img(2, 2);
  img.at(0, 0) = 3;
  img.at(1, 0) = 4;
  img.at(0, 1) = 1;
  img.at(1, 1) = 2;
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE(encode_pfm(img.cview(), little ? Endian::kLittle : Endian::kBig, &bytes).is_ok());
  const std::string want = std::string("Pf\n2 2\n") + (little ? "-1.0" : "1.0") + "\n" +
                           float_bytes(1, little) + float_bytes(2, little) + float_bytes(3, little) +
                           float_bytes(4, little);
  EXPECT_EQ(std::string(bytes.begin(), bytes.end()), want);
}

TEST_P(PfmOrder, RoundTripKeepsEveryBitIncludingInfAndNan) {
  ScratchDir dir;
  for (int channels : {1, 3}) {
    ImageF img(7, 5, channels);  // odd size; rows are padded in memory
    int k = 0;
    for (int y = 0; y < 5; ++y)
      for (int x = 0; x < 7 * channels; ++x) img.row(y)[x] = 0.37f * static_cast<float>(k++) - 11.0f;
    img.at(1, 1, 0) = std::numeric_limits<float>::infinity();
    img.at(2, 3, 0) = -std::numeric_limits<float>::infinity();
    img.at(3, 4, 0) = std::numeric_limits<float>::quiet_NaN();
    img.at(4, 0, 0) = -0.0f;
    const std::string p = dir.file("rt" + std::to_string(channels) + ".pfm");
    ASSERT_TRUE(write_pfm(p, img.cview(), GetParam() ? Endian::kLittle : Endian::kBig).is_ok());
    ImageF back;
    ASSERT_TRUE(read_pfm(p, &back).is_ok());
    ASSERT_EQ(back.width(), 7);
    ASSERT_EQ(back.height(), 5);
    ASSERT_EQ(back.channels(), channels);
    for (int y = 0; y < 5; ++y)
      for (int x = 0; x < 7 * channels; ++x)
        ASSERT_TRUE(same_bits(img.row(y)[x], back.row(y)[x])) << "x " << x << " y " << y;
  }
}

INSTANTIATE_TEST_SUITE_P(ByteOrder, PfmOrder, ::testing::Values(true, false),
                         [](const auto& tp) { return tp.param ? "Little" : "Big"; });

TEST(Pfm, ScaleMagnitudeIsIgnoredOnlyTheSignMatters) {
  ScratchDir dir;
  std::string s = "Pf\n1 1\n-0.003922\n" + float_bytes(42.5f, true);  // as Middlebury writes it
  test::write_bytes(dir.file("m.pfm"), s);
  ImageF img;
  ASSERT_TRUE(read_pfm(dir.file("m.pfm"), &img).is_ok());
  EXPECT_EQ(img.at(0, 0), 42.5f);
}

TEST(Pfm, WritesInfAsInf) {
  ImageF img(1, 1);
  img.at(0, 0) = std::numeric_limits<float>::infinity();
  std::vector<std::uint8_t> b;
  ASSERT_TRUE(encode_pfm(img.cview(), Endian::kLittle, &b).is_ok());
  EXPECT_EQ(std::string(b.end() - 4, b.end()), float_bytes(std::numeric_limits<float>::infinity(), true));
}

struct BadPfm {
  const char* name;
  std::string bytes;
  const char* expect;  // a piece of the message
};

class PfmBadFile : public ::testing::TestWithParam<BadPfm> {};

TEST_P(PfmBadFile, FailsNamingTheFile) {
  ScratchDir dir;
  const std::string p = dir.file(std::string(GetParam().name) + ".pfm");
  test::write_bytes(p, GetParam().bytes);
  ImageF img;
  const Status s = read_pfm(p, &img);
  EXPECT_EQ(s.code(), StatusCode::kBadFormat) << s.to_string();
  EXPECT_NE(s.message().find(p), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(GetParam().expect), std::string::npos) << s.message();
}

std::string truncated() {
  std::string s = pfm_2x2(true);
  return s.substr(0, s.size() - 3);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, PfmBadFile,
    ::testing::Values(BadPfm{"empty", "", "not a PFM"},
                      BadPfm{"wrong_magic", "P5\n2 2\n255\nabcd", "not a PFM"},
                      BadPfm{"png_bytes", "\x89PNG\r\n\x1a\n", "not a PFM"},
                      BadPfm{"truncated", truncated(), "truncated"},
                      BadPfm{"header_only", "Pf\n4000 4000\n-1.0\n", "truncated"},
                      BadPfm{"absurd_side", "Pf\n100000 10\n-1.0\n", "out of range"},
                      BadPfm{"absurd_area", "Pf\n60000 60000\n-1.0\n", "out of range"},
                      BadPfm{"huge_number", "Pf\n99999999999999 1\n-1.0\n", "width"},
                      BadPfm{"zero_width", "Pf\n0 2\n-1.0\n", "out of range"},
                      BadPfm{"negative_height", "Pf\n2 -2\n-1.0\n", "height"},
                      BadPfm{"zero_scale", "Pf\n1 1\n0\nabcd", "scale"},
                      BadPfm{"nan_scale", "Pf\n1 1\nnan\nabcd", "scale"},
                      BadPfm{"text_scale", "Pf\n1 1\nxyz\nabcd", "scale"},
                      BadPfm{"no_space_after_header", "Pf\n1 1\n-1", "whitespace"}),
    [](const auto& tp) { return std::string(tp.param.name); });

TEST(Pfm, MissingFileIsNotFound) {
  ScratchDir dir;
  ImageF img;
  const Status s = read_pfm(dir.file("absent.pfm"), &img);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("absent.pfm"), std::string::npos);
}

TEST(Pfm, RejectsTwoChannelImages) {
  ImageF img(2, 2, 2);
  std::vector<std::uint8_t> b;
  EXPECT_EQ(encode_pfm(img.cview(), Endian::kLittle, &b).code(), StatusCode::kInvalidArgument);
}

// The real Middlebury 2014 ground truth (shared data; skipped where absent).
TEST(Pfm, ReadsMiddlebury2014GroundTruth) {
  const std::string p = test::shared_stereo_file("middlebury2014/Motorcycle/disp0GT.pfm");
  if (p.empty()) GTEST_SKIP() << "shared stereo data not on this machine";
  ImageF img;
  ASSERT_TRUE(read_pfm(p, &img).is_ok());
  ASSERT_EQ(img.width(), 741);
  ASSERT_EQ(img.height(), 497);
  long long finite = 0;
  float mx = 0;
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x)
      if (std::isfinite(img.at(x, y))) {
        ++finite;
        mx = std::max(mx, img.at(x, y));
      } else {
        ASSERT_TRUE(std::isinf(img.at(x, y))) << "missing GT is inf, never NaN";
      }
  // The data README: 97.9 % valid, max d 62.9.
  EXPECT_NEAR(static_cast<double>(finite) / (741.0 * 497.0), 0.979, 0.002);
  EXPECT_NEAR(mx, 62.9, 0.1);
}

}  // namespace
}  // namespace depthcue::io
