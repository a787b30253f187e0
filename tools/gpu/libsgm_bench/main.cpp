// libsgm-bench: libSGM (github:fixstars/libSGM) timed on the card our CUDA SGM
// runs on, in the same call, as the same-card baseline for depthcue-bench's sgm
// suite (tools/bench/bench_sgm.cpp). A standalone program, not part of the
// repository's build: tools/gpu/run_libsgm.sh configures tools/gpu/libsgm_bench
// on the GPU machine against libSGM's unpacked source (no OpenCV needed).
//
// Input: the same textured pair with a disparity ramp as bench_sgm.cpp's, from the
// one generator both include (tools/bench/sgm_test_pair.h: a random texture from
// std::mt19937, seeds 17 and 18 for the two sets the repetitions alternate between,
// the ramp drawn for 256 disparities at every size, as bench_sgm.cpp uploads it),
// 8-bit, uploaded once per row.
// Settings: libSGM's StereoSGM, device to device (EXECUTE_INOUT_CUDA2CUDA), 8-bit
// in, 16-bit out (sub-pixel needs it), sub-pixel on, P1 10, P2 120, uniqueness
// 0.95 (libSGM's default), min_disp 0, LR check on (LR_max_diff 1, libSGM's
// default); libSGM always runs its 3x3 median. Each row runs with both of
// libSGM's census types: SYMMETRIC_CENSUS_9x7 (its default, 32-bit) and CENSUS_9x7
// (64-bit, the transform our SGM uses by default).
//
// Timing: `--warmup` untimed calls (the first one allocates libSGM's cost volume),
// then `--reps` calls each bracketed by CUDA events on the legacy default stream,
// one synchronisation at the end, as bench.h's time_gpu does; median, p10 and p90
// as bench_main.cpp's summarize. libSGM launches census, winner-takes-all,
// median and LR check on the legacy default stream and its path aggregation on
// one blocking stream a path (4 or 8), which it creates, waits for and destroys
// inside every execute(), so the events bracket all of its work and the host gap
// that wait leaves. A
// second loop times execute() + cudaDeviceSynchronize() on the host clock
// (libSGM's own sample benchmark's method): host_median_ms.
//
// Each row is checked against the ramp (a libSGM error is only printed by the
// library, never thrown): over the pixels whose true disparity is below the row's
// range and whose match lies inside the right view, the valid fraction and the
// fraction more than 1 px off. A row with under 50% valid or over 25% of the
// valid ones off is reported as not sane and the program exits 3 after writing
// every row.
//
//   libsgm-bench [--reps N] [--warmup N] [--json FILE] [--census default|9x7|both]
//                [--config WxH/DISP/PATHS]...
//
// Exit: 0 ok, 1 a CUDA or libSGM error, 2 bad arguments or no CUDA device, 3 a
// row not sane.
#include <cuda_runtime_api.h>
#include <libsgm.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench_stats.h"
#include "sgm_test_pair.h"

#define LIBSGM_BENCH_STR2(x) #x
#define LIBSGM_BENCH_STR(x) LIBSGM_BENCH_STR2(x)
#ifndef LIBSGM_COMMIT
#define LIBSGM_COMMIT "unknown"
#endif

