// depthcue-bench: GPU benchmarks of the depthcue pipeline (and any suite another
// source file in tools/bench/ registers). See bench.h and tools/bench/CMakeLists.txt.
//
//   depthcue-bench [--suite NAME|all] [--json FILE] [--reps N] [--warmup N]
//                  [--levels N] [--sizes WxH[,WxH...]] [--sms N] [--quick] [--list]
//
// --sms N runs every suite (and the copy anchor) inside a CUDA green context of
// about N SMs (SmPartition, depthcue/cuda/stereo/sm_partition.h), created before
// the first stream: the driver rounds N up to the device's granularity (8 on an
// H100), and the report gives the actual count. A bad N, or a machine whose driver
// refuses green contexts, is a usage error (exit 2) naming --sms and the reason.
#include <cuda_runtime_api.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <exception>
#include <map>
#include <string>

#include "bench.h"
#include "depthcue/cuda/stereo/sm_partition.h"
#include "depthcue/version.h"

namespace depthcue::bench {
namespace {

struct Suite {
  std::string description;
  SuiteFn fn;
};
std::map<std::string, Suite>& registry() {
  static std::map<std::string, Suite> r;  // built during static initialisation
  return r;
}


std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  char b[64];
  std::strftime(b, sizeof b, "%Y-%m-%d %H:%M:%S UTC", std::gmtime(&t));
  return b;
}

int usage(const char* argv0, int rc) {
  std::fprintf(rc ? stderr : stdout,
               "usage: %s [--suite NAME|all] [--json FILE] [--reps N] [--warmup N] [--levels N]\n"
               "          [--sizes WxH[,WxH...]] [--sms N] [--quick] [--list] [--version]\n"
               "  --sms N   run inside a green context of about N SMs (rounded up by the driver)\n"
               "Suites:\n",
               argv0);
  for (const auto& [name, s] : registry()) std::fprintf(rc ? stderr : stdout, "  %-10s %s\n", name.c_str(), s.description.c_str());
  return rc;
}

bool parse_int(const char* s, int lo, int hi, int* out) {
  char* end = nullptr;
  const long v = std::strtol(s, &end, 10);
  if (end == s || *end != '\0' || v < lo || v > hi) return false;
  *out = static_cast<int>(v);
  return true;
}

bool parse_sizes(const std::string& s, std::vector<std::pair<int, int>>* out) {
  out->clear();
  std::size_t i = 0;
  while (i < s.size()) {
    std::size_t j = s.find(',', i);
    if (j == std::string::npos) j = s.size();
    const std::string item = s.substr(i, j - i);
    int w = 0, h = 0;
    char x = 0;
    if (std::sscanf(item.c_str(), "%d%c%d", &w, &x, &h) != 3 || x != 'x' || w < 1 || h < 1 || w > 16384 ||
        h > 16384)
      return false;
    out->push_back({w, h});
    i = j + 1;
  }
  return !out->empty();
}

}  // namespace

bool register_suite(const char* name, const char* description, SuiteFn fn) {
  registry()[name] = {description, fn};
  return true;
}


double measure_copy_gbps(cudaStream_t stream, std::size_t bytes, int reps) {
  void* a = nullptr;
  void* b = nullptr;
  BENCH_CUDA(cudaMalloc(&a, bytes));
  BENCH_CUDA(cudaMalloc(&b, bytes));
  BENCH_CUDA(cudaMemsetAsync(a, 0x3C, bytes, stream));
  const Timing t = time_gpu(stream, 3, reps, [&](int) { BENCH_CUDA(cudaMemcpyAsync(b, a, bytes, cudaMemcpyDeviceToDevice, stream)); });
  BENCH_CUDA(cudaFree(a));
  BENCH_CUDA(cudaFree(b));
  return 2.0 * static_cast<double>(bytes) / (t.median_ms * 1e-3) / 1e9;
}

