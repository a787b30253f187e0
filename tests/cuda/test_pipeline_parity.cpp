// The CUDA backend end to end, through the DepthCuePipeline interface, against the
// CPU backend: every effect combination, 1 to 8 levels, odd and tiny sizes with
// pitch != width, many and all disparities missing, real Middlebury scenes,
// parameter changes between frames (graph updates). Every GPU output is written
// twice over two different poisons and must come out the same both times (every
// pixel written) with the row padding untouched.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "depthcue/backends.h"
#include "depthcue/cpu_reference.h"
#include "depthcue/cuda/cuda_pipeline.h"
#include "depthcue/cuda/gpu_depth_cue.h"
#include "depthcue/io/pfm.h"
#include "depthcue/io/pnm.h"
#include "gpu_test_util.h"
#include "tolerances.h"

namespace depthcue::cuda::test {
namespace {

struct E2e {
  ByteDiff rgb;
  PlaneDiff disparity;
};

class CudaPipelineParity : public ::testing::Test {
 protected:
  void SetUp() override {
    DC_REQUIRE_GPU();
    Status why;
    gpu_ = make_cuda_pipeline(&why);
    ASSERT_TRUE(gpu_) << why.to_string();
    cpu_ = make_cpu_pipeline();
  }

  // Runs both backends on one frame (host views with padded rows) and checks the
  // GPU's outputs for completeness; returns the differences.
  E2e run(const ImageU8& rgb, const ImageF& disparity, const Params& p) {
    const int w = rgb.width(), h = rgb.height();
    ImageU8 in_rgb = padded_copy(rgb, 3, std::uint8_t{7});
    ImageF in_disp = padded_copy(disparity, 2, 123.0f);
    const FrameInput in{crop_view(in_rgb, w, h), crop_view(in_disp, w, h)};

    ImageU8 ref(w, h, 3);
    ImageF ref_d(w, h);
    EXPECT_TRUE(cpu_->process(in, p, {ref.view(), ref_d.view()}, nullptr));

    ImageU8 out[2] = {ImageU8(w + 4, h, 3), ImageU8(w + 4, h, 3)};
    ImageF out_d[2] = {ImageF(w + 4, h), ImageF(w + 4, h)};
    const std::uint8_t poison[2] = {0x00, 0xFF};
    for (int k = 0; k < 2; ++k) {
      out[k].fill(poison[k]);
      out_d[k].fill(k == 0 ? NAN : -12345.0f);
      FrameTimings t;
      const Status s = gpu_->process(in, p, {crop_view(out[k], w, h), crop_view(out_d[k], w, h)}, &t);
      EXPECT_TRUE(s) << s.to_string();
    }
    // Every pixel written (both poisons gone, same result), padding untouched.
    const ByteDiff same = compare_bytes(crop_view(out[0], w, h), crop_view(out[1], w, h));
    EXPECT_EQ(same.equal, 3LL * w * h) << "an output pixel kept its poison: " << same.to_string();
    EXPECT_EQ(compare_planes(crop_view_copy(out_d[0], w, h), crop_view_copy(out_d[1], w, h), 0.0).over, 0)
        << "a refined-disparity pixel kept its poison";
    long long pad = 0;
    for (int y = 0; y < h; ++y) {
      for (int x = 3 * w; x < 3 * (w + 4); ++x) pad += out[0].row(y)[x] != 0x00;
      for (int x = w; x < w + 4; ++x) pad += !std::isnan(out_d[0].at(x, y));
    }
    EXPECT_EQ(pad, 0) << "the GPU wrote outside the rows";

    E2e r;
    r.rgb = compare_bytes(ref.cview(), crop_view(out[0], w, h));
    r.disparity = compare_planes(ref_d, crop_view_copy(out_d[0], w, h), kE2eDisparityPx);
    return r;
  }

  static ImageF crop_view_copy(ImageF& img, int w, int h) {
    return ImageF::copy_of(ImageView<const float>(crop_view(img, w, h)));
  }

