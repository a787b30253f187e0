#include "growth.h"

#include <algorithm>

namespace depthcue::soak {

const char* to_string(Resource r) {
  switch (r) {
    case Resource::kRss: return "rss_kib";
    case Resource::kFds: return "fds";
    case Resource::kThreads: return "threads";
  }
  return "?";
}

double value_of(const ResourceSample& s, Resource r) {
  switch (r) {
    case Resource::kRss: return static_cast<double>(s.rss_kib);
    case Resource::kFds: return s.fds;
    case Resource::kThreads: return s.threads;
  }
  return 0;
}

Windows windows_for(double duration_s) {
  Windows w;
  w.warmup_s = std::min(60.0, duration_s / 3);
  const double l = std::min(60.0, (duration_s - w.warmup_s) / 2);
  w.reference_begin_s = w.warmup_s;
  w.reference_end_s = w.warmup_s + l;
  w.final_begin_s = duration_s - l;
  w.final_end_s = duration_s;
  return w;
}

double tolerance(Resource r, double reference_max) {
  switch (r) {
    case Resource::kRss: return std::max(4.0 * 1024, 0.05 * reference_max);
    case Resource::kFds: return 2;
    case Resource::kThreads: return 4;
  }
  return 0;
}

GrowthVerdict judge(const std::vector<ResourceSample>& samples, double duration_s, Resource r) {
  GrowthVerdict v;
  v.resource = r;
  const Windows w = windows_for(duration_s);
  double sum_t = 0, sum_v = 0, sum_tt = 0, sum_tv = 0;
  int n = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const ResourceSample& s = samples[i];
    const double x = value_of(s, r);
    if (i == 0) v.first_value = x;
    v.peak_value = std::max(v.peak_value, x);
    if (s.t_s >= w.reference_begin_s && s.t_s < w.reference_end_s) {
      v.reference_max = v.reference_samples++ == 0 ? x : std::max(v.reference_max, x);
    }
    if (s.t_s >= w.final_begin_s && s.t_s <= w.final_end_s) {
      v.final_max = v.final_samples++ == 0 ? x : std::max(v.final_max, x);
    }
    if (s.t_s >= w.warmup_s) {
      const double t_min = s.t_s / 60;
      sum_t += t_min;
      sum_v += x;
      sum_tt += t_min * t_min;
      sum_tv += t_min * x;
      ++n;
    }
  }
  const double den = n * sum_tt - sum_t * sum_t;
  v.slope_per_min = n >= 2 && den > 0 ? (n * sum_tv - sum_t * sum_v) / den : 0;
  v.tolerance = tolerance(r, v.reference_max);
  v.decided = v.reference_samples > 0 && v.final_samples > 0;
  v.grows = !v.decided || v.final_max > v.reference_max + v.tolerance;
  return v;
}

}  // namespace depthcue::soak