void Report::print(const DeviceInfo& dev) const {
  std::string suite, group;
  for (const Row& r : rows_) {
    if (r.suite != suite || r.group != group) {
      suite = r.suite;
      group = r.group;
      const std::string where =
          dev.partition ? dev.name + ", " + std::to_string(dev.multiprocessors) + " of " +
                              std::to_string(dev.device_multiprocessors) + " SMs"
                        : dev.name;
      std::printf("\n[%s] %s on %s (copy %.0f GB/s)\n", suite.c_str(), group.c_str(), where.c_str(), dev.copy_gbps);
      std::printf("%-44s %9s %17s %9s %8s %7s %9s %8s\n", "module", "ms", "p10..p90", "MB", "GB/s", "%copy",
                  "paper ms", "paper/us");
    }
    char mb[16] = "-", gbps[16] = "-", frac[16] = "-", paper[16] = "-", ratio[16] = "-";
    if (r.bytes > 0) {
      const double g = r.bytes / (r.t.median_ms * 1e-3) / 1e9;
      std::snprintf(mb, sizeof mb, "%.1f", r.bytes / 1e6);
      std::snprintf(gbps, sizeof gbps, "%.0f", g);
      std::snprintf(frac, sizeof frac, "%.0f%%", 100.0 * g / dev.copy_gbps);
    }
    if (r.paper_ms >= 0) {
      std::snprintf(paper, sizeof paper, "%.1f", r.paper_ms);
      std::snprintf(ratio, sizeof ratio, "%.0fx", r.paper_ms / r.t.median_ms);
    }
    char spread[40];
    std::snprintf(spread, sizeof spread, "%.4f..%.4f", r.t.p10_ms, r.t.p90_ms);
    std::printf("%-44s %9.4f %17s %9s %8s %7s %9s %8s%s%s\n", r.name.c_str(), r.t.median_ms, spread, mb, gbps,
                frac, paper, ratio, r.note.empty() ? "" : "  ", r.note.c_str());
  }
}

bool Report::write_json(const std::string& path, const DeviceInfo& dev, const std::string& date) const {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) {
    std::fprintf(stderr, "error: cannot write %s\n", path.c_str());
    return false;
  }
  std::fprintf(f, "{\n  \"date\": \"%s\",\n  \"device\": {\"name\": \"%s\", \"sm\": \"%d.%d\", \"multiprocessors\": %d, "
               "\"device_multiprocessors\": %d, \"partition\": %s, "
               "\"memory_gib\": %.1f, \"l2_mib\": %d, \"copy_gbps\": %.1f},\n  \"rows\": [\n",
               json_escape(date).c_str(), json_escape(dev.name).c_str(), dev.sm_major, dev.sm_minor,
               dev.multiprocessors, dev.device_multiprocessors, dev.partition ? "true" : "false", dev.memory_gib,
               dev.l2_mib, dev.copy_gbps);
  for (std::size_t i = 0; i < rows_.size(); ++i) {
    const Row& r = rows_[i];
    const double g = r.bytes > 0 ? r.bytes / (r.t.median_ms * 1e-3) / 1e9 : 0.0;
    std::fprintf(f,
                 "    {\"suite\": \"%s\", \"group\": \"%s\", \"name\": \"%s\", \"width\": %d, \"height\": %d, "
                 "\"median_ms\": %.6f, \"p10_ms\": %.6f, \"p90_ms\": %.6f, \"reps\": %d, \"bytes\": %.0f, "
                 "\"gbps\": %.1f, \"copy_fraction\": %.3f, \"paper_ms\": %s, \"note\": \"%s\"}%s\n",
                 json_escape(r.suite).c_str(), json_escape(r.group).c_str(), json_escape(r.name).c_str(), r.width,
                 r.height, r.t.median_ms, r.t.p10_ms, r.t.p90_ms, r.t.reps, r.bytes, g,
                 dev.copy_gbps > 0 ? g / dev.copy_gbps : 0.0,
                 r.paper_ms >= 0 ? std::to_string(r.paper_ms).c_str() : "null", json_escape(r.note).c_str(),
                 i + 1 < rows_.size() ? "," : "");
  }
  std::fprintf(f, "  ]\n}\n");
  const bool ok = std::fclose(f) == 0;
  if (!ok) std::fprintf(stderr, "error: writing %s failed\n", path.c_str());
  return ok;
}

}  // namespace depthcue::bench

