// Grey PNG disparity files (depthcue/io/cv/disparity_png.h) on real and synthetic maps.
#include "depthcue/io/cv/disparity_png.h"

#include <cmath>

#include <gtest/gtest.h>

#include "../io_test_util.h"
#include "depthcue/io/cv/image_file.h"
#include "depthcue/io/pfm.h"
#include "depthcue/pixel_formulas.h"

namespace depthcue::io {
namespace {

using test::ScratchDir;

TEST(DisparityPng, KittiStyleSixteenBitRoundTrip) {
  ScratchDir dir;
  ImageF d(7, 3);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 7; ++x) d.at(x, y) = 1.5f + 30.25f * static_cast<float>(x) + 0.01f * static_cast<float>(y);
  d.at(3, 1) = px::kMissing;
  const DisparityFiles files = cv_disparity_files();
  DisparityCoding c;
  c.scale = 256;
  ASSERT_TRUE(files.save(dir.file("k.png"), d.cview(), c).is_ok());
  GreyImage raw;
  ASSERT_TRUE(read_grey(dir.file("k.png"), &raw).is_ok());
  EXPECT_EQ(raw.bits, 16);
  EXPECT_EQ(raw.samples.at(3, 1), 0);
  EXPECT_EQ(raw.samples.at(1, 0), static_cast<int>(std::lround(31.75 * 256)));
  ImageF back;
  ASSERT_TRUE(files.load(dir.file("k.png"), c, &back).is_ok());
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 7; ++x) {
      if (x == 3 && y == 1) {
        EXPECT_EQ(back.at(x, y), px::kMissing);
      } else {
        EXPECT_NEAR(back.at(x, y), d.at(x, y), 0.5 / 256 + 1e-6);
      }
    }
}

TEST(DisparityPng, MiddleburyStyleEightBitRoundTrip) {
  ScratchDir dir;
  ImageF d(3, 1);
  d.at(0, 0) = 10.25f;
  d.at(1, 0) = px::kMissing;
  d.at(2, 0) = 63.75f;
  const DisparityFiles files = cv_disparity_files();
  DisparityCoding c;
  c.scale = 4;
  c.bits = 8;
  ASSERT_TRUE(files.save(dir.file("m.png"), d.cview(), c).is_ok());
  GreyImage raw;
  ASSERT_TRUE(read_grey(dir.file("m.png"), &raw).is_ok());
  EXPECT_EQ(raw.bits, 8);
  EXPECT_EQ(raw.samples.at(0, 0), 41);
  EXPECT_EQ(raw.samples.at(2, 0), 255);
  ImageF back;
  ASSERT_TRUE(files.load(dir.file("m.png"), c, &back).is_ok());
  EXPECT_EQ(back.at(0, 0), 10.25f);
  EXPECT_EQ(back.at(1, 0), px::kMissing);
  d.at(2, 0) = 64.0f;  // 256 does not fit 8 bits
  EXPECT_EQ(files.save(dir.file("m2.png"), d.cview(), c).code(), StatusCode::kInvalidArgument);
}

TEST(DisparityPng, ConesGroundTruthAtScaleFour) {
  const DisparityFiles files = cv_disparity_files();
  DisparityCoding c;
  c.scale = 4;
  ImageF d;
  ASSERT_TRUE(files.load(test::test_data_file("middlebury2003/cones/disp2.png"), c, &d).is_ok());
  ASSERT_EQ(d.width(), 450);
  ASSERT_EQ(d.height(), 375);
  long long valid = 0;
  float mx = 0;
  for (int y = 0; y < d.height(); ++y)
    for (int x = 0; x < d.width(); ++x)
      if (d.at(x, y) >= 0) {
        ++valid;
        mx = std::max(mx, d.at(x, y));
        ASSERT_EQ(d.at(x, y) * 4, std::floor(d.at(x, y) * 4)) << "quarter-pixel steps";
      }
  // The data README: 96.8 % valid, max d 55.
  EXPECT_NEAR(static_cast<double>(valid) / (450.0 * 375.0), 0.968, 0.001);
  EXPECT_EQ(mx, 55.0f);
}

TEST(DisparityPng, KittiGroundTruthAtScale256) {
  const std::string p = test::shared_stereo_file("kitti2015/training/disp_occ_0/000000_10.png");
  if (p.empty()) GTEST_SKIP() << "shared stereo data not on this machine";
  const DisparityFiles files = cv_disparity_files();
  DisparityCoding c;
  c.scale = 256;
  ImageF d;
  ASSERT_TRUE(files.load(p, c, &d).is_ok());
  ASSERT_EQ(d.width(), 1242);
  long long valid = 0;
  float mx = 0;
  for (int y = 0; y < d.height(); ++y)
    for (int x = 0; x < d.width(); ++x)
      if (d.at(x, y) >= 0) {
        ++valid;
        mx = std::max(mx, d.at(x, y));
      }
  EXPECT_NEAR(static_cast<double>(valid) / (1242.0 * 375.0), 0.191, 0.002);  // README: 19.1 %
  EXPECT_NEAR(mx, 64.1, 0.05);
}

// PFM rows are bottom-to-top: the real GT must line up with its mask, whose
// 0 marks the pixels without GT (inf in the PFM).
TEST(DisparityPng, Middlebury2014PfmLinesUpWithItsMask) {
  const std::string pfm = test::shared_stereo_file("middlebury2014/Motorcycle/disp0GT.pfm");
  const std::string mask = test::shared_stereo_file("middlebury2014/Motorcycle/mask0nocc.png");
  if (pfm.empty() || mask.empty()) GTEST_SKIP() << "shared stereo data not on this machine";
  ImageF d;
  GreyImage m;
  ASSERT_TRUE(read_pfm(pfm, &d).is_ok());
  ASSERT_TRUE(read_grey(mask, &m).is_ok());
  ASSERT_EQ(m.samples.width(), d.width());
  ASSERT_EQ(m.samples.height(), d.height());
  long long mismatch = 0, no_gt = 0;
  for (int y = 0; y < d.height(); ++y)
    for (int x = 0; x < d.width(); ++x) {
      const bool none = m.samples.at(x, y) == 0;
      no_gt += none;
      mismatch += none != std::isinf(d.at(x, y));
    }
  EXPECT_GT(no_gt, 1000);
  EXPECT_EQ(mismatch, 0);
}

TEST(DisparityPng, ColourPngIsRejected) {
  const DisparityFiles files = cv_disparity_files();
  ImageF d;
  const std::string p = test::test_data_file("middlebury2003/cones/im2.png");
  const Status s = files.load(p, {}, &d);
  EXPECT_EQ(s.code(), StatusCode::kBadFormat);
  EXPECT_NE(s.message().find(p), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("colour"), std::string::npos) << s.message();
}

TEST(DisparityPng, CoreFormatsStayAvailable) {
  const DisparityFiles files = cv_disparity_files();
  ASSERT_NE(files.find("a.pfm"), nullptr);
  ASSERT_NE(files.find("a.pgm"), nullptr);
  ASSERT_NE(files.find("a.PNG"), nullptr);
  EXPECT_STREQ(files.find("a.png")->name(), "PNG");
}

}  // namespace
}  // namespace depthcue::io