  // The end-to-end tolerance (tolerances.h).
  static void expect_parity(const E2e& r, int w, int h, const std::string& what) {
    const double n = static_cast<double>(w) * h;
    EXPECT_LE(r.disparity.over, 2 + kE2eDisparityOutlierShare * n) << what << ": refined disparity "
                                                                    << r.disparity.to_string();
    EXPECT_LE(r.rgb.more, 3 + kE2eByteOutlierShare * 3 * n) << what << ": rgb " << r.rgb.to_string();
    EXPECT_LE(r.rgb.off_by_one, 3 + kMaxOffByOneShare * 3 * n) << what << ": rgb " << r.rgb.to_string();
    std::printf("[ measured ] %s: rgb %s; disparity %s\n", what.c_str(), r.rgb.to_string().c_str(),
                r.disparity.to_string().c_str());
  }

  std::unique_ptr<DepthCuePipeline> gpu_, cpu_;
};

Params scene_params() {
  Params p;
  p.focus_mode = FocusMode::kDisparity;
  p.focus_disparity_px = 30.0f;
  p.aperture_mm = 40.0f;
  return p;
}

TEST_F(CudaPipelineParity, EveryEffectCombination) {
  const int w = 631, h = 479;
  const ImageU8 rgb = pattern_rgb(w, h, 1);
  const ImageF d = layered_disparity(w, h, 1, 0.3f);
  Params p = scene_params();
  for (int mask = 0; mask < 16; ++mask) {
    p.effects = {(mask & 1) != 0, (mask & 2) != 0, (mask & 4) != 0, (mask & 8) != 0};
    expect_parity(run(rgb, d, p), w, h, "effects " + std::to_string(mask));
  }
}

TEST_F(CudaPipelineParity, OneToEightLevels) {
  const int w = 631, h = 479;
  const ImageU8 rgb = pattern_rgb(w, h, 2);
  const ImageF d = layered_disparity(w, h, 2, 0.2f);
  Params p = scene_params();
  for (int n = 1; n <= kMaxLevels; ++n) {
    p.levels = n;
    expect_parity(run(rgb, d, p), w, h, "levels " + std::to_string(n));
  }
}

TEST_F(CudaPipelineParity, UniformNoise) {
  const int w = 400, h = 301;
  Params p = scene_params();
  expect_parity(run(noise_rgb(w, h, 3), layered_disparity(w, h, 3, 0.3f), p), w, h, "noise");
}

TEST_F(CudaPipelineParity, ManyAndAllMissingDisparities) {
  const int w = 631, h = 479;
  const ImageU8 rgb = pattern_rgb(w, h, 4);
  const Params p = scene_params();
  expect_parity(run(rgb, layered_disparity(w, h, 4, 0.9f), p), w, h, "90% missing");
  expect_parity(run(rgb, layered_disparity(w, h, 4, 0.995f, false), p), w, h, "99.5% missing");
  const E2e all = run(rgb, all_missing_disparity(w, h), p);
  // Nothing to fill from: D_c stays missing everywhere, exactly, on both.
  EXPECT_EQ(all.disparity.over, 0) << all.disparity.to_string();
  expect_parity(all, w, h, "all missing");
}

TEST_F(CudaPipelineParity, OddAndTinySizes) {
  const Params p = scene_params();
  for (auto [w, h] : std::initializer_list<std::pair<int, int>>{{1, 1}, {2, 3}, {3, 2}, {17, 9}, {5, 700}, {700, 5}, {33, 65}}) {
    expect_parity(run(pattern_rgb(w, h, 5), layered_disparity(w, h, 5, 0.3f), p), w, h,
                  std::to_string(w) + "x" + std::to_string(h));
  }
}

TEST_F(CudaPipelineParity, RealMiddleburyScenes) {
  for (const char* scene : {"cones", "teddy"}) {
    const std::string dir = std::string(DEPTHCUE_SOURCE_DIR) + "/tests/cuda/data/" + scene;
    io::PnmImage pnm;
    ASSERT_TRUE(io::read_pnm(dir + "/left.ppm", &pnm)) << dir;
    ASSERT_EQ(pnm.channels(), 3);
    ImageU8 rgb(pnm.pixels.width(), pnm.pixels.height(), 3);
    for (int y = 0; y < rgb.height(); ++y)
      for (int x = 0; x < rgb.width() * 3; ++x) rgb.row(y)[x] = static_cast<std::uint8_t>(pnm.pixels.row(y)[x]);
    ImageF d;
    ASSERT_TRUE(io::read_pfm(dir + "/disparity.pfm", &d)) << dir;
    Params p;
    p.focus_mode = FocusMode::kDisparity;
    p.focus_disparity_px = 35.0f;  // the middle of the scene (0..55 px)
    p.aperture_mm = 30.0f;
    expect_parity(run(rgb, d, p), rgb.width(), rgb.height(), scene);
    p.effects = {true, false, false, false};
    expect_parity(run(rgb, d, p), rgb.width(), rgb.height(), std::string(scene) + ", DOF only");
  }
}

TEST_F(CudaPipelineParity, ParameterChangesBetweenFramesTakeEffect) {
  // The graph is captured once and updated when parameters change; each frame must
  // match the CPU with its own parameters, also when the level count (the graph's
  // shape) changes and when it changes back.
  const int w = 320, h = 240;
  const ImageU8 rgb = pattern_rgb(w, h, 6);
  const ImageF d = layered_disparity(w, h, 6, 0.3f);
  Params p = scene_params();
  expect_parity(run(rgb, d, p), w, h, "frame 1");
  p.focus_disparity_px = 12.0f;
  expect_parity(run(rgb, d, p), w, h, "frame 2: focus moved");
  p.levels = 3;
  expect_parity(run(rgb, d, p), w, h, "frame 3: 3 levels");
  p.effects.local_contrast = false;
  p.rho = -4.0f;
  expect_parity(run(rgb, d, p), w, h, "frame 4: no local contrast, rho < 0");
  p = scene_params();
  expect_parity(run(rgb, d, p), w, h, "frame 5: back to frame 1");
}

TEST_F(CudaPipelineParity, BadParametersWriteNothing) {
  const int w = 64, h = 48;
  const ImageU8 rgb = pattern_rgb(w, h, 7);
  const ImageF d = layered_disparity(w, h, 7, 0.3f);
  ImageU8 out(w, h, 3);
  ImageF out_d(w, h);
  out.fill(0x5A);
  out_d.fill(77.0f);
  Params p;
  p.levels = 9;
  const Status s = gpu_->process({rgb.cview(), d.cview()}, p, {out.view(), out_d.view()}, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("levels"), std::string::npos) << s.message();
  p = Params{};
  p.sigma_image = -1.0f;
  EXPECT_EQ(gpu_->process({rgb.cview(), d.cview()}, p, {out.view(), out_d.view()}, nullptr).code(),
            StatusCode::kInvalidArgument);
  ImageU8 wrong(w + 1, h, 3);
  EXPECT_EQ(gpu_->process({rgb.cview(), d.cview()}, Params{}, {wrong.view(), out_d.view()}, nullptr).code(),
            StatusCode::kInvalidArgument);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      ASSERT_EQ(out.at(x, y, 1), 0x5A);
      ASSERT_EQ(out_d.at(x, y), 77.0f);
    }
}

TEST_F(CudaPipelineParity, TimingsNameEveryStage) {
  const int w = 96, h = 64;
  ImageU8 out(w, h, 3);
  FrameTimings t;
  ASSERT_TRUE(gpu_->process({pattern_rgb(w, h, 8).cview(), layered_disparity(w, h, 8, 0.3f).cview()}, Params{},
                            {out.view(), {}}, &t));
  const char* names[] = {"upload", "to_lab", "decompose", "unweighted_disparity", "recompose", "download"};
  ASSERT_EQ(t.count, 6);
  for (int i = 0; i < 6; ++i) {
    EXPECT_STREQ(t.stages[i].name, names[i]);
    EXPECT_TRUE(std::isfinite(t.stages[i].ms) && t.stages[i].ms >= 0.0) << names[i];
  }
}

// --- The device-memory API ----------------------------------------------------------

TEST(CudaGpuDepthCue, GraphAndPlainLaunchesAgreeBitwise) {
  DC_REQUIRE_GPU();
  Status why;
  auto gpu = GpuDepthCue::create(&why);
  ASSERT_TRUE(gpu) << why.to_string();
  const int w = 301, h = 203;
  ASSERT_TRUE(gpu->configure(w, h));
  const ImageU8 rgb = pattern_rgb(w, h, 9);
  const ImageF d = layered_disparity(w, h, 9, 0.3f);
  DeviceBuffer<std::uint8_t> d_rgb(rgb.stride() * h), d_out(rgb.stride() * h);
  DeviceBuffer<float> d_disp(d.stride() * h), d_ref(d.stride() * h);
  DC_CUDA_OK(cudaMemcpy(d_rgb.get(), rgb.data(), rgb.stride() * h, cudaMemcpyHostToDevice));
  DC_CUDA_OK(cudaMemcpy(d_disp.get(), d.data(), d.stride() * h * 4, cudaMemcpyHostToDevice));
  const FrameInput in{{d_rgb.get(), w, h, 3, rgb.stride()}, {d_disp.get(), w, h, 1, d.stride()}};
  const FrameOutput out{{d_out.get(), w, h, 3, rgb.stride()}, {d_ref.get(), w, h, 1, d.stride()}};
  cudaStream_t stream;
  DC_CUDA_OK(cudaStreamCreateWithFlags(&stream, cudaStreamNonBlocking));
  std::vector<std::uint8_t> bytes[2];
  std::vector<float> disp[2];
  for (int k = 0; k < 2; ++k) {
    gpu->set_graph_enabled(k == 0);
    d_out.poison(0x33);
    d_ref.poison(0xFF);
    for (int rep = 0; rep < 3; ++rep) ASSERT_TRUE(gpu->run(in, scene_params(), out, stream));
    DC_CUDA_OK(cudaStreamSynchronize(stream));
    StageTimes st;
    ASSERT_TRUE(gpu->stage_times(&st));
    EXPECT_GE(st.total_ms, 0.0f);
    bytes[k].resize(d_out.size());
    disp[k].resize(d_ref.size());
    DC_CUDA_OK(cudaMemcpy(bytes[k].data(), d_out.get(), bytes[k].size(), cudaMemcpyDeviceToHost));
    DC_CUDA_OK(cudaMemcpy(disp[k].data(), d_ref.get(), disp[k].size() * 4, cudaMemcpyDeviceToHost));
  }
  DC_CUDA_OK(cudaStreamDestroy(stream));
  EXPECT_TRUE(bytes[0] == bytes[1]) << "graph and plain launches differ (rgb)";
  EXPECT_EQ(std::memcmp(disp[0].data(), disp[1].data(), disp[0].size() * 4), 0)
      << "graph and plain launches differ (disparity)";
}

TEST(CudaGpuDepthCue, RunChecksItsArguments) {
  DC_REQUIRE_GPU();
  Status why;
  auto gpu = GpuDepthCue::create(&why);
  ASSERT_TRUE(gpu) << why.to_string();
  DeviceBuffer<std::uint8_t> rgb(16 * 8 * 3), out(16 * 8 * 3);
  DeviceBuffer<float> d(16 * 8);
  const FrameInput in{{rgb.get(), 16, 8, 3, 48}, {d.get(), 16, 8, 1, 16}};
  const FrameOutput o{{out.get(), 16, 8, 3, 48}, {}};
  EXPECT_EQ(gpu->run(in, Params{}, o, nullptr).code(), StatusCode::kFailedPrecondition);  // not configured
  ASSERT_TRUE(gpu->configure(16, 8));
  EXPECT_TRUE(gpu->run(in, Params{}, o, nullptr));
  ASSERT_TRUE(gpu->configure(17, 8));
  EXPECT_EQ(gpu->run(in, Params{}, o, nullptr).code(), StatusCode::kInvalidArgument);  // wrong size
  EXPECT_EQ(gpu->configure(0, 8).code(), StatusCode::kInvalidArgument);
  DC_CUDA_OK(cudaDeviceSynchronize());
}

// --- Backend choice --------------------------------------------------------------

TEST(CudaBackend, MakePipelineChoosesCudaWhereAGpuIs) {
  Status s;
  std::string note;
  auto p = make_pipeline(Backend::kCuda, &s, &note);
  std::string why;
  if (shared_gpu(&why) == nullptr) {
    // No GPU: cuda fails clearly, auto falls back to the CPU and says why.
    EXPECT_EQ(p, nullptr);
    EXPECT_EQ(s.code(), StatusCode::kUnavailable);
    EXPECT_FALSE(s.message().empty());
    auto a = make_pipeline(Backend::kAuto, &s, &note);
    ASSERT_TRUE(a);
    EXPECT_STREQ(a->name(), "cpu");
    EXPECT_NE(note.find("CPU"), std::string::npos) << note;
    return;
  }
  ASSERT_TRUE(p) << s.to_string();
  EXPECT_STREQ(p->name(), "cuda");
  auto a = make_pipeline(Backend::kAuto, &s, &note);
  ASSERT_TRUE(a);
  EXPECT_STREQ(a->name(), "cuda");
  EXPECT_TRUE(note.empty()) << note;
}

}  // namespace
}  // namespace depthcue::cuda::test
