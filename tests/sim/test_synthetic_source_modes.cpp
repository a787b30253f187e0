// The synthetic capture backend's unrectified option in every build: accepted
// where the build has the unrectified scene (OpenCV), refused by name where not.
#include <gtest/gtest.h>

#include <string>

#include "depthcue/capture/frame_source.h"

namespace depthcue::device {
namespace {

TEST(SyntheticSourceModes, UnrectifiedNeedsOpenCv) {
  capture::SourceOptions o;
  o.width = 160;
  o.height = 90;
  o.unrectified = true;
  Status s;
  auto src = capture::FrameSourceRegistry::instance().create("synthetic", o, &s);
#if DEPTHCUE_TEST_HAVE_UNRECTIFIED
  ASSERT_TRUE(src) << s.message();
  EXPECT_FALSE(src->info().rectified);
  EXPECT_FALSE(src->info().calibration_file.empty());
#else
  EXPECT_FALSE(src);
  EXPECT_EQ(s.code(), StatusCode::kUnavailable);
  EXPECT_NE(s.message().find("unrectified"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("OpenCV"), std::string::npos) << s.message();
#endif
  // The plain mode works in every build.
  o.unrectified = false;
  auto plain = capture::FrameSourceRegistry::instance().create("synthetic", o, &s);
  ASSERT_TRUE(plain) << s.message();
  EXPECT_TRUE(plain->info().rectified);
}

}  // namespace
}  // namespace depthcue::device
