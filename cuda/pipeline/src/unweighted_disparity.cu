// Stage unweighted_disparity, one level: the masked B-spline average of the refined
// disparity (ALGORITHM.md "Decompositions" 4). The GPU twin of
// cpu::unweighted_level_masked: missing taps (< 0) and taps outside the image are
// skipped and the rest renormalised; a pixel with no valid tap stays missing.
// Only the coarse result U_c is kept: the recomposition needs sum_i U_d^i =
// D_c - U_c alone.
//
// Bytes per pixel: 4 read, 4 written. The 2-D form (not separable: the mask makes
// the normalisation non-separable) in the CPU reference's tap order.
#include <cuda_runtime.h>

#include "cuda_check.h"
#include "depthcue/cuda/host_emulation.h"
#include "depthcue/cuda/stages.h"
#include "depthcue/pixel_formulas.h"
#include "level_map.cuh"
#include "stage_common.h"

namespace depthcue::cuda {
namespace {

// The per-pixel body, shared by the kernel and the host emulation.
__host__ __device__ __forceinline__ void masked_pixel(const float* __restrict__ in, float* __restrict__ out,
                                                      int width, int height, std::ptrdiff_t pitch, int spacing,
                                                      int x, int y) {
  float n = 0.0f, k = 0.0f;
DC_UNROLL
  for (int ty = -2; ty <= 2; ++ty) {
    const int qy = y + ty * spacing;
    if (qy < 0 || qy >= height) continue;
    const float* row = in + static_cast<std::ptrdiff_t>(qy) * pitch;
DC_UNROLL
    for (int tx = -2; tx <= 2; ++tx) {
      const int qx = x + tx * spacing;
      if (qx < 0 || qx >= width) continue;
      const float v = DC_LDG(row + qx);
      if (!(v >= 0.0f)) continue;
      const float hw = px::bspline_tap(tx) * px::bspline_tap(ty);
      k += hw;
      n += hw * v;
    }
  }
  out[static_cast<std::ptrdiff_t>(y) * pitch + x] = k > 0.0f ? n / k : px::kMissing;
}

__global__ void __launch_bounds__(detail::kLevelCols * detail::kLevelRows)
    unweighted_masked_kernel(const float* __restrict__ in, float* __restrict__ out, int width,
                             int height, std::ptrdiff_t pitch, int spacing, int per_class) {
  int x, y;
  if (detail::level_pixel(width, height, spacing, per_class, &x, &y))
    masked_pixel(in, out, width, height, pitch, spacing, x, y);
}

Status check_masked(PlaneGeometry g, int level, const float* in, const float* out) {
  constexpr const char* kStage = "unweighted_masked_level";
  if (Status s = detail::check_geometry(g, kStage); !s) return s;
  if (Status s = detail::check_level(level, kStage); !s) return s;
  if (in == nullptr) return detail::null_plane(kStage, "the input plane");
  if (out == nullptr) return detail::null_plane(kStage, "the output plane");
  return Status::ok();
}

}  // namespace

Status launch_unweighted_masked_level(PlaneGeometry g, int level, const float* in, float* out,
                                      cudaStream_t stream) {
  if (Status s = check_masked(g, level, in, out); !s) return s;
  const detail::LevelRows rows = detail::level_rows(g.height, level);
  const dim3 block(detail::kLevelCols, detail::kLevelRows);
  unweighted_masked_kernel<<<detail::level_grid(g.width, rows), block, 0, stream>>>(
      in, out, g.width, g.height, g.pitch, rows.spacing, rows.per_class);
  DC_CUDA_LAUNCHED("unweighted_masked_kernel", stream);
  return Status::ok();
}

Status emulation::unweighted_masked_level(PlaneGeometry g, int level, const float* in, float* out) {
  if (Status s = check_masked(g, level, in, out); !s) return s;
  const detail::LevelRows rows = detail::level_rows(g.height, level);
  detail::emulate_level_grid(g.width, g.height, rows, [&](int x, int y) {
    masked_pixel(in, out, g.width, g.height, g.pitch, rows.spacing, x, y);
  });
  return Status::ok();
}

}  // namespace depthcue::cuda
