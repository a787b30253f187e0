// Stage to_lab: 8-bit sRGB -> CIELAB planes and the sanitised disparity, one pass.
// The GPU twin of cpu::srgb8_to_lab + cpu::sanitize_disparity.
//
// Bytes per pixel: 3 (sRGB) + 4 (disparity) read, 12 (Lab) + 4 (D_0) written.
// The sRGB -> linear step is the CPU reference's 256-entry table (same values,
// computed on the host with px::srgb_to_linear), held in shared memory per block.
#include <cuda_runtime.h>

#include <atomic>
#include <string>

#include "cuda_check.h"
#include "depthcue/cuda/stages.h"
#include "depthcue/pixel_formulas.h"
#include "stage_common.h"

namespace depthcue::cuda {
namespace {

__device__ float g_srgb_linear[256];
std::atomic<bool> g_table_uploaded{false};

constexpr int kColorCols = 64;
constexpr int kColorRows = 4;

__global__ void __launch_bounds__(kColorCols * kColorRows)
    srgb8_to_lab_kernel(const std::uint8_t* __restrict__ rgb, std::ptrdiff_t rgb_stride,
                        const float* __restrict__ disp, std::ptrdiff_t disp_stride, int width,
                        int height, std::ptrdiff_t pitch, float* __restrict__ L,
                        float* __restrict__ A, float* __restrict__ B, float* __restrict__ D) {
  __shared__ float lut[256];
  const int t = threadIdx.y * kColorCols + threadIdx.x;
  for (int i = t; i < 256; i += kColorCols * kColorRows) lut[i] = g_srgb_linear[i];
  __syncthreads();
  const int x = blockIdx.x * kColorCols + threadIdx.x;
  const int y = blockIdx.y * kColorRows + threadIdx.y;
  if (x >= width || y >= height) return;
  const std::uint8_t* s = rgb + static_cast<std::ptrdiff_t>(y) * rgb_stride + 3 * x;
  const px::Lab c = px::linear_rgb_to_lab(lut[__ldg(s)], lut[__ldg(s + 1)], lut[__ldg(s + 2)]);
  const std::ptrdiff_t o = static_cast<std::ptrdiff_t>(y) * pitch + x;
  L[o] = c.L;
  A[o] = c.a;
  B[o] = c.b;
  const float d = __ldg(disp + static_cast<std::ptrdiff_t>(y) * disp_stride + x);
  D[o] = px::is_valid_disparity(d) ? d : px::kMissing;
}

}  // namespace

std::ptrdiff_t frame_pitch(int width) {
  return (static_cast<std::ptrdiff_t>(width) + 31) / 32 * 32;
}

Status upload_srgb_table() {
  float table[256];
  for (int i = 0; i < 256; ++i) table[i] = px::srgb_to_linear(static_cast<float>(i) * (1.0f / 255.0f));
  DC_CUDA_TRY(cudaMemcpyToSymbol(g_srgb_linear, table, sizeof table));
  g_table_uploaded.store(true);
  return Status::ok();
}

Status launch_srgb8_to_lab(ImageView<const std::uint8_t> rgb, ImageView<const float> disparity,
                           PlaneGeometry g, LabDevice lab, float* disparity_out, cudaStream_t stream) {
  constexpr const char* kStage = "srgb8_to_lab";
  if (Status s = detail::check_geometry(g, kStage); !s) return s;
  if (!g_table_uploaded.load())
    return {StatusCode::kFailedPrecondition, "srgb8_to_lab: upload_srgb_table() was not called"};
  if (rgb.empty() || rgb.channels != 3 || !rgb.same_size(g.width, g.height) ||
      rgb.stride < 3 * static_cast<std::ptrdiff_t>(g.width))
    return {StatusCode::kInvalidArgument, "srgb8_to_lab: input image must be " +
                                              std::to_string(g.width) + "x" +
                                              std::to_string(g.height) + "x3"};
  if (disparity.empty() || disparity.channels != 1 || !disparity.same_size(g.width, g.height) ||
      disparity.stride < g.width)
    return {StatusCode::kInvalidArgument, "srgb8_to_lab: disparity must be " +
                                              std::to_string(g.width) + "x" +
                                              std::to_string(g.height) + "x1"};
  if (lab.empty()) return detail::null_plane(kStage, "a Lab output plane");
  if (disparity_out == nullptr) return detail::null_plane(kStage, "the disparity output");
  const dim3 block(kColorCols, kColorRows);
  const dim3 grid((g.width + kColorCols - 1) / kColorCols, (g.height + kColorRows - 1) / kColorRows);
  srgb8_to_lab_kernel<<<grid, block, 0, stream>>>(rgb.data, rgb.stride, disparity.data,
                                                  disparity.stride, g.width, g.height, g.pitch,
                                                  lab.L, lab.a, lab.b, disparity_out);
  DC_CUDA_LAUNCHED("srgb8_to_lab_kernel", stream);
  return Status::ok();
}

}  // namespace depthcue::cuda
