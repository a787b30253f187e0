// The GPU-resident frame path (cuda/camera) held to the host path on the same
// frames: the GPU remap to the reference remap and our SGM to the scalar
// reference SGM (both bit-exact), the depth cues to the CPU reference pipeline
// within the end-to-end tolerances of tolerances.h; a second frame allocates
// nothing on host or device; an injected fault is a Status, and a reset device
// runs the path again. Every test skips itself where no GPU is usable.
#include <cuda_runtime_api.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>

#include "depthcue/cuda/camera/gpu_frame_path.h"
#include "depthcue/pipeline.h"
#include "depthcue/stereo/rectification.h"
#include "depthcue/stereo/stereo_matcher.h"
#include "tolerances.h"

#include "../common/count_allocations.h"  // this binary counts its allocations

namespace depthcue::cuda::camera {
namespace {

using stereo::RectificationMaps;

#define REQUIRE_GPU()                                                        \
  do {                                                                       \
    if (Status p = GpuFramePath::probe(); !p)                                \
      GTEST_SKIP() << "no usable GPU, GPU frame path test skipped: " << p.message(); \
  } while (0)

constexpr int kW = 320, kH = 200, kDisparity = 64;

// A textured scene: a far plane (disparity 6) with a near box (disparity 22) in
// front, both views of one random texture, plus a raw-camera warp that the maps
// undo only approximately (they are just some smooth maps: what is tested is that
// both paths apply the same ones).
struct Scene {
  ImageU8 left{kW, kH, 3}, right{kW, kH, 3};
  RectificationMaps maps;
  Scene() {
    std::mt19937 rng(7);
    const int tw = kW + 64;
    std::vector<std::uint8_t> tex(static_cast<std::size_t>(tw) * kH * 3);
    for (auto& v : tex) v = static_cast<std::uint8_t>(rng() & 0xFF);
    auto texel = [&](int x, int y, int c) { return tex[(static_cast<std::size_t>(y) * tw + x) * 3 + c]; };
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        const bool near = x > 120 && x < 220 && y > 60 && y < 150;
        const int d = near ? 22 : 6;
        for (int c = 0; c < 3; ++c) {
          left.at(x, y, c) = texel(x + 32, y, c);
          right.at(x, y, c) = texel(x + 32 + d, y, c);
        }
      }
    maps.width = kW;
    maps.height = kH;
    for (ImageF* m : {&maps.left_x, &maps.left_y, &maps.right_x, &maps.right_y}) m->resize(kW, kH, 1);
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        maps.left_x.at(x, y) = x + 0.3f * std::sin(y / 23.0f) + 0.25f;
        maps.left_y.at(x, y) = y + 0.4f + 0.002f * (x - kW / 2);
        maps.right_x.at(x, y) = x - 0.2f * std::cos(y / 17.0f) + 0.125f;
        maps.right_y.at(x, y) = y + 0.4f - 0.002f * (x - kW / 2);
      }
    maps.focal_length_px = 300;
    maps.baseline_m = 0.12;
  }
};

Params test_params() {
  Params p;
  p.camera.focal_length_px = 300;
  p.camera.baseline_m = 0.12f;
  p.camera.calibrated = true;
  p.focus_mode = FocusMode::kDisparity;
  p.focus_disparity_px = 22;
  return p;
}

stereo::SgmParams sgm() {
  stereo::SgmParams p;
  p.num_disparities = kDisparity;
  return p;
}

// The host path on the same frame: reference remap, reference SGM, CPU pipeline.
struct HostResult {
  stereo::StereoBuffer rect_left, rect_right;
  ImageF matched, refined{kW, kH, 1};
  ImageU8 enhanced{kW, kH, 3};
};
void host_path(const Scene& s, const Params& params, HostResult* r) {
  ASSERT_TRUE(stereo::remap_reference(stereo::StereoImage::from(s.left.cview()), s.maps.left_x, s.maps.left_y,
                                      &r->rect_left));
  ASSERT_TRUE(stereo::remap_reference(stereo::StereoImage::from(s.right.cview()), s.maps.right_x, s.maps.right_y,
                                      &r->rect_right));
  Status st;
  auto m = stereo::make_reference_matcher(sgm(), &st);
  ASSERT_TRUE(m) << st.to_string();
  ASSERT_TRUE(m->compute(r->rect_left.view(), r->rect_right.view(), &r->matched));
  auto cpu = make_cpu_pipeline();
  ASSERT_TRUE(cpu->configure(kW, kH));
  FrameInput in{r->rect_left.u8.cview(), r->matched.cview()};
  FrameOutput out{r->enhanced.view(), r->refined.view()};
  ASSERT_TRUE(cpu->process(in, params, out, nullptr));
}