namespace {

// depthcue-bench's own summary and escaping (bench_stats.h).
using depthcue::bench::json_escape;
using depthcue::bench::summarize;
using depthcue::bench::Timing;

struct Config {
  int width = 0, height = 0, disparities = 0, paths = 0;
};

// The configurations libSGM's published times are given for (docs/BENCHMARKS.md), in
// that order.
const Config kDefaultConfigs[] = {
    {1920, 1080, 128, 8}, {1920, 1080, 128, 4}, {1920, 1080, 256, 8}, {640, 480, 128, 8}, {1280, 720, 64, 8},
};

// The ramp is drawn for this many disparities at every size (bench_sgm.cpp's upload()).
constexpr int kRampDisparities = 256;
constexpr int kP1 = 10;
constexpr int kP2 = 120;
constexpr float kUniqueness = 0.95f;
constexpr int kLrMaxDiff = 1;

struct Options {
  int reps = 30;
  int warmup = 5;
  std::string json_path;
  std::vector<sgm::CensusType> census = {sgm::CensusType::SYMMETRIC_CENSUS_9x7, sgm::CensusType::CENSUS_9x7};
  std::vector<Config> configs;
};

struct Row {
  Config c;
  sgm::CensusType census = sgm::CensusType::SYMMETRIC_CENSUS_9x7;
  Timing t;
  double host_median_ms = 0;
  double valid_fraction = 0;  ///< of the checked pixels
  double bad1_fraction = 0;   ///< of the valid checked pixels: more than 1 px off
  long checked = 0;
  bool sane = false;
};

struct CudaError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

void check(cudaError_t e, const char* what) {
  if (e != cudaSuccess)
    throw CudaError(std::string(what) + ": " + cudaGetErrorName(e) + ": " + cudaGetErrorString(e));
}
#define CK(expr) check((expr), #expr)

const char* census_name(sgm::CensusType c) {
  return c == sgm::CensusType::CENSUS_9x7 ? "9x7" : "symmetric 9x7";
}
bool census_is_default(sgm::CensusType c) { return c == sgm::StereoSGM::Parameters().census_type; }



struct DeviceBuffer {
  void* p = nullptr;
  explicit DeviceBuffer(std::size_t bytes) { CK(cudaMalloc(&p, bytes)); }
  ~DeviceBuffer() {
    if (p) cudaFree(p);
  }
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;
};

// Throws when the device holds an error (libSGM prints its errors and goes on).
void sync_and_check(const char* what) {
  CK(cudaDeviceSynchronize());
  const cudaError_t e = cudaGetLastError();
  if (e != cudaSuccess) check(e, what);
}

// The row's check: over the pixels whose ramp disparity d is inside the row's
// range (with a margin for the census and median windows) and whose match x - d
// lies inside the right view, the valid fraction and the fraction of valid ones
// more than 1 px from d. `out` is libSGM's 16-bit output (sub-pixel, 4 fraction
// bits), `left` the left view (libSGM invalidates pixels of intensity 0).
void check_against_ramp(const std::vector<std::uint16_t>& out, const std::vector<std::uint8_t>& left, const Config& c,
                        int invalid, Row* row) {
  const int w = c.width, h = c.height;
  long checked = 0, valid = 0, bad = 0;
  const int margin = 4;
  for (int y = margin; y < h - margin; ++y) {
    const int d = depthcue::bench::sgm_ramp_disparity(y, h, kRampDisparities);
    if (d > c.disparities - 1 - margin) continue;
    for (int x = std::max(d, c.disparities) + margin; x < w - margin; ++x) {
      if (left[static_cast<std::size_t>(y) * w + x] == 0) continue;
      ++checked;
      const int v = static_cast<std::int16_t>(out[static_cast<std::size_t>(y) * w + x]);
      if (v == invalid) continue;
      ++valid;
      if (std::abs(v / static_cast<double>(sgm::StereoSGM::SUBPIXEL_SCALE) - d) > 1.0) ++bad;
    }
  }
  row->checked = checked;
  row->valid_fraction = checked ? static_cast<double>(valid) / checked : 0;
  row->bad1_fraction = valid ? static_cast<double>(bad) / valid : 1;
  row->sane = checked > 0 && row->valid_fraction >= 0.5 && row->bad1_fraction <= 0.25;
}

Row run_row(const Config& c, sgm::CensusType census, const Options& o) {
  const int w = c.width, h = c.height;
  const std::size_t px = static_cast<std::size_t>(w) * h;
  // Two input sets (seeds 17 and 18), alternated by the repetitions.
  DeviceBuffer l0(px), r0(px), l1(px), r1(px);
  void* const img[4] = {l0.p, r0.p, l1.p, r1.p};  // [2 * set + view]
  std::vector<std::uint8_t> host_l0;
  for (int set = 0; set < 2; ++set) {
    std::vector<std::uint8_t> l, r;
    depthcue::bench::make_sgm_pair(w, h, kRampDisparities, 17u + set, &l, &r);
    CK(cudaMemcpy(img[2 * set], l.data(), px, cudaMemcpyHostToDevice));
    CK(cudaMemcpy(img[2 * set + 1], r.data(), px, cudaMemcpyHostToDevice));
    if (set == 0) host_l0 = std::move(l);
  }
  DeviceBuffer disp(px * sizeof(std::uint16_t));

  const sgm::StereoSGM::Parameters param(kP1, kP2, kUniqueness, /*subpixel=*/true,
                                         c.paths == 8 ? sgm::PathType::SCAN_8PATH : sgm::PathType::SCAN_4PATH,
                                         /*min_disp=*/0, kLrMaxDiff, census);
  // Pitch = width (libSGM's plain constructor): 8-bit in, 16-bit out.
  sgm::StereoSGM s(w, h, c.disparities, 8, 16, sgm::EXECUTE_INOUT_CUDA2CUDA, param);
  auto exec = [&](int rep) { s.execute(img[2 * (rep & 1)], img[2 * (rep & 1) + 1], disp.p); };

  for (int i = 0; i < o.warmup; ++i) exec(i);
  sync_and_check("libSGM warm-up");

  Row row;
  row.c = c;
  row.census = census;
  {
    std::vector<cudaEvent_t> ev(static_cast<std::size_t>(2 * o.reps));
    for (auto& e : ev) CK(cudaEventCreate(&e));
    for (int i = 0; i < o.reps; ++i) {
      CK(cudaEventRecord(ev[2 * i], 0));
      exec(i);
      CK(cudaEventRecord(ev[2 * i + 1], 0));
    }
    sync_and_check("libSGM timed runs");
    std::vector<double> ms(static_cast<std::size_t>(o.reps));
    for (int i = 0; i < o.reps; ++i) {
      float t = 0;
      CK(cudaEventElapsedTime(&t, ev[2 * i], ev[2 * i + 1]));
      ms[i] = t;
    }
    for (auto& e : ev) CK(cudaEventDestroy(e));
    row.t = summarize(std::move(ms));
  }
  {
    std::vector<double> ms(static_cast<std::size_t>(o.reps));
    for (int i = 0; i < o.reps; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      exec(i);
      CK(cudaDeviceSynchronize());
      ms[i] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }
    sync_and_check("libSGM host-timed runs");
    row.host_median_ms = summarize(std::move(ms)).median_ms;
  }

  // The check: set 0 once more, against its ramp. libSGM's invalid value is
  // (min_disp - 1) * SUBPIXEL_SCALE; it also invalidates pixels whose left
  // intensity is 0.
  exec(0);
  sync_and_check("libSGM check run");
  std::vector<std::uint16_t> out(px);
  CK(cudaMemcpy(out.data(), disp.p, px * sizeof(std::uint16_t), cudaMemcpyDeviceToHost));
  check_against_ramp(out, host_l0, c, s.get_invalid_disparity(), &row);
  return row;
}


struct Device {
  std::string name;
  int sm_count = 0, major = 0, minor = 0, driver = 0, runtime = 0;
  double memory_gib = 0;
};

bool write_json(const std::string& path, const Device& dev, const Options& o, const std::vector<Row>& rows,
                const std::string& error) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) {
    std::fprintf(stderr, "libsgm-bench: cannot write %s: %s\n", path.c_str(), std::strerror(errno));
    return false;
  }
  std::fprintf(f, "{\n  \"tool\": \"libsgm-bench\",\n");
  std::fprintf(f, "  \"libsgm\": {\"version\": \"%s\", \"commit\": \"%s\"},\n", LIBSGM_BENCH_STR(LIBSGM_VERSION),
               json_escape(LIBSGM_COMMIT).c_str());
  std::fprintf(f,
               "  \"device\": {\"name\": \"%s\", \"sm_count\": %d, \"compute_capability\": \"%d.%d\", "
               "\"memory_gib\": %.1f, \"driver\": %d, \"runtime\": %d},\n",
               json_escape(dev.name).c_str(), dev.sm_count, dev.major, dev.minor, dev.memory_gib, dev.driver,
               dev.runtime);
  std::fprintf(f,
               "  \"settings\": {\"input_bits\": 8, \"output_bits\": 16, \"inout\": \"EXECUTE_INOUT_CUDA2CUDA\", "
               "\"subpixel\": true, \"P1\": %d, \"P2\": %d, \"uniqueness\": %.2f, \"min_disp\": 0, "
               "\"LR_max_diff\": %d, \"median\": \"3x3 (always on in libSGM)\", \"default_census\": \"%s\", "
               "\"input\": \"sgm_test_pair.h make_sgm_pair: mt19937 texture, seeds 17/18 alternating, ramp drawn for %d "
               "disparities\", \"timing\": \"CUDA events on the legacy default stream around execute(), after "
               "warm-up\", \"warmup\": %d, \"reps\": %d},\n",
               kP1, kP2, kUniqueness, kLrMaxDiff, census_name(sgm::StereoSGM::Parameters().census_type),
               kRampDisparities, o.warmup, o.reps);
  std::fprintf(f, "  \"rows\": [");
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    std::fprintf(f,
                 "%s\n    {\"width\": %d, \"height\": %d, \"disparities\": %d, \"paths\": %d, \"census\": \"%s\", "
                 "\"census_is_default\": %s, \"median_ms\": %.4f, \"p10_ms\": %.4f, \"p90_ms\": %.4f, \"reps\": %d, "
                 "\"host_median_ms\": %.4f, \"checked_px\": %ld, \"valid_fraction\": %.4f, \"bad1_fraction\": %.4f, "
                 "\"sane\": %s}",
                 i ? "," : "", r.c.width, r.c.height, r.c.disparities, r.c.paths, census_name(r.census),
                 census_is_default(r.census) ? "true" : "false", r.t.median_ms, r.t.p10_ms, r.t.p90_ms, r.t.reps,
                 r.host_median_ms, r.checked, r.valid_fraction, r.bad1_fraction, r.sane ? "true" : "false");
  }
  std::fprintf(f, "\n  ],\n  \"error\": %s%s%s\n}\n", error.empty() ? "" : "\"", error.empty() ? "null" : json_escape(error).c_str(),
               error.empty() ? "" : "\"");
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) {
    std::fprintf(stderr, "libsgm-bench: error writing %s\n", path.c_str());
    return false;
  }
  return true;
}

