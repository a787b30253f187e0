// Test support: run a program as a child process, with its output in files.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "service_fixture.h"

extern char** environ;

namespace depthcue::testing {

class ChildProcess {
 public:
  ~ChildProcess() { kill_now(); }
  /// Starts argv[0] with stdout/stderr into the given files.
  /// `extra_env`: NAME=VALUE entries added to this process's environment; one
  /// whose NAME is set already takes that variable's place (getenv() finds the first).
  bool start(const std::vector<std::string>& args, const std::string& out_file, const std::string& err_file,
             const std::vector<std::string>& extra_env = {}) {
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    std::vector<char*> envp;
    for (char** e = environ; *e; ++e) {
      const std::string entry(*e);
      bool replaced = false;
      for (const auto& x : extra_env) {
        const std::size_t eq = x.find('=');
        replaced = replaced || (eq != std::string::npos && entry.compare(0, eq + 1, x, 0, eq + 1) == 0);
      }
      if (!replaced) envp.push_back(*e);
    }
    for (const auto& e : extra_env) envp.push_back(const_cast<char*>(e.c_str()));
    envp.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int rc = posix_spawn(&pid_, args[0].c_str(), &fa, nullptr, argv.data(), envp.data());
    posix_spawn_file_actions_destroy(&fa);
    return rc == 0;
  }
  /// Waits at most `limit` for the exit; the exit status, or -1 if still running.
  int wait(std::chrono::milliseconds limit) {
    const auto end = std::chrono::steady_clock::now() + limit;
    while (pid_ > 0) {
      int st = 0;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        pid_ = -1;
        status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        break;
      }
      if (std::chrono::steady_clock::now() > end) return -1;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return status_;
  }
  void signal(int sig) {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  void kill_now() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      int st = 0;
      ::waitpid(pid_, &st, 0);
      pid_ = -1;
    }
  }
  bool running() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int status_ = -1;
};

/// Runs a command to its end (bounded) and returns exit status, stdout, stderr.
struct RunResult {
  int status = -1;
  std::string out, err;
};
inline RunResult run(const std::vector<std::string>& args, const TempDir& dir,
                     std::chrono::milliseconds limit = std::chrono::milliseconds(30000)) {
  static int n = 0;
  const std::string o = dir.file("run" + std::to_string(++n) + ".out");
  const std::string e = dir.file("run" + std::to_string(n) + ".err");
  ChildProcess p;
  RunResult r;
  if (!p.start(args, o, e)) return r;
  r.status = p.wait(limit);
  r.out = read_text(o);
  r.err = read_text(e);
  return r;
}

/// Starts depthcued (test-pattern, loopback, free port) and waits for its ready file.
class Daemon {
 public:
  /// `source`: the source's options (the 160x120 test pattern at 20 fps by default).
  bool start(const std::string& exe, const TempDir& dir, const std::vector<std::string>& extra = {},
             const std::vector<std::string>& source = {"--source", "test-pattern", "--size", "160x120", "--fps",
                                                       "20"}) {
    static int serial = 0;  // every start in this process gets its own files
    ++serial;
    ready_ = dir.file("ready-" + std::to_string(serial) + ".json");
    log_ = dir.file("depthcued-" + std::to_string(serial) + ".log");
    ::unlink(ready_.c_str());
    std::vector<std::string> args = {exe};
    args.insert(args.end(), source.begin(), source.end());
    args.insert(args.end(), {"--listen", "tcp://127.0.0.1:0", "--discovery-port", "0", "--ready-file", ready_,
                             "--backend", "cpu"});
    args.insert(args.end(), extra.begin(), extra.end());
    if (!p_.start(args, dir.file("depthcued.out"), log_)) return false;
    if (!eventually([&] { return exists(ready_) || !alive(); }, std::chrono::milliseconds(20000))) return false;
    if (!exists(ready_)) return false;
    const std::string json = read_text(ready_);
    const auto a = json.find("\"control_uri\": \"") + 16;
    uri_ = json.substr(a, json.find('"', a) - a);
    const auto d = json.find("\"discovery_port\": ") + 18;
    discovery_port_ = std::stoi(json.substr(d));
    return true;
  }
  bool alive() { return p_.wait(std::chrono::milliseconds(0)) < 0; }
  /// SIGTERM; the exit status (bounded wait).
  int stop() {
    p_.signal(SIGTERM);
    return p_.wait(std::chrono::milliseconds(15000));
  }
  const std::string& uri() const { return uri_; }
  int discovery_port() const { return discovery_port_; }
  std::string log() const { return read_text(log_); }
  const std::string& ready_file() const { return ready_; }

 private:
  ChildProcess p_;
  std::string ready_, log_, uri_;
  int discovery_port_ = 0;
};

}  // namespace depthcue::testing