struct GpuResult {
  ImageU8 enhanced{kW, kH, 3}, rectified_left{kW, kH, 3};
  ImageF refined{kW, kH, 1}, matched{kW, kH, 1};
  GpuFrameOutput views() {
    return {enhanced.view(), rectified_left.view(), refined.view(), matched.view()};
  }
};

void expect_bytes_close(const ImageU8& a, const ImageU8& b, const char* what) {
  long long off = 0, n = 0;
  int worst = 0;
  for (int y = 0; y < kH; ++y)
    for (int i = 0; i < kW * 3; ++i) {
      const int d = std::abs(int(a.row(y)[i]) - int(b.row(y)[i]));
      worst = std::max(worst, d);
      off += d > test::kMaxByteDiff;
      ++n;
    }
  EXPECT_LE(double(off) / double(n), test::kE2eByteOutlierShare)
      << what << ": " << off << " of " << n << " values off by more than " << test::kMaxByteDiff
      << " (worst " << worst << ")";
}

TEST(GpuFramePath, MatchesTheHostPathStageByStage) {
  REQUIRE_GPU();
  const Scene s;
  const Params params = test_params();
  HostResult h;
  host_path(s, params, &h);
  Status st;
  auto path = GpuFramePath::create(&st);
  ASSERT_TRUE(path) << st.to_string();
  ASSERT_TRUE(path->configure(kW, kH, sgm(), &s.maps));
  GpuResult g;
  GpuFrameTimes t;
  ASSERT_TRUE(path->process({s.left.cview(), s.right.cview(), {}}, DisparityMode::kMatcher, params, g.views(), &t));
  // Rectification: the reference remap's bits.
  long long rect_diff = 0;
  for (int y = 0; y < kH; ++y)
    for (int i = 0; i < kW * 3; ++i) rect_diff += g.rectified_left.row(y)[i] != h.rect_left.u8.row(y)[i];
  EXPECT_EQ(0, rect_diff) << "rectified left values differing from remap_reference";
  // SGM: the reference's bits.
  long long sgm_diff = 0, valid = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const float a = g.matched.at(x, y), b = h.matched.at(x, y);
      sgm_diff += !(a == b || (a < 0 && b < 0));
      valid += b >= 0;
    }
  EXPECT_EQ(0, sgm_diff) << "SGM values differing from the reference SGM";
  EXPECT_GT(valid, kW * kH / 2) << "the scene should match over most of the frame";
  // Depth cues: the CPU reference within the end-to-end tolerances.
  expect_bytes_close(g.enhanced, h.enhanced, "enhanced");
  long long far = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const float a = g.refined.at(x, y), b = h.refined.at(x, y);
      far += !(std::fabs(a - b) <= test::kE2eDisparityPx || (a < 0 && b < 0));
    }
  EXPECT_LE(double(far) / (kW * kH), test::kE2eDisparityOutlierShare) << far << " refined values differ";
  EXPECT_GT(t.total_ms, 0.0f);
  EXPECT_GE(t.total_ms + 1e-3f, t.stereo_ms + t.cues_ms);
}

TEST(GpuFramePath, GivenDisparityAndRectifiedSource) {
  REQUIRE_GPU();
  const Scene s;
  const Params params = test_params();
  ImageF given(kW, kH, 1);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) given.at(x, y) = (x * 7 + y) % 31 == 0 ? -1.0f : 5.0f + 20.0f * x / kW;
  Status st;
  auto path = GpuFramePath::create(&st);
  ASSERT_TRUE(path) << st.to_string();
  ASSERT_TRUE(path->configure(kW, kH, sgm(), nullptr));  // a rectified source: no maps
  GpuResult g;
  GpuFrameOutput o = g.views();
  o.matched = {};
  ASSERT_TRUE(path->process({s.left.cview(), {}, given.cview()}, DisparityMode::kGiven, params, o, nullptr));
  ImageU8 cpu_out(kW, kH, 3);
  ImageF cpu_refined(kW, kH, 1);
  auto cpu = make_cpu_pipeline();
  ASSERT_TRUE(cpu->configure(kW, kH));
  ASSERT_TRUE(cpu->process({s.left.cview(), given.cview()}, params, {cpu_out.view(), cpu_refined.view()}, nullptr));
  expect_bytes_close(g.enhanced, cpu_out, "enhanced from the given disparity");
  // Without maps the "rectified" left image is the input itself.
  for (int y = 0; y < kH; ++y) ASSERT_EQ(0, std::memcmp(g.rectified_left.row(y), s.left.row(y), kW * 3)) << y;
  // Asking for the matcher's map without the matcher is refused, naming it.
  Status bad = path->process({s.left.cview(), {}, given.cview()}, DisparityMode::kGiven, params, g.views(), nullptr);
  EXPECT_EQ(StatusCode::kInvalidArgument, bad.code());
  EXPECT_NE(std::string::npos, bad.message().find("matched")) << bad.message();
  // A frame of the wrong size is refused before anything runs.
  ImageU8 small(kW / 2, kH, 3);
  bad = path->process({small.cview(), {}, {}}, DisparityMode::kNone, params, o, nullptr);
  EXPECT_EQ(StatusCode::kInvalidArgument, bad.code()) << bad.message();
}

