// depthcue-bench suite `sgm`: our CUDA SGM (cuda/stereo), device to
// device (census, the horizontal paths, the forward and backward strip passes
// with winner-takes-all, LR check and median), at 640x480, 1280x720 and
// 1920x1080 with 4 and 8 paths and 128 and 256 disparities, sub-pixel, LR check
// and 3x3 median on, every row once with each variant of kVariants (the strips
// with their passes one after the other, side by side, and side by side with the
// horizontal paths; the automatic choice, which may be the path lines). DEPTHCUE_SGM_LINES /
// _WARPS / _WTA change the main rows' line-group shape and where winner-takes-all
// runs; DEPTHCUE_SGM_SWEEP=1 adds a sweep of the line-group shapes to every main
// row. At 1920x1080 / 128 / 8 paths also the per-stage
// split and a sweep of the strips' launch shape (warps a strip, lines a warp,
// fused or separate WTA). The "paper ms" column of these rows holds libSGM's time
// for the same configuration on an H100 as published (docs/BENCHMARKS.md: 3.87 ms at 8 paths / 128,
// 2.68 ms at 4 paths / 128, 6.53 ms at 8 paths / 256); libSGM itself runs beside this
// program through tools/gpu/run_libsgm.sh, not inside it. Counted bytes: the fewest this algorithm moves (S_f written and read
// once at 2 bytes per pixel and padded disparity, the two horizontal volumes
// written and read once at 1 byte, the census written once and read once, the
// input images and the output map).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench.h"
#include "sgm_test_pair.h"
#include "depthcue/cuda/stereo/gpu_sgm.h"