int main(int argc, char** argv) {
  using namespace depthcue::bench;
  Options opt;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "error: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--suite") opt.suite = value();
    else if (a == "--json") opt.json_path = value();
    else if (a == "--reps") {
      if (!parse_int(value(), 1, 100000, &opt.reps)) return std::fprintf(stderr, "error: --reps must be 1..100000\n"), 2;
    } else if (a == "--warmup") {
      if (!parse_int(value(), 0, 10000, &opt.warmup)) return std::fprintf(stderr, "error: --warmup must be 0..10000\n"), 2;
    } else if (a == "--levels") {
      if (!parse_int(value(), 1, 8, &opt.levels)) return std::fprintf(stderr, "error: --levels must be 1..8\n"), 2;
    } else if (a == "--sizes") {
      if (!parse_sizes(value(), &opt.sizes))
        return std::fprintf(stderr, "error: --sizes must be WxH[,WxH...] with 1..16384 each\n"), 2;
    } else if (a == "--sms") {
      if (!parse_int(value(), 1, 100000, &opt.sms))
        return std::fprintf(stderr, "error: --sms must be a whole number of SMs, at least 1\n"), 2;
    } else if (a == "--quick") {
      opt.quick = true;
    } else if (a == "--list" || a == "--help" || a == "-h") {
      return usage(argv[0], 0);
    } else if (a == "--version") {
      std::printf("depthcue-bench %s\n", DEPTHCUE_VERSION_STRING);
      return 0;
    } else {
      std::fprintf(stderr, "error: unknown option '%s'\n", a.c_str());
      return usage(argv[0], 2);
    }
  }
  if (opt.quick) {
    opt.reps = std::min(opt.reps, 10);
    opt.warmup = std::min(opt.warmup, 2);
  }
  std::vector<std::pair<std::string, SuiteFn>> run;
  for (const auto& [name, s] : registry())
    if (opt.suite == "all" || opt.suite == name) run.push_back({name, s.fn});
  if (run.empty()) {
    std::fprintf(stderr, "error: no suite named '%s'\n", opt.suite.c_str());
    return usage(argv[0], 2);
  }

  try {
    int count = 0;
    if (cudaGetDeviceCount(&count) != cudaSuccess || count == 0) {
      std::fprintf(stderr, "error: no usable CUDA device: depthcue-bench needs a GPU\n");
      return 1;
    }
    int dev = 0;
    BENCH_CUDA(cudaGetDevice(&dev));
    cudaDeviceProp prop{};
    BENCH_CUDA(cudaGetDeviceProperties(&prop, dev));
    DeviceInfo info;
    info.name = prop.name;
    info.sm_major = prop.major;
    info.sm_minor = prop.minor;
    info.multiprocessors = prop.multiProcessorCount;
    info.device_multiprocessors = prop.multiProcessorCount;
    info.memory_gib = static_cast<double>(prop.totalGlobalMem) / (1024.0 * 1024.0 * 1024.0);
    info.l2_mib = prop.l2CacheSize >> 20;
    // The partition before any stream: streams created while it is current belong
    // to it (the suites create theirs inside their run functions).
    depthcue::cuda::stereo::SmPartition partition;
    if (opt.sms > 0) {
      const depthcue::Status s = depthcue::cuda::stereo::SmPartition::create(opt.sms, &partition);
      if (!s.is_ok()) {
        std::fprintf(stderr, "error: --sms %d: %s\n", opt.sms, s.to_string().c_str());
        return 2;
      }
      info.partition = true;
      info.multiprocessors = partition.sm_count();
      // What the runtime sees from here on (the driver's own count of the context).
      if (const int seen = depthcue::cuda::stereo::current_sm_count(); seen != partition.sm_count())
        std::fprintf(stderr, "warning: --sms %d: the partition has %d SMs but the current context reports %d\n",
                     opt.sms, partition.sm_count(), seen);
    }
    cudaStream_t stream;
    BENCH_CUDA(cudaStreamCreateWithFlags(&stream, cudaStreamNonBlocking));
    info.copy_gbps = measure_copy_gbps(stream, std::size_t{512} << 20, opt.quick ? 5 : 20);
    const std::string date = utc_now();
    const std::string sms = info.partition ? std::to_string(info.multiprocessors) + " of " +
                                                 std::to_string(info.device_multiprocessors) +
                                                 " SMs: green-context partition, " + std::to_string(opt.sms) + " asked"
                                           : std::to_string(info.multiprocessors) + " SMs";
    std::printf("depthcue-bench: %s (sm_%d%d, %s, %.0f GiB, L2 %d MiB), %s\n", info.name.c_str(), info.sm_major,
                info.sm_minor, sms.c_str(), info.memory_gib, info.l2_mib, date.c_str());
    std::printf("device-to-device copy: %.0f GB/s (512 MiB, read + write counted, median)\n", info.copy_gbps);

    Report report;
    Context ctx{opt, report, info, stream};
    int rc = 0;
    for (const auto& [name, fn] : run) {
      std::printf("running suite %s ...\n", name.c_str());
      std::fflush(stdout);
      if (const int r = fn(ctx); r != 0) {
        std::fprintf(stderr, "error: suite %s failed (%d)\n", name.c_str(), r);
        rc = 1;
      }
    }
    report.print(info);
    if (!opt.json_path.empty() && !report.write_json(opt.json_path, info, date)) rc = 1;
    BENCH_CUDA(cudaStreamDestroy(stream));
    return rc;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
