#include <gtest/gtest.h>

#include "service_fixture.h"

extern "C" int depthcue_c_api_test(const char* uri, char* why, size_t why_len);

namespace depthcue::testing {
namespace {

TEST(HostCApi, EveryFunctionFromC) {
  auto t = TestService::start();
  ASSERT_TRUE(t);
  char why[512] = "";
  EXPECT_EQ(0, depthcue_c_api_test(t->uri.c_str(), why, sizeof why)) << why;
}

}  // namespace
}  // namespace depthcue::testing
