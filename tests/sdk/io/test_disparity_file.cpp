// Disparity files with scale and missing value (depthcue/io/disparity_file.h).
#include "depthcue/io/disparity_file.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "depthcue/io/pfm.h"
#include "depthcue/io/pnm.h"
#include "depthcue/pixel_formulas.h"
#include "io_test_util.h"

namespace depthcue::io {
namespace {

using test::ScratchDir;
constexpr float kInf = std::numeric_limits<float>::infinity();

TEST(DisparityFile, PgmWithScaleAndMissingZero) {
  ScratchDir dir;
  Image<std::uint16_t> raw(4, 1, 1);
  raw.at(0, 0) = 0;    // missing
  raw.at(1, 0) = 4;    // 1 px at scale 4
  raw.at(2, 0) = 221;  // 55.25 px
  raw.at(3, 0) = 255;
  ASSERT_TRUE(write_pnm(dir.file("d.pgm"), raw.cview(), 255).is_ok());
  DisparityFiles files;
  ImageF d;
  DisparityCoding c;
  c.scale = 4;
  ASSERT_TRUE(files.load(dir.file("d.pgm"), c, &d).is_ok());
  EXPECT_EQ(d.at(0, 0), px::kMissing);
  EXPECT_FLOAT_EQ(d.at(1, 0), 1.0f);
  EXPECT_FLOAT_EQ(d.at(2, 0), 55.25f);
  EXPECT_FLOAT_EQ(d.at(3, 0), 63.75f);
  // Another missing value: 255 means missing, 0 is a valid zero disparity.
  c.missing = 255;
  ASSERT_TRUE(files.load(dir.file("d.pgm"), c, &d).is_ok());
  EXPECT_EQ(d.at(0, 0), 0.0f);
  EXPECT_EQ(d.at(3, 0), px::kMissing);
}

TEST(DisparityFile, PfmInfNanAndNegativeAreMissing) {
  ScratchDir dir;
  ImageF raw(5, 1);
  raw.at(0, 0) = kInf;
  raw.at(1, 0) = std::numeric_limits<float>::quiet_NaN();
  raw.at(2, 0) = -3.0f;
  raw.at(3, 0) = 0.0f;
  raw.at(4, 0) = 12.5f;
  ASSERT_TRUE(write_pfm(dir.file("d.pfm"), raw.cview()).is_ok());
  DisparityFiles files;
  ImageF d;
  ASSERT_TRUE(files.load(dir.file("d.pfm"), {}, &d).is_ok());
  EXPECT_EQ(d.at(0, 0), px::kMissing);
  EXPECT_EQ(d.at(1, 0), px::kMissing);
  EXPECT_EQ(d.at(2, 0), px::kMissing);
  EXPECT_EQ(d.at(3, 0), 0.0f) << "PFM: 0 is a valid disparity unless --missing 0 says otherwise";
  EXPECT_EQ(d.at(4, 0), 12.5f);
  DisparityCoding c;
  c.missing = 0.0;
  c.scale = 0.5;
  ASSERT_TRUE(files.load(dir.file("d.pfm"), c, &d).is_ok());
  EXPECT_EQ(d.at(3, 0), px::kMissing);
  EXPECT_EQ(d.at(4, 0), 25.0f);
}

// A finite stored value that the scale takes beyond float's range read as an
// infinite disparity, counted valid (found by the disparity file fuzz target).
TEST(DisparityFile, ValuesScaledBeyondFloatAreMissing) {
  ImageF raw(3, 1);
  raw.at(0, 0) = 3e38f;
  raw.at(1, 0) = -3e38f;
  raw.at(2, 0) = 1e38f;
  ImageF d;
  EXPECT_EQ(1, stored_to_disparity(raw.cview(), 0.5, kInf, &d));
  EXPECT_EQ(d.at(0, 0), px::kMissing);
  EXPECT_EQ(d.at(1, 0), px::kMissing);
  EXPECT_FLOAT_EQ(d.at(2, 0), 2e38f);
}

TEST(DisparityFile, PfmSaveLoadIsExactAndWritesInfForMissing) {
  ScratchDir dir;
  ImageF d(6, 4);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 6; ++x) d.at(x, y) = 0.1234f * static_cast<float>(x + 10 * y);
  d.at(2, 1) = px::kMissing;
  d.at(3, 3) = std::numeric_limits<float>::quiet_NaN();
  DisparityFiles files;
  ASSERT_TRUE(files.save(dir.file("o.pfm"), d.cview(), {}).is_ok());
  ImageF raw;
  ASSERT_TRUE(read_pfm(dir.file("o.pfm"), &raw).is_ok());
  EXPECT_EQ(raw.at(2, 1), kInf);
  EXPECT_EQ(raw.at(3, 3), kInf);
  ImageF back;
  ASSERT_TRUE(files.load(dir.file("o.pfm"), {}, &back).is_ok());
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 6; ++x)
      EXPECT_EQ(back.at(x, y), px::is_valid_disparity(d.at(x, y)) ? d.at(x, y) : px::kMissing);
}