void usage(FILE* f) {
  std::fprintf(f,
               "usage: libsgm-bench [--reps N] [--warmup N] [--json FILE] [--census default|9x7|both]\n"
               "                    [--config WxH/DISP/PATHS]...\n"
               "  libSGM device to device on the same pair as depthcue-bench's sgm suite; default rows:\n"
               "  1920x1080/128/8 1920x1080/128/4 1920x1080/256/8 640x480/128/8 1280x720/64/8,\n"
               "  each with both census types (default: both; 'default' = libSGM's, symmetric 9x7).\n"
               "  DISP must be 64, 128 or 256 (libSGM's only sizes), PATHS 4 or 8. --reps default 30, --warmup 5.\n");
}

int parse_int(const char* s, const char* what, int lo, int hi) {
  char* end = nullptr;
  const long v = std::strtol(s, &end, 10);
  if (!*s || *end != '\0' || v < lo || v > hi)
    throw std::invalid_argument(std::string(what) + " '" + s + "': expected a whole number in [" +
                                std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return static_cast<int>(v);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    if (a == "--reps") {
      o.reps = parse_int(value(), "--reps", 1, 100000);
    } else if (a == "--warmup") {
      o.warmup = parse_int(value(), "--warmup", 1, 100000);
    } else if (a == "--json") {
      o.json_path = value();
    } else if (a == "--census") {
      const std::string v = value();
      if (v == "default" || v == "symmetric")
        o.census = {sgm::CensusType::SYMMETRIC_CENSUS_9x7};
      else if (v == "9x7")
        o.census = {sgm::CensusType::CENSUS_9x7};
      else if (v == "both")
        o.census = {sgm::CensusType::SYMMETRIC_CENSUS_9x7, sgm::CensusType::CENSUS_9x7};
      else
        throw std::invalid_argument("--census '" + v + "': expected default, 9x7 or both");
    } else if (a == "--config") {
      const char* v = value();
      Config c;
      char tail = 0;
      if (std::sscanf(v, "%dx%d/%d/%d%c", &c.width, &c.height, &c.disparities, &c.paths, &tail) != 4 ||
          c.width < 16 || c.height < 16 || c.width > 16384 || c.height > 16384)
        throw std::invalid_argument(std::string("--config '") + v + "': expected WxH/DISP/PATHS, e.g. 1920x1080/128/8");
      if (c.disparities != 64 && c.disparities != 128 && c.disparities != 256)
        throw std::invalid_argument(std::string("--config '") + v + "': libSGM takes 64, 128 or 256 disparities only");
      if (c.paths != 4 && c.paths != 8)
        throw std::invalid_argument(std::string("--config '") + v + "': paths must be 4 or 8");
      o.configs.push_back(c);
    } else if (a == "--help" || a == "-h") {
      usage(stdout);
      std::exit(0);
    } else {
      throw std::invalid_argument("unknown argument '" + a + "'");
    }
  }
  if (o.configs.empty()) o.configs.assign(std::begin(kDefaultConfigs), std::end(kDefaultConfigs));
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  try {
    o = parse(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "libsgm-bench: %s\n", e.what());
    usage(stderr);
    return 2;
  }
  if (o.reps < 20) std::fprintf(stderr, "libsgm-bench: note: --reps %d is under the 20 the comparison asks for\n", o.reps);

  // No device (or no driver): say so and stop before libSGM, which would only
  // print its CUDA errors and go on.
  int count = 0;
  const cudaError_t ce = cudaGetDeviceCount(&count);
  if (ce != cudaSuccess || count == 0) {
    const std::string why = "no CUDA device: " + (ce != cudaSuccess
                                                      ? std::string(cudaGetErrorName(ce)) + ": " + cudaGetErrorString(ce)
                                                      : std::string("cudaGetDeviceCount found 0 devices"));
    std::fprintf(stderr, "libsgm-bench: %s\n", why.c_str());
    if (!o.json_path.empty()) write_json(o.json_path, Device{}, o, {}, why);
    return 2;
  }
  Device dev;
  try {
    cudaDeviceProp prop{};
    CK(cudaGetDeviceProperties(&prop, 0));
    dev.name = prop.name;
    dev.sm_count = prop.multiProcessorCount;
    dev.major = prop.major;
    dev.minor = prop.minor;
    dev.memory_gib = static_cast<double>(prop.totalGlobalMem) / (1024.0 * 1024.0 * 1024.0);
    CK(cudaDriverGetVersion(&dev.driver));
    CK(cudaRuntimeGetVersion(&dev.runtime));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "libsgm-bench: %s\n", e.what());
    return 1;
  }

  std::printf("libSGM %s (%s) on %s, %d SMs, cc %d.%d, %.1f GiB; driver %d, runtime %d\n",
              LIBSGM_BENCH_STR(LIBSGM_VERSION), LIBSGM_COMMIT, dev.name.c_str(), dev.sm_count, dev.major, dev.minor,
              dev.memory_gib, dev.driver, dev.runtime);
  std::printf("settings: 8-bit in, 16-bit out, device to device, sub-pixel, P1 %d, P2 %d, uniqueness %.2f, "
              "LR_max_diff %d, 3x3 median; default census %s; warm-up %d, reps %d\n",
              kP1, kP2, kUniqueness, kLrMaxDiff, census_name(sgm::StereoSGM::Parameters().census_type), o.warmup,
              o.reps);
  std::printf("%-10s %5s %5s %-14s %9s %19s %9s %7s %6s %s\n", "size", "disp", "paths", "census", "median ms",
              "p10..p90 ms", "host ms", "valid", "bad1", "");
  std::fflush(stdout);

  std::vector<Row> rows;
  std::string error;
  bool all_sane = true;
  for (const Config& c : o.configs) {
    for (const sgm::CensusType census : o.census) {
      try {
        const Row r = run_row(c, census, o);
        rows.push_back(r);
        all_sane = all_sane && r.sane;
        char size[24], spread[40];
        std::snprintf(size, sizeof size, "%dx%d", c.width, c.height);
        std::snprintf(spread, sizeof spread, "%.4f..%.4f", r.t.p10_ms, r.t.p90_ms);
        std::printf("%-10s %5d %5d %-14s %9.4f %19s %9.4f %6.1f%% %5.1f%% %s%s\n", size, c.disparities, c.paths,
                    census_name(census), r.t.median_ms, spread, r.host_median_ms, 100 * r.valid_fraction,
                    100 * r.bad1_fraction, census_is_default(census) ? "(libSGM default census)" : "",
                    r.sane ? "" : " NOT SANE");
        std::fflush(stdout);
      } catch (const CudaError& e) {
        // A CUDA error may leave the context unusable: stop here, keep the rows so far.
        error = std::to_string(c.width) + "x" + std::to_string(c.height) + "/" + std::to_string(c.disparities) + "/" +
                std::to_string(c.paths) + " " + census_name(census) + ": " + e.what();
      } catch (const std::exception& e) {
        // libSGM's own argument checks throw std::logic_error.
        error = std::to_string(c.width) + "x" + std::to_string(c.height) + "/" + std::to_string(c.disparities) + "/" +
                std::to_string(c.paths) + " " + census_name(census) + ": libSGM: " + e.what();
      }
      if (!error.empty()) break;
    }
    if (!error.empty()) break;
  }
  if (!error.empty()) std::fprintf(stderr, "libsgm-bench: %s\n", error.c_str());
  if (!o.json_path.empty() && !write_json(o.json_path, dev, o, rows, error)) return 1;
  if (!error.empty()) return 1;
  if (!all_sane) {
    std::fprintf(stderr, "libsgm-bench: a row is not sane (under 50%% valid or over 25%% more than 1 px off)\n");
    return 3;
  }
  return 0;
}
