#include "loopback_namespace.h"

#include <fcntl.h>
#include <sched.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <vector>

extern char** environ;

namespace depthcue::soak {
namespace {

bool write_proc(const char* path, const std::string& text) {
  const int fd = ::open(path, O_WRONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  ::close(fd);
  return ok;
}

bool run_ip(std::vector<std::string> args, std::string* why) {
  std::string cmd = "ip";
  for (const auto& a : args) cmd += " " + a;
  std::vector<char*> argv;
  std::string prog = "ip";
  argv.push_back(prog.data());
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  for (const char* path : {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"}) {
    if (::access(path, X_OK) != 0) continue;
    pid_t pid = 0;
    if (posix_spawn(&pid, path, nullptr, nullptr, argv.data(), environ) != 0) break;
    int st = 0;
    if (::waitpid(pid, &st, 0) == pid && WIFEXITED(st) && WEXITSTATUS(st) == 0) return true;
    *why = "'" + cmd + "' failed";
    return false;
  }
  *why = "cannot run '" + cmd + "' (iproute2 installed?)";
  return false;
}

}  // namespace

bool enter_loopback_namespace(int extra_addresses, std::string* why) {
  if (::geteuid() == 0) {
    if (::unshare(CLONE_NEWNET) != 0) {
      *why = std::string("unshare(CLONE_NEWNET) failed: ") + std::strerror(errno);
      return false;
    }
  } else {
    const uid_t uid = ::geteuid();
    const gid_t gid = ::getegid();
    if (::unshare(CLONE_NEWUSER | CLONE_NEWNET) != 0) {
      *why = std::string("not root, and unshare(CLONE_NEWUSER | CLONE_NEWNET) failed: ") + std::strerror(errno);
      return false;
    }
    if (!write_proc("/proc/self/setgroups", "deny") ||
        !write_proc("/proc/self/uid_map", "0 " + std::to_string(uid) + " 1") ||
        !write_proc("/proc/self/gid_map", "0 " + std::to_string(gid) + " 1")) {
      *why = "cannot map the user in the new user namespace";
      return false;
    }
  }
  if (!run_ip({"link", "set", "lo", "up"}, why)) return false;
  for (int i = 0; i < extra_addresses; ++i)
    // /32: a secondary address of 127.0.0.0/8 would answer from 127.0.0.1 (the
    // subnet's primary), and every client would be the same peer to the device.
    if (!run_ip({"addr", "add", "127.0.0." + std::to_string(2 + i) + "/32", "dev", "lo"}, why)) return false;
  return true;
}

}  // namespace depthcue::soak
