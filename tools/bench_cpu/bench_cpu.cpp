// depthcue-bench-cpu: the CPU reference, stage by stage and end to end, against
// OpenCV's bilateral filter (d = 9) on the same image, in the same run.
//
// Input: the Middlebury cones scene of tests/data, resized (area/linear for the
// image, nearest for the ground-truth disparity, holes kept) to 0.5, 1 and 2 MPix
// at the scene's aspect ratio. 5 levels, all effects on, default parameters.
//   depthcue-bench-cpu [--benchmark_filter=...] [--benchmark_format=json]
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <opencv2/core/utility.hpp>
#include <map>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "depthcue/cpu_reference.h"
#include "depthcue/pipeline.h"

namespace {

using namespace depthcue;

struct Input {
  cv::Mat rgb;        // 8-bit RGB
  ImageF disparity;   // px, -1 = missing
};

// Sizes: megapixels x 1e6 / 10 (so that the benchmark argument is an integer).
const Input& input(int mpix_x10) {
  static std::map<int, std::unique_ptr<Input>> cache;
  auto& slot = cache[mpix_x10];
  if (slot) return *slot;
  const std::string dir = std::string(DEPTHCUE_TEST_DATA_DIR) + "/middlebury2003/cones/";
  cv::Mat bgr = cv::imread(dir + "im2.png", cv::IMREAD_COLOR);
  cv::Mat gt = cv::imread(dir + "disp2.png", cv::IMREAD_GRAYSCALE);
  if (bgr.empty() || gt.empty()) throw std::runtime_error("cannot read " + dir);
  const double pixels = mpix_x10 * 1e5;
  const double aspect = static_cast<double>(bgr.cols) / bgr.rows;
  const int h = static_cast<int>(std::lround(std::sqrt(pixels / aspect)));
  const int w = static_cast<int>(std::lround(h * aspect));
  slot = std::make_unique<Input>();
  cv::Mat big, gbig;
  cv::resize(bgr, big, cv::Size(w, h), 0, 0, cv::INTER_LINEAR);
  cv::cvtColor(big, slot->rgb, cv::COLOR_BGR2RGB);
  cv::resize(gt, gbig, cv::Size(w, h), 0, 0, cv::INTER_NEAREST);
  const float scale = static_cast<float>(w) / bgr.cols;  // disparity grows with the width
  slot->disparity.resize(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int v = gbig.at<std::uint8_t>(y, x);
      slot->disparity.at(x, y) = v == 0 ? -1.0f : v / 4.0f * scale;
    }
  return *slot;
}

ImageView<const std::uint8_t> view(const cv::Mat& m) {
  return {m.data, m.cols, m.rows, 3, static_cast<std::ptrdiff_t>(m.step)};
}

Params params() {
  Params p;
  p.levels = 5;
  p.focus_mode = FocusMode::kDisparity;
  p.focus_disparity_px = 45.0f;
  return p;
}

void set_counters(benchmark::State& state, const Input& in) {
  state.counters["MPix"] = in.rgb.cols * in.rgb.rows / 1e6;
  state.counters["Mpix/s"] = benchmark::Counter(in.rgb.cols * in.rgb.rows / 1e6,
                                                benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(std::to_string(in.rgb.cols) + "x" + std::to_string(in.rgb.rows));
}

void BM_Pipeline(benchmark::State& state) {
  const Input& in = input(static_cast<int>(state.range(0)));
  auto pipe = make_cpu_pipeline();
  ImageU8 out(in.rgb.cols, in.rgb.rows, 3);
  ImageF refined(in.rgb.cols, in.rgb.rows);
  const Params p = params();
  if (!pipe->configure(in.rgb.cols, in.rgb.rows)) state.SkipWithError("configure");
  FrameTimings t;
  // One frame first: buffers reach their size (the per-frame path then never allocates).
  if (!pipe->process({view(in.rgb), in.disparity.cview()}, p, {out.view(), refined.view()}, &t))
    state.SkipWithError("process");
  for (auto _ : state) {
    const Status s = pipe->process({view(in.rgb), in.disparity.cview()}, p, {out.view(), refined.view()}, &t);
    if (!s) state.SkipWithError(s.message().c_str());
  }
  set_counters(state, in);
  for (int i = 0; i < t.count; ++i) state.counters[std::string("ms_") + t.stages[i].name] = t.stages[i].ms;
}

void BM_ToLab(benchmark::State& state) {
  const Input& in = input(static_cast<int>(state.range(0)));
  cpu::LabPlanes lab;
  for (auto _ : state) cpu::srgb8_to_lab(view(in.rgb), lab);
  set_counters(state, in);
}

struct Decomposed {
  cpu::LabPlanes lab;
  ImageF disparity;
  cpu::Decomposition dec;
};
Decomposed& decomposed(int mpix_x10) {
  static std::map<int, std::unique_ptr<Decomposed>> cache;
  auto& slot = cache[mpix_x10];
  if (!slot) {
    slot = std::make_unique<Decomposed>();
    const Input& in = input(mpix_x10);
    cpu::srgb8_to_lab(view(in.rgb), slot->lab);
    cpu::sanitize_disparity(in.disparity.cview(), slot->disparity);
    cpu::decompose(slot->lab, slot->disparity, params(), slot->dec);
  }
  return *slot;
}

void BM_EaawJointDecomposition(benchmark::State& state) {
  Decomposed& d = decomposed(static_cast<int>(state.range(0)));
  const Params p = params();
  cpu::LabPlanes img[2];
  ImageF disp[2];
  for (int i = 0; i < 2; ++i) {
    img[i].resize(d.lab.width(), d.lab.height());
    disp[i].resize(d.lab.width(), d.lab.height());
  }
  for (auto _ : state) {
    const cpu::LabPlanes* c = &d.lab;
    const ImageF* dd = &d.disparity;
    for (int i = 0; i < p.levels; ++i) {
      cpu::joint_level(*c, *dd, i, p.sigma_image, p.sigma_disparity, p.epsilon, img[i & 1], disp[i & 1]);
      c = &img[i & 1];
      dd = &disp[i & 1];
    }
  }
  set_counters(state, input(static_cast<int>(state.range(0))));
}

void BM_UnweightedImageDecomposition(benchmark::State& state) {
  Decomposed& d = decomposed(static_cast<int>(state.range(0)));
  ImageF a(d.lab.width(), d.lab.height()), b(d.lab.width(), d.lab.height()), tmp(d.lab.width(), d.lab.height());
  for (auto _ : state)
    for (int c = 0; c < 3; ++c) {
      const ImageF* src = &d.lab.plane(c);
      for (int i = 0; i < 5; ++i) {
        ImageF& dst = (i & 1) ? b : a;
        cpu::unweighted_level(*src, i, dst, tmp);
        src = &dst;
      }
    }
  set_counters(state, input(static_cast<int>(state.range(0))));
}

void BM_UnweightedDisparityDecomposition(benchmark::State& state) {
  Decomposed& d = decomposed(static_cast<int>(state.range(0)));
  ImageF a(d.lab.width(), d.lab.height()), b(d.lab.width(), d.lab.height());
  for (auto _ : state) {
    const ImageF* src = &d.dec.D_c;
    for (int i = 0; i < 5; ++i) {
      ImageF& dst = (i & 1) ? b : a;
      cpu::unweighted_level_masked(*src, i, dst);
      src = &dst;
    }
  }
  set_counters(state, input(static_cast<int>(state.range(0))));
}

void BM_Recompose(benchmark::State& state) {
  Decomposed& d = decomposed(static_cast<int>(state.range(0)));
  const Params p = params();
  cpu::LabPlanes out;
  out.resize(d.lab.width(), d.lab.height());
  for (auto _ : state) cpu::recompose(d.lab, d.dec, p, out);
  set_counters(state, input(static_cast<int>(state.range(0))));
}

void BM_LabToSrgb(benchmark::State& state) {
  Decomposed& d = decomposed(static_cast<int>(state.range(0)));
  ImageU8 out(d.lab.width(), d.lab.height(), 3);
  for (auto _ : state) cpu::lab_to_srgb8(d.lab, out.view());
  set_counters(state, input(static_cast<int>(state.range(0))));
}

// The anchor: OpenCV's bilateral filter, d = 9, on the same 8-bit image.
void BM_OpenCvBilateralFilter_d9(benchmark::State& state) {
  const Input& in = input(static_cast<int>(state.range(0)));
  cv::Mat out;
  for (auto _ : state) cv::bilateralFilter(in.rgb, out, 9, 75, 75);
  set_counters(state, in);
}

#define DEPTHCUE_SIZES ->Arg(5)->Arg(10)->Arg(20)->Unit(benchmark::kMillisecond)->UseRealTime()
BENCHMARK(BM_OpenCvBilateralFilter_d9) DEPTHCUE_SIZES;
BENCHMARK(BM_Pipeline) DEPTHCUE_SIZES;
BENCHMARK(BM_ToLab) DEPTHCUE_SIZES;
BENCHMARK(BM_EaawJointDecomposition) DEPTHCUE_SIZES;
BENCHMARK(BM_UnweightedImageDecomposition) DEPTHCUE_SIZES;
BENCHMARK(BM_UnweightedDisparityDecomposition) DEPTHCUE_SIZES;
BENCHMARK(BM_Recompose) DEPTHCUE_SIZES;
BENCHMARK(BM_LabToSrgb) DEPTHCUE_SIZES;

}  // namespace

// OpenCV's thread pool follows OMP_NUM_THREADS too, so that the anchor and the
// pipeline always run on the same number of threads.
int main(int argc, char** argv) {
  if (const char* n = std::getenv("OMP_NUM_THREADS")) cv::setNumThreads(std::atoi(n));
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
