// The run-time backend interface: names, errors, and the reference backend
// through it.
#include <gtest/gtest.h>

#include <algorithm>

#include "depthcue/pixel_formulas.h"
#include "depthcue/stereo/sgm_reference.h"
#include "depthcue/stereo/stereo_matcher.h"
#include "stereo_test_util.h"

namespace depthcue::stereo {
namespace {

TEST(StereoMatcher, ReferenceIsAlwaysThere) {
  const auto names = stereo_backends();
  EXPECT_NE(std::find(names.begin(), names.end(), "reference"), names.end());
  Status s;
  auto m = make_stereo_matcher("reference", SgmParams{}, &s);
  ASSERT_TRUE(m) << s.to_string();
  EXPECT_STREQ(m->name(), "reference");
  EXPECT_EQ(m->params().num_disparities, 128);
}

TEST(StereoMatcher, UnknownNameListsTheKnownOnes) {
  Status s;
  auto m = make_stereo_matcher("magic", SgmParams{}, &s);
  EXPECT_FALSE(m);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("magic"), std::string::npos);
  EXPECT_NE(s.message().find("reference"), std::string::npos);
}

TEST(StereoMatcher, BadParametersNameTheField) {
  Status s;
  SgmParams p;
  p.paths = 6;
  EXPECT_FALSE(make_stereo_matcher("reference", p, &s));
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("paths"), std::string::npos);
}

TEST(StereoMatcher, CudaIsUnavailableOrWorks) {
  // Without CUDA in the build, or without a GPU, "cuda" is kUnavailable with a
  // reason; never a crash.
  Status s;
  auto m = make_stereo_matcher("cuda", SgmParams{}, &s);
  if (!m) {
    EXPECT_EQ(s.code(), StatusCode::kUnavailable) << s.to_string();
    EXPECT_FALSE(s.message().empty());
  }
}

TEST(StereoMatcher, ReferenceThroughTheInterfaceEqualsTheStages) {
  auto pair = test::make_pair(80, 50, 3, 8, 21);
  SgmParams p;
  p.num_disparities = 16;
  Status s;
  auto m = make_stereo_matcher("reference", p, &s);
  ASSERT_TRUE(m);
  ImageF d, c;
  MatchTimings t;
  ASSERT_TRUE(m->compute(StereoImage::from(pair.left.view()), StereoImage::from(pair.right.view()), &d, &c, &t).is_ok());
  EXPECT_GT(t.total_ms, 0.0);
  ImageF d2, c2;
  ASSERT_TRUE(ref::compute(StereoImage::from(pair.left.view()), StereoImage::from(pair.right.view()), p, &d2, &c2).is_ok());
  for (int y = 0; y < 50; ++y)
    for (int x = 0; x < 80; ++x) {
      ASSERT_EQ(d.at(x, y), d2.at(x, y));
      ASSERT_EQ(c.at(x, y), c2.at(x, y));
    }
}

TEST(StereoMatcher, WrongOutputSizeIsAnErrorAndWritesNothing) {
  auto pair = test::make_pair(40, 30, 2, 4, 22);
  Status s;
  auto m = make_stereo_matcher("reference", SgmParams{}, &s);
  ASSERT_TRUE(m);
  ImageF out(39, 30);
  out.fill(7.0f);
  s = m->compute(StereoImage::from(pair.left.view()), StereoImage::from(pair.right.view()), out.view(), {});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("disparity map"), std::string::npos) << s.message();
  EXPECT_EQ(out.at(0, 0), 7.0f);
  // Two channels of RGB-ish data are not a stereo image.
  ImageU8 two(40, 30, 2);
  EXPECT_TRUE(StereoImage::from(two.view()).empty());
}

}  // namespace
}  // namespace depthcue::stereo
