// Stage to_lab: 8-bit sRGB -> CIELAB planes and the sanitised disparity, one pass.
// The GPU twin of cpu::srgb8_to_lab + cpu::sanitize_disparity.
//
// Bytes per pixel: 3 (sRGB) + 4 (disparity) read, 16 (L, a, b, D_0) written.
// The sRGB -> linear step is the CPU reference's 256-entry table (same values,
// computed on the host with px::srgb_to_linear), held in shared memory per block.
#include <cuda_runtime.h>

#include <atomic>
#include <string>

#include "depthcue/cuda/cuda_check.h"
#include "depthcue/cuda/host_emulation.h"
#include "depthcue/cuda/stages.h"
#include "depthcue/pixel_formulas.h"
#include "level_map.cuh"
#include "stage_common.h"

namespace depthcue::cuda {
namespace {

__device__ float g_srgb_linear[256];
std::atomic<bool> g_table_uploaded{false};

constexpr int kColorCols = 64;
constexpr int kColorRows = 4;

struct ToLabArgs {
  const std::uint8_t* rgb;
  std::ptrdiff_t rgb_stride;
  const float* disp;
  std::ptrdiff_t disp_stride;
  int width, height;
  std::ptrdiff_t pitch;
  PixelLabD* out;
};

struct SrgbTable {
  float v[256];
  SrgbTable() {
    for (int i = 0; i < 256; ++i) v[i] = px::srgb_to_linear(static_cast<float>(i) * (1.0f / 255.0f));
  }
};

// The per-pixel body, shared by the kernel and the host emulation.
__host__ __device__ __forceinline__ void lab_pixel(const float* lut, const ToLabArgs& a, int x, int y) {
  const std::uint8_t* s = a.rgb + static_cast<std::ptrdiff_t>(y) * a.rgb_stride + 3 * x;
  const px::Lab c = px::linear_rgb_to_lab(lut[DC_LDG(s)], lut[DC_LDG(s + 1)], lut[DC_LDG(s + 2)]);
  const float d = DC_LDG(a.disp + static_cast<std::ptrdiff_t>(y) * a.disp_stride + x);
  detail::store4(a.out + static_cast<std::ptrdiff_t>(y) * a.pitch + x,
                 {c.L, c.a, c.b, px::is_valid_disparity(d) ? d : px::kMissing});
}

__global__ void __launch_bounds__(kColorCols * kColorRows) srgb8_to_lab_kernel(const ToLabArgs a) {
  __shared__ float lut[256];
  const int t = threadIdx.y * kColorCols + threadIdx.x;
  for (int i = t; i < 256; i += kColorCols * kColorRows) lut[i] = g_srgb_linear[i];
  __syncthreads();
  const int x = blockIdx.x * kColorCols + threadIdx.x;
  const int y = blockIdx.y * kColorRows + threadIdx.y;
  if (x < a.width && y < a.height) lab_pixel(lut, a, x, y);
}

Status make_lab_args(ImageView<const std::uint8_t> rgb, ImageView<const float> disparity, PlaneGeometry g,
                     PixelLabD* level0, ToLabArgs* out) {
  constexpr const char* kStage = "srgb8_to_lab";
  if (Status s = detail::check_geometry(g, kStage); !s) return s;
  if (rgb.empty() || rgb.channels != 3 || !rgb.same_size(g.width, g.height) ||
      rgb.stride < 3 * static_cast<std::ptrdiff_t>(g.width))
    return {StatusCode::kInvalidArgument, "srgb8_to_lab: input image must be " + std::to_string(g.width) + "x" +
                                              std::to_string(g.height) + "x3"};
  if (disparity.empty() || disparity.channels != 1 || !disparity.same_size(g.width, g.height) ||
      disparity.stride < g.width)
    return {StatusCode::kInvalidArgument, "srgb8_to_lab: disparity must be " + std::to_string(g.width) + "x" +
                                              std::to_string(g.height) + "x1"};
  if (level0 == nullptr) return detail::null_plane(kStage, "the output level");
  *out = {rgb.data, rgb.stride, disparity.data, disparity.stride, g.width, g.height, g.pitch, level0};
  return Status::ok();
}

}  // namespace

std::ptrdiff_t frame_pitch(int width) {
  return (static_cast<std::ptrdiff_t>(width) + 31) / 32 * 32;  // 32 elements: 512 B of PixelLabD
}

Status upload_srgb_table() {
  static const SrgbTable table;
  DC_CUDA_TRY(cudaMemcpyToSymbol(g_srgb_linear, table.v, sizeof table.v));
  g_table_uploaded.store(true);
  return Status::ok();
}

Status launch_srgb8_to_lab(ImageView<const std::uint8_t> rgb, ImageView<const float> disparity,
                           PlaneGeometry g, PixelLabD* level0, cudaStream_t stream) {
  ToLabArgs a;
  if (Status s = make_lab_args(rgb, disparity, g, level0, &a); !s) return s;
  if (!g_table_uploaded.load())
    return {StatusCode::kFailedPrecondition, "srgb8_to_lab: upload_srgb_table() was not called"};
  const dim3 block(kColorCols, kColorRows);
  const dim3 grid((g.width + kColorCols - 1) / kColorCols, (g.height + kColorRows - 1) / kColorRows);
  srgb8_to_lab_kernel<<<grid, block, 0, stream>>>(a);
  DC_CUDA_LAUNCHED("srgb8_to_lab_kernel", stream);
  return Status::ok();
}

Status emulation::srgb8_to_lab(ImageView<const std::uint8_t> rgb, ImageView<const float> disparity,
                               PlaneGeometry g, PixelLabD* level0) {
  ToLabArgs a;
  if (Status s = make_lab_args(rgb, disparity, g, level0, &a); !s) return s;
  static const SrgbTable table;
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) lab_pixel(table.v, a, x, y);
  return Status::ok();
}

}  // namespace depthcue::cuda
