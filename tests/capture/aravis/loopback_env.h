// The loopback tests run in a network namespace of their own, made by the test
// binary before the first test (unshare(CLONE_NEWNET) as root, or a user
// namespace with one where unprivileged user namespaces are allowed): its own
// `lo` with 127.0.0.1, 127.0.0.2 and 127.0.0.3, so that two fake cameras each
// have their own GVCP port 3956 and nothing collides with other processes on
// the machine. Where no namespace can be made the tests skip, saying why.
#pragma once

#include <string>

namespace depthcue::capture::testing_util {

/// True once the namespace is set up (the global test environment did it).
bool loopback_namespace_ready();
/// Why not, when not.
const std::string& loopback_namespace_problem();

}  // namespace depthcue::capture::testing_util

/// In a test body or a fixture's SetUp().
#define DEPTHCUE_REQUIRE_LOOPBACK_NAMESPACE()                                                      \
  do {                                                                                             \
    if (!::depthcue::capture::testing_util::loopback_namespace_ready())                            \
      GTEST_SKIP() << "no private network namespace for the loopback cameras: "                    \
                   << ::depthcue::capture::testing_util::loopback_namespace_problem();             \
  } while (0)
