#include "loopback_env.h"

#include <fcntl.h>
#include <sched.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <vector>

extern char** environ;

namespace depthcue::capture::testing_util {
namespace {

bool g_ready = false;
std::string g_problem = "the test environment did not run";

bool write_file(const char* path, const std::string& text) {
  const int fd = ::open(path, O_WRONLY);
  if (fd < 0) return false;
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  ::close(fd);
  return ok;
}

// Runs `ip ARGS...` (it inherits this thread's namespace) and waits for it.
bool run_ip(const std::vector<std::string>& args, std::string* why) {
  std::vector<char*> argv;
  std::string prog = "ip";
  argv.push_back(prog.data());
  std::vector<std::string> copy = args;
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  int rc = -1;
  for (const char* path : {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"}) {
    if (::access(path, X_OK) != 0) continue;
    rc = posix_spawn(&pid, path, nullptr, nullptr, argv.data(), environ);
    break;
  }
  std::string cmd = "ip";
  for (const auto& a : args) cmd += " " + a;
  if (rc != 0) {
    *why = "cannot run '" + cmd + "' (iproute2 installed?)";
    return false;
  }
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    *why = "'" + cmd + "' failed";
    return false;
  }
  return true;
}

bool enter_namespace(std::string* why) {
  if (::geteuid() == 0) {
    if (::unshare(CLONE_NEWNET) != 0) {
      *why = std::string("unshare(CLONE_NEWNET) failed: ") + std::strerror(errno);
      return false;
    }
  } else {
    // Unprivileged: a user namespace owning a network namespace (the process is
    // still single-threaded here, before any test).
    const uid_t uid = ::geteuid();
    const gid_t gid = ::getegid();
    if (::unshare(CLONE_NEWUSER | CLONE_NEWNET) != 0) {
      *why = std::string("not root, and unshare(CLONE_NEWUSER | CLONE_NEWNET) failed: ") + std::strerror(errno);
      return false;
    }
    if (!write_file("/proc/self/setgroups", "deny") ||
        !write_file("/proc/self/uid_map", "0 " + std::to_string(uid) + " 1") ||
        !write_file("/proc/self/gid_map", "0 " + std::to_string(gid) + " 1")) {
      *why = "cannot map the user in the new user namespace";
      return false;
    }
  }
  return run_ip({"link", "set", "lo", "up"}, why) && run_ip({"addr", "add", "127.0.0.2/8", "dev", "lo"}, why) &&
         run_ip({"addr", "add", "127.0.0.3/8", "dev", "lo"}, why);
}

class LoopbackNamespace : public ::testing::Environment {
 public:
  void SetUp() override {
    std::string why;
    g_ready = enter_namespace(&why);
    g_problem = g_ready ? "" : why;
  }
};

const ::testing::Environment* const g_env = ::testing::AddGlobalTestEnvironment(new LoopbackNamespace);

}  // namespace

bool loopback_namespace_ready() { return g_ready; }
const std::string& loopback_namespace_problem() { return g_problem; }

}  // namespace depthcue::capture::testing_util