TEST(DisparityFile, SixteenBitPgmRoundsToTheScale) {
  ScratchDir dir;
  ImageF d(3, 1);
  d.at(0, 0) = 10.3f;
  d.at(1, 0) = px::kMissing;
  d.at(2, 0) = 200.0f;
  DisparityFiles files;
  DisparityCoding c;
  c.scale = 256;  // KITTI
  ASSERT_TRUE(files.save(dir.file("k.pgm"), d.cview(), c).is_ok());
  PnmImage raw;
  ASSERT_TRUE(read_pnm(dir.file("k.pgm"), &raw).is_ok());
  EXPECT_EQ(raw.maxval, 65535);
  EXPECT_EQ(raw.pixels.at(0, 0), 2637);  // round(10.3 * 256) = round(2636.8)
  EXPECT_EQ(raw.pixels.at(1, 0), 0);
  EXPECT_EQ(raw.pixels.at(2, 0), 51200);
  ImageF back;
  ASSERT_TRUE(files.load(dir.file("k.pgm"), c, &back).is_ok());
  EXPECT_NEAR(back.at(0, 0), 10.3f, 0.5f / 256);
  EXPECT_EQ(back.at(1, 0), px::kMissing);
}

TEST(DisparityFile, ValuesThatDoNotFitAreAnErrorNotAClamp) {
  ScratchDir dir;
  ImageF d(2, 2);
  d.fill(10.0f);
  d.at(1, 1) = 64.0f;  // 64 * 4 = 256 > 255
  DisparityFiles files;
  DisparityCoding c;
  c.scale = 4;
  c.bits = 8;
  const Status s = files.save(dir.file("m.pgm"), d.cview(), c);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("(1, 1)"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("m.pgm"), std::string::npos) << s.message();
  EXPECT_FALSE(test::exists(dir.file("m.pgm")));
  d.at(1, 1) = 63.75f;
  EXPECT_TRUE(files.save(dir.file("m.pgm"), d.cview(), c).is_ok());
}

TEST(DisparityFile, BadCodingAndUnknownExtension) {
  ScratchDir dir;
  DisparityFiles files;
  ImageF d(1, 1);
  d.fill(1);
  DisparityCoding c;
  c.scale = 0;
  EXPECT_NE(files.save(dir.file("a.pfm"), d.cview(), c).message().find("scale"), std::string::npos);
  c.scale = std::nan("");
  EXPECT_EQ(files.load(dir.file("a.pfm"), c, &d).code(), StatusCode::kInvalidArgument);
  c = {};
  c.bits = 12;
  EXPECT_NE(files.save(dir.file("a.pgm"), d.cview(), c).message().find("bits"), std::string::npos);
  c = {};
  c.missing = 0.5;  // not an integer sample
  EXPECT_NE(files.save(dir.file("a.pgm"), d.cview(), c).message().find("missing"), std::string::npos);
  const Status s = files.load(dir.file("a.tiff"), {}, &d);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("a.tiff"), std::string::npos);
  EXPECT_NE(s.message().find("PFM (.pfm)"), std::string::npos) << s.message();
  EXPECT_TRUE(dir.files().empty());
}

TEST(DisparityFile, ColourFilesAreNotDisparityMaps) {
  ScratchDir dir;
  ImageF rgb(2, 2, 3);
  rgb.fill(1);
  ASSERT_TRUE(write_pfm(dir.file("c.pfm"), rgb.cview()).is_ok());
  ImageU8 ppm(2, 2, 3);
  ppm.fill(1);
  ASSERT_TRUE(write_pnm(dir.file("c.pgm"), ppm.cview()).is_ok());  // a PPM under a .pgm name
  DisparityFiles files;
  ImageF d;
  EXPECT_EQ(files.load(dir.file("c.pfm"), {}, &d).code(), StatusCode::kBadFormat);
  EXPECT_EQ(files.load(dir.file("c.pgm"), {}, &d).code(), StatusCode::kBadFormat);
}

TEST(DisparityFile, LoadErrorsNameTheFile) {
  ScratchDir dir;
  DisparityFiles files;
  ImageF d;
  Status s = files.load(dir.file("none.pfm"), {}, &d);
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_NE(s.message().find("none.pfm"), std::string::npos);
  test::write_bytes(dir.file("t.pfm"), "Pf\n10 10\n-1\n0123");
  s = files.load(dir.file("t.pfm"), {}, &d);
  EXPECT_EQ(s.code(), StatusCode::kBadFormat);
  EXPECT_NE(s.message().find("t.pfm"), std::string::npos);
  EXPECT_NE(s.message().find("truncated"), std::string::npos);
}

TEST(DisparityFile, LaterFormatsTakePrecedence) {
  class Fake final : public DisparityFormat {
   public:
    const char* name() const override { return "FAKE"; }
    std::vector<std::string> extensions() const override { return {".pgm"}; }
    bool integer_samples() const override { return true; }
    double default_missing() const override { return 7; }
    Status decode(const std::vector<std::uint8_t>&, const std::string&, ImageF* s) const override {
      s->resize(1, 1, 1);
      s->fill(7);
      return Status::ok();
    }
    Status encode(ImageView<const float>, int, std::vector<std::uint8_t>*) const override {
      return Status::ok();
    }
  };
  DisparityFiles files;
  files.add(std::make_shared<Fake>());
  ASSERT_NE(files.find("x.PGM"), nullptr);
  EXPECT_STREQ(files.find("x.PGM")->name(), "FAKE");
  EXPECT_STREQ(files.find("x.pfm")->name(), "PFM");
  EXPECT_EQ(files.find("x.png"), nullptr);
}

}  // namespace
}  // namespace depthcue::io