TEST(GpuFramePath, ASecondFrameAllocatesNothing) {
  REQUIRE_GPU();
  const Scene s;
  const Params params = test_params();
  Status st;
  auto path = GpuFramePath::create(&st);
  ASSERT_TRUE(path) << st.to_string();
  ASSERT_TRUE(path->configure(kW, kH, sgm(), &s.maps));
  GpuResult g;
  for (const ImageU8* img : {&s.left, &s.right, static_cast<const ImageU8*>(&g.enhanced),
                             static_cast<const ImageU8*>(&g.rectified_left)})
    ASSERT_TRUE(path->register_host(img->data(), static_cast<std::size_t>(img->stride()) * kH));
  ASSERT_TRUE(path->process({s.left.cview(), s.right.cview(), {}}, DisparityMode::kMatcher, params, g.views(), nullptr));
  std::size_t free_before = 0, total = 0;
  ASSERT_EQ(cudaSuccess, cudaMemGetInfo(&free_before, &total));
  const long long host_before = depthcue::testing::allocations();
  GpuFrameTimes t;
  ASSERT_TRUE(path->process({s.left.cview(), s.right.cview(), {}}, DisparityMode::kMatcher, params, g.views(), &t));
  const long long host_after = depthcue::testing::allocations();
  std::size_t free_after = 0;
  ASSERT_EQ(cudaSuccess, cudaMemGetInfo(&free_after, &total));
  EXPECT_EQ(host_before, host_after) << "host allocations in the second frame";
  EXPECT_EQ(free_before, free_after) << "device memory allocated in the second frame";
}

// Last in this file: it resets the device, which ends every CUDA object of the process.
TEST(GpuFramePath, AnInjectedFaultIsAStatusAndAResetDeviceRunsAgain) {
  REQUIRE_GPU();
  const Scene s;
  const Params params = test_params();
  GpuResult before, after;
  {
    Status st;
    auto path = GpuFramePath::create(&st);
    ASSERT_TRUE(path) << st.to_string();
    ASSERT_TRUE(path->configure(kW, kH, sgm(), &s.maps));
    ASSERT_TRUE(path->process({s.left.cview(), s.right.cview(), {}}, DisparityMode::kMatcher, params, before.views(),
                              nullptr));
    path->inject_fault();
    Status f = path->process({s.left.cview(), s.right.cview(), {}}, DisparityMode::kMatcher, params, after.views(),
                             nullptr);
    EXPECT_EQ(StatusCode::kInternal, f.code()) << f.to_string();
    EXPECT_NE(std::string::npos, f.message().find("GPU frame path")) << f.message();
  }
  ASSERT_TRUE(GpuFramePath::reset_device());
  Status st;
  auto path = GpuFramePath::create(&st);
  if (!path && st.message().find("busy or unavailable") != std::string::npos)
    // Some sandboxed GPU machines (driver 580) give a process cudaErrorDevicesUnavailable
    // for every new context after a sticky fault and cudaDeviceReset(), a bare CUDA
    // program too; only a new process gets the GPU back there.
    GTEST_SKIP() << "this machine gives a faulted process no new CUDA context (" << st.message()
                 << "): recovery needs a new process here";
  ASSERT_TRUE(path) << st.to_string();
  ASSERT_TRUE(path->configure(kW, kH, sgm(), &s.maps));
  ASSERT_TRUE(path->process({s.left.cview(), s.right.cview(), {}}, DisparityMode::kMatcher, params, after.views(),
                            nullptr));
  for (int y = 0; y < kH; ++y) ASSERT_EQ(0, std::memcmp(before.enhanced.row(y), after.enhanced.row(y), kW * 3)) << y;
}

}  // namespace
}  // namespace depthcue::cuda::camera
