// Benchmark of the synthetic street scene: one stereo frame (left, right, left-view
// ground truth) at 1080p and 720p, with and without the static-background reuse, the
// cost of a new scene (textures + the static street), and an anchor: copying a
// frame's worth of bytes, the least any frame source pays.
//
//   depthcue_bench_sim --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//
// Times are wall clock (UseRealTime: the renderer runs on OpenMP threads); the
// "cpu_ms" counter is the CPU time of the whole process per frame, all threads (it
// includes OpenMP's spin-waiting, so on a loaded machine it overstates the work: the
// OneThread variants measure the CPU cost of a frame without it).
#include <benchmark/benchmark.h>
#include <time.h>

#include <cstring>
#include <vector>

#include "depthcue/sim/street_scene.h"

namespace {

using depthcue::sim::StereoFrame;
using depthcue::sim::StreetScene;
using depthcue::sim::StreetSceneConfig;

double process_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}

StreetSceneConfig config(int w, int h, bool reuse) {
  StreetSceneConfig c;
  c.width = w;
  c.height = h;
  c.reuse_static_background = reuse;
  return c;
}

void frames(benchmark::State& state, const StreetSceneConfig& c) {
  const StreetScene scene(c);
  scene.prepare();
  StereoFrame f;
  scene.render(0, f);
  std::int64_t index = 1;
  const double cpu0 = process_cpu_ms();
  for (auto _ : state) {
    scene.render(index, f);
    index += 7;  // a new ball position every frame
    benchmark::DoNotOptimize(f.left.data());
  }
  state.counters["cpu_ms"] =
      benchmark::Counter((process_cpu_ms() - cpu0) / static_cast<double>(state.iterations()));
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_Frame1080p(benchmark::State& s) { frames(s, config(1920, 1080, true)); }
/// One render thread: its time is the CPU cost of a frame (no OpenMP spin-waiting in it).
void BM_Frame1080pOneThread(benchmark::State& s) {
  StreetSceneConfig c = config(1920, 1080, true);
  c.threads = 1;
  frames(s, c);
}
void BM_Frame1080pFullRenderOneThread(benchmark::State& s) {
  StreetSceneConfig c = config(1920, 1080, false);
  c.threads = 1;
  frames(s, c);
}
void BM_Frame1080pNoiseOneThread(benchmark::State& s) {
  StreetSceneConfig c = config(1920, 1080, true);
  c.threads = 1;
  c.noise_stddev = 2.0f;
  frames(s, c);
}
void BM_Frame1080pNoise(benchmark::State& s) {
  StreetSceneConfig c = config(1920, 1080, true);
  c.noise_stddev = 2.0f;
  frames(s, c);
}
void BM_Frame1080pFullRender(benchmark::State& s) { frames(s, config(1920, 1080, false)); }
void BM_Frame720p(benchmark::State& s) { frames(s, config(1280, 720, true)); }
void BM_Frame720pFullRender(benchmark::State& s) { frames(s, config(1280, 720, false)); }

/// A new scene with a new seed (textures made, not shared) and its static street.
void BM_NewScene1080p(benchmark::State& state) {
  std::uint64_t seed = 1000;
  for (auto _ : state) {
    StreetSceneConfig c = config(1920, 1080, true);
    c.seed = seed++;
    const StreetScene scene(c);
    scene.prepare();
    benchmark::DoNotOptimize(&scene);
  }
}

/// Anchor: memcpy of one frame's bytes (two RGB images and a float GT map).
void BM_CopyFrame1080p(benchmark::State& state) {
  const std::size_t bytes = 1920u * 1080u * (3 + 3 + 4);
  std::vector<unsigned char> src(bytes, 1), dst(bytes);
  for (auto _ : state) {
    std::memcpy(dst.data(), src.data(), bytes);
    benchmark::DoNotOptimize(dst.data());
    benchmark::ClobberMemory();
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(bytes) * state.iterations());
}

BENCHMARK(BM_CopyFrame1080p)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Frame1080p)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Frame1080pOneThread)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Frame1080pNoiseOneThread)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Frame1080pFullRenderOneThread)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_Frame1080pNoise)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Frame720p)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Frame1080pFullRender)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_Frame720pFullRender)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);
BENCHMARK(BM_NewScene1080p)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
