#include "child_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

extern char** environ;

namespace depthcue::soak {

ChildProcess::~ChildProcess() { kill_hard(); }

Status ChildProcess::start(const std::vector<std::string>& args, const std::string& log_file,
                           const std::vector<std::string>& extra_env) {
  if (args.empty()) return {StatusCode::kInvalidArgument, "no program to start"};
  // Everything the child needs is made before fork(): between fork() and exec() it
  // calls only async-signal-safe functions (the soak has threads).
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::vector<char*> envp;
  for (char** e = environ; *e; ++e) {
    bool replaced = false;
    for (const auto& x : extra_env) {
      const std::size_t eq = x.find('=');
      replaced = replaced || (eq != std::string::npos && std::strncmp(*e, x.c_str(), eq + 1) == 0);
    }
    if (!replaced) envp.push_back(*e);
  }
  for (const auto& x : extra_env) envp.push_back(const_cast<char*>(x.c_str()));
  envp.push_back(nullptr);
  const int log = ::open(log_file.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  const int null = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  if (log < 0 || null < 0) {
    const int e = errno;
    if (log >= 0) ::close(log);
    if (null >= 0) ::close(null);
    return {StatusCode::kIoError, "cannot open " + log_file + ": " + std::strerror(e)};
  }
  int ready[2];
  if (::pipe2(ready, O_CLOEXEC) != 0) {
    ::close(log);
    ::close(null);
    return {StatusCode::kIoError, std::string("pipe: ") + std::strerror(errno)};
  }
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid == 0) {
    // The child dies with the soak (a timeout's SIGKILL, a crash), and starts with
    // no signal blocked and SIGPIPE at its default (the soak ignores it).
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    ::signal(SIGPIPE, SIG_DFL);
    ::dup2(null, 0);
    ::dup2(log, 1);
    ::dup2(log, 2);
    ::execve(argv[0], argv.data(), envp.data());
    const int e = errno;
    (void)!::write(ready[1], &e, sizeof e);  // exec failed: tell the parent why
    ::_exit(127);
  }
  const int fork_errno = errno;
  ::close(ready[1]);
  ::close(log);
  ::close(null);
  if (pid < 0) {
    ::close(ready[0]);
    return {StatusCode::kUnavailable, "cannot start " + args[0] + ": " + std::strerror(fork_errno)};
  }
  // The pipe closes at a successful exec (O_CLOEXEC) and carries errno otherwise.
  int exec_errno = 0;
  ssize_t n;
  while ((n = ::read(ready[0], &exec_errno, sizeof exec_errno)) < 0 && errno == EINTR) {
  }
  ::close(ready[0]);
  if (n == sizeof exec_errno) {
    int st = 0;
    ::waitpid(pid, &st, 0);
    return {StatusCode::kUnavailable, "cannot start " + args[0] + ": " + std::strerror(exec_errno)};
  }
  pid_ = pid;
  status_ = -1;
  return Status::ok();
}

int ChildProcess::wait(std::chrono::milliseconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  for (;;) {
    const pid_t pid = pid_.load();
    if (pid <= 0) return status_;
    int st = 0;
    const pid_t r = ::waitpid(pid, &st, WNOHANG);
    if (r == pid) {
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      pid_ = -1;
      return status_;
    }
    if (r < 0 && errno != EINTR) {
      pid_ = -1;
      return status_;
    }
    if (std::chrono::steady_clock::now() >= end) return -1;
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
}

bool ChildProcess::running() { return wait(std::chrono::milliseconds(0)) < 0 && pid_.load() > 0; }

void ChildProcess::signal(int sig) {
  if (const pid_t pid = pid_.load(); pid > 0) ::kill(pid, sig);
}

int ChildProcess::kill_hard() {
  const pid_t pid = pid_.load();
  if (pid <= 0) return status_;
  ::kill(pid, SIGKILL);
  int st = 0;
  while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {
  }
  status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  pid_ = -1;
  return status_;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Status write_file(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
  out.close();
  if (!out) return {StatusCode::kIoError, "cannot write " + path};
  return Status::ok();
}

Status make_dirs(const std::string& path) {
  std::string cur;
  for (std::size_t i = 0; i <= path.size(); ++i) {
    if ((i == path.size() || path[i] == '/') && !cur.empty() && ::mkdir(cur.c_str(), 0755) != 0 && errno != EEXIST)
      return {StatusCode::kIoError, "cannot create " + cur + ": " + std::strerror(errno)};
    if (i < path.size()) cur += path[i];
  }
  return Status::ok();
}

Status wait_ready(const std::string& path, ChildProcess& child, std::chrono::milliseconds limit,
                  std::chrono::microseconds poll, ReadyFile* out) {
  const auto end = std::chrono::steady_clock::now() + limit;
  for (;;) {
    // depthcued writes the file atomically (a temporary, then a rename): once it is
    // there it is whole.
    if (::access(path.c_str(), F_OK) == 0) {
      const auto j = nlohmann::json::parse(read_file(path), nullptr, false);
      if (!j.is_discarded() && j.contains("control_uris") && j["control_uris"].is_array()) {
        out->control_uris.clear();
        for (const auto& u : j["control_uris"])
          if (u.is_string()) out->control_uris.push_back(u.get<std::string>());
        out->pid = j.value("pid", 0L);
        if (!out->control_uris.empty()) return Status::ok();
      }
    }
    if (!child.running()) return {StatusCode::kUnavailable, "depthcued exited before it was ready"};
    if (std::chrono::steady_clock::now() >= end)
      return {StatusCode::kTimeout, "depthcued wrote no ready file " + path + " in " +
                                        std::to_string(limit.count()) + " ms"};
    std::this_thread::sleep_for(poll);
  }
}

}  // namespace depthcue::soak
