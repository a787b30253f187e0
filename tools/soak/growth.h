// depthcue-soak: the samples of a process's resources (one a second) and the rule
// that decides whether one grows.
//
// The rule. A run of D seconds has a warm-up of W = min(60 s, D / 3) (caches,
// allocator arenas, the first of every kind of client and configuration). Two
// windows of L = min(60 s, (D - W) / 2) seconds each are compared: the reference
// window [W, W + L) and the final window [D - L, D]. A resource grows when the
// final window's maximum exceeds the reference window's maximum by more than its
// tolerance:
//   RSS      max(4 MiB, 5 % of the reference maximum)  (the allocator's arenas and
//                                                        the frame pools round up)
//   fds      2                                        (one more client connected
//   threads  4                                         at the sampled moment: its
//                                                        socket, reader and writer)
// Maxima, not means: a leak raises the floor and the peaks alike, while the
// number of clients connected at one moment comes and goes. Beside the windows,
// two quiet points (no churning client connected, camera streaming: the same
// fixed set of connections) are compared exactly: fds and threads must be the
// same at the end as after the warm-up. The least-squares slope after the
// warm-up is reported too (as information: the windows decide).
//
// Thread-safety: value types and pure functions.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace depthcue::soak {

/// One sample of the process under test.
struct ResourceSample {
  double t_s = 0;              ///< seconds since the run began
  std::uint64_t rss_kib = 0;   ///< VmRSS
  int fds = 0;                 ///< entries of /proc/PID/fd
  int threads = 0;             ///< Threads of /proc/PID/status
};

enum class Resource { kRss, kFds, kThreads };
const char* to_string(Resource r);  ///< "rss_kib", "fds", "threads"
double value_of(const ResourceSample& s, Resource r);

struct Windows {
  double warmup_s = 0;
  double reference_begin_s = 0, reference_end_s = 0;
  double final_begin_s = 0, final_end_s = 0;
};
/// The windows of a run of `duration_s` (above).
Windows windows_for(double duration_s);

/// The tolerance of a resource given its reference maximum (above).
double tolerance(Resource r, double reference_max);

struct GrowthVerdict {
  Resource resource = Resource::kRss;
  int reference_samples = 0, final_samples = 0;
  double reference_max = 0, final_max = 0;
  double tolerance = 0;
  double first_value = 0, peak_value = 0;      ///< the first sample, and the run's peak
  double slope_per_min = 0;                    ///< least squares over every sample after the warm-up
  bool grows = false;
  bool decided = false;                        ///< false: a window had no sample (the verdict is "grows")
};
/// Applies the rule to `samples` of a run of `duration_s`.
GrowthVerdict judge(const std::vector<ResourceSample>& samples, double duration_s, Resource r);

}  // namespace depthcue::soak
