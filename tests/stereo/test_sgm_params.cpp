// SgmParams::validate names every bad field.
#include <gtest/gtest.h>

#include "depthcue/stereo/sgm_params.h"

namespace depthcue::stereo {
namespace {

void expect_bad(const SgmParams& p, const char* field) {
  const Status s = validate(p);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << field;
  EXPECT_EQ(s.message().rfind(field, 0), 0u) << "message should start with the field: " << s.message();
}

TEST(SgmParams, DefaultsAreValid) {
  EXPECT_TRUE(validate(SgmParams{}).is_ok());
  EXPECT_TRUE(validation_errors(SgmParams{}).empty());
  EXPECT_NE(describe(SgmParams{}).find("8 paths"), std::string::npos);
}

TEST(SgmParams, EachFieldIsChecked) {
  SgmParams p;
  p.min_disparity = -2000;
  expect_bad(p, "min_disparity");
  p = {};
  p.num_disparities = 15;
  expect_bad(p, "num_disparities");
  p.num_disparities = 513;
  expect_bad(p, "num_disparities");
  p = {};
  p.census = static_cast<CensusType>(7);
  expect_bad(p, "census");
  p = {};
  p.paths = 5;
  expect_bad(p, "paths");
  p = {};
  p.p1 = -1;
  expect_bad(p, "p1");
  p = {};
  p.p2 = p.p1 - 1;
  expect_bad(p, "p2");
  p = {};
  p.p2 = 4001;
  expect_bad(p, "p2");
  p = {};
  p.adaptive_p2_scale = 0;
  expect_bad(p, "adaptive_p2_scale");
  p = {};
  p.uniqueness_ratio = 100;
  expect_bad(p, "uniqueness_ratio");
  p = {};
  p.lr_max_diff = -1;
  expect_bad(p, "lr_max_diff");
  p = {};
  p.speckle_window = -1;
  expect_bad(p, "speckle_window");
  p = {};
  p.speckle_range = 65;
  expect_bad(p, "speckle_range");
  p = {};
  p.opencv.block_size = 4;
  expect_bad(p, "opencv.block_size");
  p = {};
  p.opencv.block_size = 13;
  expect_bad(p, "opencv.block_size");
  p = {};
  p.opencv.p1 = 100;
  p.opencv.p2 = 50;
  expect_bad(p, "opencv.p2");
  p = {};
  p.opencv.speckle_range = 100;
  expect_bad(p, "opencv.speckle_range");
  p = {};
  p.opencv.pre_filter_cap = 0;
  expect_bad(p, "opencv.pre_filter_cap");
}

TEST(SgmParams, AllProblemsAreListed) {
  SgmParams p;
  p.paths = 3;
  p.uniqueness_ratio = -1;
  EXPECT_EQ(validation_errors(p).size(), 2u);
}

TEST(SgmParams, CensusLengths) {
  EXPECT_EQ(census_max_cost(CensusType::k9x7), 62);
  EXPECT_EQ(census_max_cost(CensusType::kCenterSymmetric9x7), 31);
}

}  // namespace
}  // namespace depthcue::stereo
