// depthcue-soak: a program run as a child process (output into files), and
// depthcued's ready file.
//
// Thread-safety: thread-bound, except pid() and kill_hard() (any thread).
#pragma once

#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <string>
#include <vector>

#include "depthcue/status.h"

namespace depthcue::soak {

class ChildProcess {
 public:
  ChildProcess() = default;
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  /// Starts args[0] (a path) with stdout and stderr appended to `log_file`. The
  /// child is SIGKILLed when the thread that started it ends (PR_SET_PDEATHSIG):
  /// nothing of a soak outlives it, however it ends.
  /// `extra_env`: NAME=VALUE entries added to (or replacing) this process's environment.
  Status start(const std::vector<std::string>& args, const std::string& log_file,
               const std::vector<std::string>& extra_env = {});
  bool running();
  /// Waits at most `limit` for the exit: its status (128 + signal when killed by
  /// one), or -1 if it still runs.
  int wait(std::chrono::milliseconds limit);
  void signal(int sig);
  /// SIGKILL and reap; the exit status (128 + 9), or the status it had already.
  int kill_hard();
  pid_t pid() const { return pid_.load(); }

 private:
  std::atomic<pid_t> pid_{-1};
  int status_ = -1;
};

/// What depthcued's --ready-file says.
struct ReadyFile {
  std::vector<std::string> control_uris;
  long pid = 0;
};
/// Waits at most `limit` for `path` to hold a complete ready file, polling every
/// `poll`; gives up early when `child` exits. kTimeout, kUnavailable (exited).
Status wait_ready(const std::string& path, ChildProcess& child, std::chrono::milliseconds limit,
                  std::chrono::microseconds poll, ReadyFile* out);

/// The whole file (empty if it cannot be read).
std::string read_file(const std::string& path);
Status write_file(const std::string& path, const std::string& bytes);
/// mkdir -p.
Status make_dirs(const std::string& path);

}  // namespace depthcue::soak
