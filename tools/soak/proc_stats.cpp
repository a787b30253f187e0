#include "proc_stats.h"

#include <dirent.h>

#include <cstdio>
#include <cstring>
#include <string>

namespace depthcue::soak {

bool sample_process(pid_t pid, double t_s, ResourceSample* out) {
  const std::string base = "/proc/" + std::to_string(pid);
  FILE* f = std::fopen((base + "/status").c_str(), "r");
  if (!f) return false;
  ResourceSample s;
  s.t_s = t_s;
  bool rss = false, threads = false;
  char line[256];
  while (std::fgets(line, sizeof line, f)) {
    unsigned long long v = 0;
    if (std::sscanf(line, "VmRSS: %llu kB", &v) == 1) {
      s.rss_kib = v;
      rss = true;
    } else if (std::sscanf(line, "Threads: %llu", &v) == 1) {
      s.threads = static_cast<int>(v);
      threads = true;
    }
  }
  std::fclose(f);
  DIR* d = ::opendir((base + "/fd").c_str());
  if (!d) return false;
  int n = 0;
  while (const dirent* e = ::readdir(d))
    if (std::strcmp(e->d_name, ".") != 0 && std::strcmp(e->d_name, "..") != 0) ++n;
  ::closedir(d);
  s.fds = n;
  if (!rss || !threads) return false;  // a zombie has neither
  *out = s;
  return true;
}

}  // namespace depthcue::soak
