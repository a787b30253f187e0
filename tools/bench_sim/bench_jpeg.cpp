// Benchmark of the JPEG codec (sdk/codec, libjpeg-turbo's TurboJPEG API) at 2 MPix
// (1920 x 1080) on a frame of the synthetic street (photo-like content), quality 90,
// 4:2:0; and an anchor: OpenCV's cv::imencode / cv::imdecode of the same image and
// quality (OpenCV 4.6 links the same libjpeg-turbo through its libjpeg API, and
// converts BGR itself).
//
//   depthcue_bench_jpeg --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <vector>

#include "depthcue/codec/jpeg.h"
#include "depthcue/sim/street_scene.h"

#ifdef DEPTHCUE_BENCH_WITH_OPENCV
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#endif

namespace {

using namespace depthcue;

const sim::StereoFrame& street_frame() {
  static const sim::StereoFrame f = [] {
    sim::StreetSceneConfig c;
    c.width = 1920;
    c.height = 1080;
    sim::StereoFrame fr;
    sim::StreetScene(c).render(150, fr);
    return fr;
  }();
  return f;
}

ImageU8 grey_of(const ImageU8& rgb) {
  ImageU8 g(rgb.width(), rgb.height(), 1);
  for (int y = 0; y < rgb.height(); ++y)
    for (int x = 0; x < rgb.width(); ++x)
      g.at(x, y) = static_cast<std::uint8_t>(
          (77 * rgb.at(x, y, 0) + 150 * rgb.at(x, y, 1) + 29 * rgb.at(x, y, 2) + 128) >> 8);
  return g;
}

void encode(benchmark::State& state, const ImageU8& img) {
  codec::JpegEncoder enc;
  std::vector<std::uint8_t> out;
  for (auto _ : state) {
    if (!enc.encode(img.view(), 90, out).is_ok()) state.SkipWithError("encode failed");
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["bytes"] = static_cast<double>(out.size());
  state.counters["MPix/s"] = benchmark::Counter(static_cast<double>(img.width()) * img.height() * 1e-6 *
                                                    static_cast<double>(state.iterations()),
                                                benchmark::Counter::kIsRate);
}

void decode(benchmark::State& state, const ImageU8& img) {
  codec::JpegEncoder enc;
  codec::JpegDecoder dec;
  std::vector<std::uint8_t> jpeg;
  if (!enc.encode(img.view(), 90, jpeg).is_ok()) {
    state.SkipWithError("encode failed");
    return;
  }
  ImageU8 out;
  for (auto _ : state) {
    if (!dec.decode(jpeg.data(), jpeg.size(), img.channels(), out).is_ok()) state.SkipWithError("decode failed");
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["MPix/s"] = benchmark::Counter(static_cast<double>(img.width()) * img.height() * 1e-6 *
                                                    static_cast<double>(state.iterations()),
                                                benchmark::Counter::kIsRate);
}

void BM_EncodeRgb2MPix(benchmark::State& s) { encode(s, street_frame().left); }
void BM_DecodeRgb2MPix(benchmark::State& s) { decode(s, street_frame().left); }
void BM_EncodeGrey2MPix(benchmark::State& s) {
  static const ImageU8 g = grey_of(street_frame().left);
  encode(s, g);
}
void BM_DecodeGrey2MPix(benchmark::State& s) {
  static const ImageU8 g = grey_of(street_frame().left);
  decode(s, g);
}
BENCHMARK(BM_EncodeRgb2MPix)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DecodeRgb2MPix)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EncodeGrey2MPix)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DecodeGrey2MPix)->Unit(benchmark::kMillisecond);

#ifdef DEPTHCUE_BENCH_WITH_OPENCV
cv::Mat bgr_of(const ImageU8& rgb) {
  cv::Mat m(rgb.height(), rgb.width(), CV_8UC3, const_cast<std::uint8_t*>(rgb.data()),
            static_cast<std::size_t>(rgb.stride()));
  cv::Mat bgr;
  cv::cvtColor(m, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}
void BM_AnchorOpenCvEncodeRgb2MPix(benchmark::State& state) {
  const cv::Mat bgr = bgr_of(street_frame().left);
  std::vector<uchar> out;
  const std::vector<int> params{cv::IMWRITE_JPEG_QUALITY, 90};
  for (auto _ : state) {
    cv::imencode(".jpg", bgr, out, params);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["bytes"] = static_cast<double>(out.size());
}
void BM_AnchorOpenCvDecodeRgb2MPix(benchmark::State& state) {
  const cv::Mat bgr = bgr_of(street_frame().left);
  std::vector<uchar> jpeg;
  cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, 90});
  cv::Mat out;
  for (auto _ : state) {
    out = cv::imdecode(jpeg, cv::IMREAD_COLOR);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_AnchorOpenCvEncodeRgb2MPix)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AnchorOpenCvDecodeRgb2MPix)->Unit(benchmark::kMillisecond);
#endif

}  // namespace

BENCHMARK_MAIN();