namespace depthcue::bench {
namespace {

namespace cs = depthcue::cuda::stereo;

struct Frame {
  void* img[2][2] = {{nullptr, nullptr}, {nullptr, nullptr}};  // [set][left/right]
  std::size_t pitch = 0;
  float* disp = nullptr;
  std::size_t disp_pitch = 0;
  ~Frame() {
    for (auto& s : img)
      for (void* p : s)
        if (p) cudaFree(p);
    if (disp) cudaFree(disp);
  }
};

void upload(int w, int h, int dmax, Frame* f) {
  for (int set = 0; set < 2; ++set) {
    std::vector<std::uint8_t> l, r;
    make_sgm_pair(w, h, dmax, 17u + set, &l, &r);
    for (int v = 0; v < 2; ++v) {
      BENCH_CUDA(cudaMallocPitch(&f->img[set][v], &f->pitch, w, h));
      BENCH_CUDA(cudaMemcpy2D(f->img[set][v], f->pitch, v == 0 ? l.data() : r.data(), w, w, h, cudaMemcpyHostToDevice));
    }
  }
  void* d = nullptr;
  BENCH_CUDA(cudaMallocPitch(&d, &f->disp_pitch, static_cast<std::size_t>(w) * sizeof(float), h));
  f->disp = static_cast<float*>(d);
}

double libsgm_ms(int w, int h, int paths, int n) {
  if (w != 1920 || h != 1080) return -1;
  if (n == 128) return paths == 8 ? 3.87 : 2.68;
  if (n == 256 && paths == 8) return 6.53;
  return -1;
}

double counted_bytes(int w, int h, int padded) {
  const double px = static_cast<double>(w) * h;
  return px * (2.0 * 2.0 * padded    // S_f: written once, read once
               + 2.0 * 2.0 * padded  // the -> and <- volumes (8-bit): written once, read once
               + 2.0 * 2.0 * 8.0   // census of both views: written once, read once
               + 2.0 + 4.0);       // the two 8-bit views in, the float map out
}

void check_status(const Status& s, const char* what) {
  if (!s.is_ok()) throw std::runtime_error(std::string(what) + ": " + s.to_string());
}

Timing time_sgm(Context& ctx, cs::GpuSgm& sgm, Frame& f, int w, int h) {
  return time_gpu(ctx.stream, ctx.options.warmup, ctx.options.reps, [&](int rep) {
    const int set = rep & 1;
    const cs::DeviceImage l{f.img[set][0], f.pitch, w, h, cs::PixelType::kGrey8};
    const cs::DeviceImage r{f.img[set][1], f.pitch, w, h, cs::PixelType::kGrey8};
    check_status(sgm.run(l, r, f.disp, f.disp_pitch, nullptr, 0, ctx.stream), "GpuSgm::run");
  });
}

// DEPTHCUE_SGM_ONLY=WxH/N/PATHS (e.g. 1920x1080/128/8): only that main row, no
// extras (for ncu and compute-sanitizer runs).
struct Only {
  int w = 0, h = 0, n = 0, paths = 0;
  bool matches(int w_, int h_, int n_, int p_) const { return w == 0 || (w == w_ && h == h_ && n == n_ && paths == p_); }
};
Only only_from_env() {
  Only o;
  if (const char* e = std::getenv("DEPTHCUE_SGM_ONLY"); e && *e) {
    if (std::sscanf(e, "%dx%d/%d/%d", &o.w, &o.h, &o.n, &o.paths) != 4)
      throw std::runtime_error(std::string("DEPTHCUE_SGM_ONLY='") + e + "': expected WxH/N/PATHS");
  }
  return o;
}

// DEPTHCUE_SGM_LINES=G (and DEPTHCUE_SGM_WARPS=N): the line-group main rows with G
// lines a warp (N warps a block; default or 0: the kernel's choices). A value that
// is not a whole number is refused by name; GpuSgm::initialize() checks the range.
int int_from_env(const char* name) {
  const char* e = std::getenv(name);
  if (!e || !*e) return 0;
  char* end = nullptr;
  const long v = std::strtol(e, &end, 10);
  if (*end != '\0' || v < 0 || v > 1000)
    throw std::runtime_error(std::string(name) + "='" + e + "': expected a whole number in [0, 1000]");
  return static_cast<int>(v);
}

bool sweep_all_from_env() {
  const char* e = std::getenv("DEPTHCUE_SGM_SWEEP");
  return e && *e && std::string(e) != "0";
}

// DEPTHCUE_SGM_WTA=fused|separate: where the main rows run winner-takes-all
// (default: the kernel's choice).
cs::WtaStage wta_from_env() {
  const char* e = std::getenv("DEPTHCUE_SGM_WTA");
  if (!e || !*e) return cs::WtaStage::kAuto;
  if (std::string(e) == "fused") return cs::WtaStage::kFused;
  if (std::string(e) == "separate") return cs::WtaStage::kSeparate;
  throw std::runtime_error(std::string("DEPTHCUE_SGM_WTA='") + e + "': expected fused or separate");
}

std::string wta_name(cs::WtaStage w) {
  return w == cs::WtaStage::kFused ? "fused WTA" : w == cs::WtaStage::kSeparate ? "separate WTA" : "auto WTA";
}

std::string passes_name(cs::PassOrder o) {
  return o == cs::PassOrder::kSequential             ? "passes in sequence"
         : o == cs::PassOrder::kConcurrent           ? "concurrent passes"
         : o == cs::PassOrder::kConcurrentWithHorizontal ? "concurrent passes and horizontal paths"
                                                     : "auto passes";
}

// The main rows' variants: the strips with the passes one after the other, side
// by side, and side by side with the horizontal paths beside them; and what
// GpuSgm chooses by itself (design, shape, WTA stage, pass order).
struct Variant {
  bool automatic;
  cs::PassOrder passes;
  const char* name;
};
constexpr Variant kVariants[] = {
    {false, cs::PassOrder::kSequential, "strips"},
    {false, cs::PassOrder::kConcurrent, "strips, concurrent passes"},
    {false, cs::PassOrder::kConcurrentWithHorizontal, "strips, concurrent passes and horizontal paths"},
    {true, cs::PassOrder::kAuto, "automatic"},
};

int run_sgm(Context& ctx) {
  const Only only = only_from_env();
  const std::pair<int, int> sizes[] = {{640, 480}, {1280, 720}, {1920, 1080}};
  for (const auto& [w, h] : sizes) {
    if (only.w != 0 && only.w != w) continue;
    Frame f;
    upload(w, h, 256, &f);
    const std::string group = std::to_string(w) + "x" + std::to_string(h);
    for (int n : {128, 256}) {
      for (int paths : {4, 8}) {
        if (!only.matches(w, h, n, paths)) continue;
        // libSGM's configuration: sub-pixel, LR check and median on; none of our
        // extras (adaptive P2, speckle filter), which get their own rows below.
        cs::SgmParams p;
        p.num_disparities = n;
        p.paths = paths;
        p.subpixel = true;
        p.lr_check = true;
        p.median = true;
        p.adaptive_p2 = false;
        p.speckle_window = 0;
        for (const Variant& var : kVariants) {
          const bool first_variant = &var == &kVariants[0];
          const bool with_h = var.passes == cs::PassOrder::kConcurrentWithHorizontal;
          const bool concurrent = cs::passes_side_by_side(var.passes);
          cs::SweepTuning kt;
          if (!var.automatic) {
            kt.aggregation = cs::Aggregation::kStrips;
            kt.passes = var.passes;
            kt.lines_per_warp = int_from_env("DEPTHCUE_SGM_LINES");
            kt.strip_warps = int_from_env("DEPTHCUE_SGM_WARPS");
          }
          kt.wta = concurrent || var.automatic ? cs::WtaStage::kAuto : wta_from_env();
          const std::string kname = var.name;
          cs::GpuSgm sgm;
          check_status(sgm.initialize(p, w, h, kt), "GpuSgm::initialize");
          Row row;
          row.suite = "sgm";
          row.group = group;
          row.name = "sgm " + std::to_string(paths) + " paths, " + std::to_string(n) + " disp, " + kname;
          row.width = w;
          row.height = h;
          row.t = time_sgm(ctx, sgm, f, w, h);
          row.bytes = counted_bytes(w, h, sgm.padded_disparities());
          row.paper_ms = libsgm_ms(w, h, paths, n);
          const cs::SweepTuning t = sgm.tuning();
          row.note = kname + (t.aggregation == cs::Aggregation::kPathLines ? ", path lines" : "") + ", " +
                     wta_name(t.wta) + ", " + passes_name(t.passes) + ", G " + std::to_string(t.lines_per_warp) +
                     ", X " + std::to_string(t.strip) + ", warps " + std::to_string(t.strip_warps) + ", workspace " +
                     std::to_string(sgm.workspace_bytes() >> 20) + " MiB" +
                     (row.paper_ms >= 0 ? "; paper ms = libSGM on an H100, the earlier published figure" : "");
          ctx.report.add(row);

          // DEPTHCUE_SGM_SWEEP=1: the line groups' launch shapes at every main row (to
          // choose the automatic shape per size; the 1080p / 128 / 8 sweep below runs
          // anyway).
          if (!var.automatic && sweep_all_from_env()) {
            for (const int lines : {0, 2}) {
              for (const int warps : {1, 2, 3, 4, 6, 8}) {
                cs::SweepTuning tune;
                tune.aggregation = cs::Aggregation::kStrips;
                tune.passes = var.passes;
                tune.lines_per_warp = lines;
                tune.strip_warps = warps;
                cs::GpuSgm s2;
                if (!s2.initialize(p, w, h, tune).is_ok()) continue;
                Row tr;
                tr.suite = "sgm";
                tr.group = group + " line-group shapes (" + std::to_string(paths) + " paths, " + std::to_string(n) +
                           " disp" + (with_h ? ", concurrent passes and horizontal paths" : concurrent ? ", concurrent passes" : "") + ")";
                tr.name = "G " + std::to_string(s2.tuning().lines_per_warp) + ", warps " + std::to_string(warps) +
                          ", X " + std::to_string(s2.tuning().strip);
                tr.width = w;
                tr.height = h;
                tr.t = time_sgm(ctx, s2, f, w, h);
                tr.bytes = counted_bytes(w, h, s2.padded_disparities());
                tr.paper_ms = row.paper_ms;
                ctx.report.add(tr);
              }
            }
          }

          if (w == 1920 && n == 128 && paths == 8 && only.w == 0) {
            // Per-stage split (events between the launches of one frame).
            constexpr int kStages = 5;
            cudaEvent_t ev[kStages + 1];
            for (auto& e : ev) BENCH_CUDA(cudaEventCreate(&e));
            sgm.set_stage_events(ev);
            std::vector<double> st[kStages];
            for (int rep = 0; rep < ctx.options.reps; ++rep) {
              const cs::DeviceImage l{f.img[rep & 1][0], f.pitch, w, h, cs::PixelType::kGrey8};
              const cs::DeviceImage r{f.img[rep & 1][1], f.pitch, w, h, cs::PixelType::kGrey8};
              check_status(sgm.run(l, r, f.disp, f.disp_pitch, nullptr, 0, ctx.stream), "GpuSgm::run");
              BENCH_CUDA(cudaStreamSynchronize(ctx.stream));
              for (int i = 0; i < kStages; ++i) {
                float ms = 0;
                BENCH_CUDA(cudaEventElapsedTime(&ms, ev[i], ev[i + 1]));
                st[i].push_back(ms);
              }
            }
            sgm.set_stage_events(nullptr);
            for (auto& e : ev) BENCH_CUDA(cudaEventDestroy(e));
            // Named by the pass order the object runs (the automatic row's resolved one).
            const bool run_with_h = sgm.tuning().passes == cs::PassOrder::kConcurrentWithHorizontal;
            const bool run_concurrent = cs::passes_side_by_side(sgm.tuning().passes);
            const char* names[kStages] = {"  stage: census",
                                          run_with_h ? "  stage: (horizontal paths beside the strips: launch only)"
                                                 : "  stage: horizontal paths (-> and <-)",
                                          run_concurrent ? "  stage: forward strips (S_f, backward beside it)"
                                                     : "  stage: forward strips (S_f)",
                                          run_concurrent ? "  stage: rest of the backward strips + WTA"
                                                     : "  stage: backward strips + WTA",
                                          "  stage: LR check + median"};
            const double px = static_cast<double>(w) * h;
            const double P = sgm.padded_disparities();
            const double stage_bytes[kStages] = {px * (2 + 16), px * 2.0 * P + px * 16, px * 3.0 * P + px * 16,
                                                 px * 3.0 * P + px * (16 + 12), px * 12};
            for (int i = 0; i < kStages; ++i) {
              Row sr;
              sr.suite = "sgm";
              sr.group = group;
              sr.name = std::string(names[i]) + ", " + kname;
              sr.width = w;
              sr.height = h;
              sr.t = summarize(st[i]);
              sr.bytes = stage_bytes[i];
              ctx.report.add(sr);
            }
            // The extras on top, and the library's defaults (automatic kernel), once.
            for (int extra = 0; extra < 3 && first_variant; ++extra) {
              cs::SgmParams q = p;
              std::string what;
              if (extra == 0) {
                q.adaptive_p2 = true;
                what = "  + adaptive P2";
              } else if (extra == 1) {
                q.speckle_window = 200;
                what = "  + speckle filter (200 px)";
              } else {
                q = cs::SgmParams{};
                q.num_disparities = n;
                what = "  library defaults";
              }
              cs::GpuSgm s3;
              check_status(s3.initialize(q, w, h), "GpuSgm::initialize");
              Row er;
              er.suite = "sgm";
              er.group = group;
              er.name = what;
              er.width = w;
              er.height = h;
              er.t = time_sgm(ctx, s3, f, w, h);
              er.bytes = counted_bytes(w, h, s3.padded_disparities());
              if (extra == 2) er.note = depthcue::stereo::describe(q);
              ctx.report.add(er);
            }
            // Launch-shape sweep of the strips, with the variant's pass order.
            struct Shape {
              int warps;
              int lines = 0;  // lines a warp (0 = default)
              cs::WtaStage wta = cs::WtaStage::kAuto;
            };
            const Shape shapes[] = {Shape{1},    Shape{2},    Shape{3},    Shape{4},    Shape{6},
                                    Shape{8},    Shape{1, 2}, Shape{2, 2}, Shape{3, 2}, Shape{4, 2},
                                    Shape{8, 2}, Shape{2, 2, cs::WtaStage::kFused}};
            for (const Shape& sh : shapes) {
              if (var.automatic) break;  // the automatic row has no sweep of its own
              {
                cs::SweepTuning tune;
                tune.aggregation = cs::Aggregation::kStrips;
                tune.strip_warps = sh.warps;
                tune.lines_per_warp = sh.lines;
                tune.wta = sh.wta;
                tune.passes = var.passes;
                cs::GpuSgm s2;
                if (!s2.initialize(p, w, h, tune).is_ok()) continue;
                Row tr;
                tr.suite = "sgm";
                tr.group = group + " tuning (8 paths, 128 disp)";
                tr.name = kname + ", X " + std::to_string(s2.tuning().strip) + ", warps " + std::to_string(sh.warps) +
                          ", G " + std::to_string(s2.tuning().lines_per_warp) + ", " + wta_name(s2.tuning().wta);
                tr.width = w;
                tr.height = h;
                tr.t = time_sgm(ctx, s2, f, w, h);
                tr.bytes = counted_bytes(w, h, s2.padded_disparities());
                tr.paper_ms = 3.87;
                ctx.report.add(tr);
              }
            }
          }
        }
      }
    }
  }
  return 0;
}

// ---- Suite sgm_designs: the two aggregation designs at the comparison's rows ----
//
// The rows of the libSGM comparison (libSGM's settings: 8-bit input, P1 10, P2
// 120, sub-pixel, LR check, 3x3 median; no adaptive P2, no speckle filter), each
// with both census types, for the strips (the automatic strip choice) and the path
// lines. Bytes: what the design's volumes move as run (each volume written and
// read once per write and read the design makes), plus census, images and map;
// the note gives the time those bytes alone take at 205 GB/s (a Jetson AGX Orin's
// memory) and DEPTHCUE_SGM_ONLY limits the rows as for `sgm`.
double design_bytes(int w, int h, int padded, int paths, bool lines, const cs::SweepTuning& t, int hbytes) {
  const double px = static_cast<double>(w) * h, P = padded;
  double per_value = 0;  // bytes per pixel and padded disparity
  if (lines) {
    per_value = 2.0 * paths * hbytes;  // every path's volume written and read once
  } else {
    per_value = 2.0 * 2.0 * hbytes;  // the -> and <- volumes written and read once
    const bool fused = t.wta == cs::WtaStage::kFused;
    // S_f written and read; the separate WTA also writes and reads S (sequential)
    // or S_b (side by side).
    per_value += fused ? 2.0 * 2.0 : 4.0 * 2.0;
  }
  return px * (per_value * P + 2.0 * 2.0 * 8.0 + 2.0 + 4.0);
}

int run_sgm_designs(Context& ctx) {
  const Only only = only_from_env();
  struct Config {
    int w, h, n, paths;
  };
  const Config configs[] = {
      {1920, 1080, 128, 8}, {1920, 1080, 128, 4}, {1920, 1080, 256, 8}, {640, 480, 128, 8}, {1280, 720, 64, 8}};
  for (const Config& c : configs) {
    if (!only.matches(c.w, c.h, c.n, c.paths)) continue;
    Frame f;
    upload(c.w, c.h, 256, &f);
    for (const auto census : {cs::SgmParams{}.census, depthcue::stereo::CensusType::kCenterSymmetric9x7}) {
      if (census == depthcue::stereo::CensusType::kCenterSymmetric9x7 && cs::SgmParams{}.census == census) continue;
      cs::SgmParams p;
      p.num_disparities = c.n;
      p.paths = c.paths;
      p.p1 = 10;
      p.p2 = 120;
      p.census = census;
      p.subpixel = true;
      p.lr_check = true;
      p.median = true;
      p.adaptive_p2 = false;
      p.speckle_window = 0;
      const std::string cname = census == depthcue::stereo::CensusType::k9x7 ? "census 9x7" : "census cs9x7";
      // The path lines also with the 8-bit step (where it is exact), with the
      // default census only.
      const int variants = census == cs::SgmParams{}.census ? 3 : 2;
      for (int v = 0; v < variants; ++v) {
        const cs::Aggregation design = v == 0 ? cs::Aggregation::kStrips : cs::Aggregation::kPathLines;
        const bool lines = design == cs::Aggregation::kPathLines;
        cs::SweepTuning kt;
        kt.aggregation = design;
        kt.byte_step = v == 2;
        cs::GpuSgm sgm;
        check_status(sgm.initialize(p, c.w, c.h, kt), "GpuSgm::initialize");
        Row row;
        row.suite = "sgm_designs";
        row.group = std::to_string(c.w) + "x" + std::to_string(c.h) + ", " + std::to_string(c.n) + " disp, " +
                    std::to_string(c.paths) + " paths";
        row.name = std::string(lines ? "path lines" : "strips") + (kt.byte_step ? " 8-bit step" : "") + ", " + cname;
        row.width = c.w;
        row.height = c.h;
        row.t = time_sgm(ctx, sgm, f, c.w, c.h);
        const int hbytes = depthcue::stereo::census_max_cost(census) + p.p2 <= 255 ? 1 : 2;
        const cs::SweepTuning t = sgm.tuning();
        row.bytes = design_bytes(c.w, c.h, sgm.padded_disparities(), c.paths, lines, t, hbytes);
        char orin[64];
        std::snprintf(orin, sizeof orin, "%.2f ms of bytes at 205 GB/s", row.bytes / 205e9 * 1e3);
        row.note = std::string(orin) + "; " +
                   (lines ? std::string("one warp a path line")
                          : wta_name(t.wta) + ", " + passes_name(t.passes) + ", G " +
                                std::to_string(t.lines_per_warp) + ", warps " + std::to_string(t.strip_warps)) +
                   ", workspace " + std::to_string(sgm.workspace_bytes() >> 20) + " MiB, " +
                   std::to_string(ctx.device.multiprocessors) + " SMs";
        ctx.report.add(row);
      }
    }
  }
  return 0;
}

}  // namespace

DEPTHCUE_BENCH_SUITE(sgm_designs,
                     "our CUDA SGM's two aggregation designs (strips, path lines) at the libSGM comparison's rows",
                     run_sgm_designs);
DEPTHCUE_BENCH_SUITE(sgm, "our CUDA SGM, device to device, vs libSGM's published H100 times", run_sgm);

}  // namespace depthcue::bench
