#include "loopback_env.h"

#include <gtest/gtest.h>

#include <string>

#include "loopback_namespace.h"

namespace depthcue::capture::testing_util {
namespace {

bool g_ready = false;
std::string g_problem = "the test environment did not run";

// Before the first test, while the process is still single-threaded: the
// namespace depthcue-soak makes for itself (tools/soak/loopback_namespace.h), with
// 127.0.0.2 and 127.0.0.3 beside 127.0.0.1.
class LoopbackNamespace : public ::testing::Environment {
 public:
  void SetUp() override {
    std::string why;
    g_ready = soak::enter_loopback_namespace(2, &why);
    g_problem = g_ready ? "" : why;
  }
};

const ::testing::Environment* const g_env = ::testing::AddGlobalTestEnvironment(new LoopbackNamespace);

}  // namespace

bool loopback_namespace_ready() { return g_ready; }
const std::string& loopback_namespace_problem() { return g_problem; }

}  // namespace depthcue::capture::testing_util
