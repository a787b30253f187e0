#include "vm_usb_util.h"

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

extern char** environ;

namespace depthcue::usb::vmtest {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

bool usb_vm_ready(std::string* why_not) {
  const char* vm = std::getenv("DCVM");
  if (!vm || std::string(vm) != "1") {
    *why_not = "not inside the VM harness (run: ctest -R vm.usb)";
    return false;
  }
  if (first_udc().empty()) {
    *why_not = "no UDC in /sys/class/udc (the VM needs the usb module group: dummy_hcd)";
    return false;
  }
  return true;
}

int gadget_script(const std::string& command, const std::string& extra, std::string* out) {
  const std::string script = std::string(DEPTHCUE_SOURCE_DIR) + "/device/usb/depthcue-usb-gadget.sh";
  const std::string cmd = "sh '" + script + "' " + command + " --gadget " + kGadgetName + " --function " +
                          kGadgetName + " --ffs-dir " + kFfsDir + " " + extra + " 2>&1";
  out->clear();
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return -1;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) *out += buf;
  const int st = ::pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

std::string gadget_dir() { return std::string("/sys/kernel/config/usb_gadget/") + kGadgetName; }

std::string first_udc() {
  DIR* d = ::opendir("/sys/class/udc");
  if (!d) return "";
  std::string best;
  while (dirent* e = ::readdir(d))
    if (e->d_name[0] != '.' && (best.empty() || best > e->d_name)) best = e->d_name;
  ::closedir(d);
  return best;
}

Status write_udc(const std::string& name) {
  const std::string path = gadget_dir() + "/UDC";
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) return {StatusCode::kIoError, "open " + path + ": " + std::strerror(errno)};
  const std::string text = name + "\n";
  const ssize_t n = ::write(fd, text.data(), text.size());
  const int e = errno;
  ::close(fd);
  if (n != static_cast<ssize_t>(text.size()))
    return {StatusCode::kIoError, "write '" + name + "' to " + path + ": " + std::strerror(e)};
  return Status::ok();
}

std::string read_udc() {
  std::ifstream f(gadget_dir() + "/UDC");
  std::string s;
  std::getline(f, s);
  return s;
}

UsbAddress serial_address() {
  UsbAddress a;
  a.kind = UsbAddress::Kind::kSerial;
  a.serial = kSerial;
  return a;
}

Status wait_for_device(const UsbAddress& a, milliseconds timeout, UsbDeviceInfo* out) {
  const auto until = Clock::now() + timeout;
  std::string last;
  do {
    std::vector<UsbDeviceInfo> all;
    Status s = list_usb_devices(&all);
    if (!s.is_ok()) return s;
    for (const auto& d : all)
      if (d.matches(a)) {
        if (out) *out = d;
        return Status::ok();
      }
    last = std::to_string(all.size()) + " depthcue devices";
    std::this_thread::sleep_for(milliseconds(50));
  } while (Clock::now() < until);
  return {StatusCode::kTimeout, a.uri() + " did not appear within " + std::to_string(timeout.count()) + " ms (" + last + ")"};
}

Status wait_gone(const UsbAddress& a, milliseconds timeout) {
  const auto until = Clock::now() + timeout;
  do {
    std::vector<UsbDeviceInfo> all;
    Status s = list_usb_devices(&all);
    if (!s.is_ok()) return s;
    bool there = false;
    for (const auto& d : all) there = there || d.matches(a);
    if (!there) return Status::ok();
    std::this_thread::sleep_for(milliseconds(50));
  } while (Clock::now() < until);
  return {StatusCode::kTimeout, a.uri() + " was still attached after " + std::to_string(timeout.count()) + " ms"};
}

ProcessResult run_process(const std::vector<std::string>& argv, milliseconds timeout) {
  ProcessResult r;
  int pipefd[2];
  if (::pipe2(pipefd, O_CLOEXEC) != 0) return r;
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, pipefd[1], 1);
  posix_spawn_file_actions_adddup2(&fa, pipefd[1], 2);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = ::posix_spawn(&pid, argv[0].c_str(), &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  ::close(pipefd[1]);
  if (rc != 0) {
    ::close(pipefd[0]);
    r.output = "posix_spawn " + argv[0] + ": " + std::strerror(rc);
    return r;
  }
  ::fcntl(pipefd[0], F_SETFL, O_NONBLOCK);
  const auto until = Clock::now() + timeout;
  int status = 0;
  bool exited = false;
  for (;;) {
    char buf[4096];
    ssize_t n;
    while ((n = ::read(pipefd[0], buf, sizeof buf)) > 0) r.output.append(buf, static_cast<std::size_t>(n));
    if (!exited && ::waitpid(pid, &status, WNOHANG) == pid) exited = true;
    if (exited && n == 0) break;
    if (!exited && Clock::now() > until) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      r.output += "\n[killed after " + std::to_string(timeout.count()) + " ms]";
      ::close(pipefd[0]);
      return r;
    }
    if (exited && n < 0) break;
    std::this_thread::sleep_for(milliseconds(5));
  }
  ::close(pipefd[0]);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

std::string sibling(const std::string& name) {
  char self[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return name;
  std::string p(self, static_cast<std::size_t>(n));
  return p.substr(0, p.rfind('/') + 1) + name;
}

}  // namespace depthcue::usb::vmtest
