// Stage unweighted_disparity, one level: the masked B-spline average of the refined
// disparity (ALGORITHM.md "Decompositions" 4). The GPU twin of
// cpu::unweighted_level_masked: missing taps (< 0) and taps outside the image are
// skipped and the rest renormalised; a pixel with no valid tap stays missing.
// Only the coarse result U_c is kept: the recomposition needs sum_i U_d^i =
// D_c - U_c alone.
//
// Bytes per pixel: 4 read (level 0 reads D_c out of the 16-byte c_N pixels: the
// whole 16 come through the memory system), 4 written. The 2-D form (the mask makes
// the normalisation non-separable) in the CPU reference's tap order; blocks whose
// taps all lie inside the image skip the bounds checks.
#include <cuda_runtime.h>

#include "cuda_check.h"
#include "depthcue/cuda/host_emulation.h"
#include "depthcue/cuda/stages.h"
#include "depthcue/pixel_formulas.h"
#include "level_map.cuh"
#include "stage_common.h"

namespace depthcue::cuda {
namespace {

struct MaskedArgs {
  const float* in;
  std::ptrdiff_t in_pitch;
  int in_step;
  float* out;
  std::ptrdiff_t out_pitch;
  int width, height, spacing, per_class;
};

// The per-pixel body, shared by the kernel and the host emulation. kStep: the
// input's element step (1: a float plane; 4: the d of 16-byte level pixels), a
// constant so that every tap's address is one add from its row's.
template <bool kBorder, int kStep>
__host__ __device__ __forceinline__ void masked_pixel(const MaskedArgs& a, int x, int y) {
  const int s = a.spacing;
  const float* base = a.in + static_cast<std::ptrdiff_t>(y) * a.in_pitch + static_cast<std::ptrdiff_t>(x) * kStep;
  const std::ptrdiff_t dy = static_cast<std::ptrdiff_t>(s) * a.in_pitch;
  const int dx = s * kStep;
  float n = 0.0f, k = 0.0f;
  DC_UNROLL
  for (int ty = -2; ty <= 2; ++ty) {
    const int qy = y + ty * s;
    if (kBorder && (qy < 0 || qy >= a.height)) continue;
    const float* row = base + ty * dy;
    DC_UNROLL
    for (int tx = -2; tx <= 2; ++tx) {
      const int qx = x + tx * s;
      if (kBorder && (qx < 0 || qx >= a.width)) continue;
      const float v = DC_LDG(row + tx * dx);
      const float hw = px::bspline_tap(tx) * px::bspline_tap(ty);
      const float hv = v >= 0.0f ? hw : 0.0f;  // missing: weight 0
      k += hv;
      n += hv * v;
    }
  }
  a.out[static_cast<std::ptrdiff_t>(y) * a.out_pitch + x] = k > 0.0f ? n / k : px::kMissing;
}

template <int kStep>
__host__ __device__ __forceinline__ void masked_pixel_any(const MaskedArgs& a, bool inside, int x, int y) {
  if (inside) masked_pixel<false, kStep>(a, x, y);
  else masked_pixel<true, kStep>(a, x, y);
}

__host__ __device__ __forceinline__ bool block_inside(const MaskedArgs& a, int bx, int by) {
  const int s = a.spacing;
  const int x0 = bx * detail::kLevelCols;
  if (x0 - 2 * s < 0 || x0 + detail::kLevelCols - 1 + 2 * s >= a.width) return false;
  const int j0 = by * detail::kLevelRows, j1 = j0 + detail::kLevelRows - 1;
  const int cls = j0 / a.per_class;
  if (j1 / a.per_class != cls) return false;
  const int y0 = cls + (j0 - cls * a.per_class) * s;
  return y0 - 2 * s >= 0 && y0 + (detail::kLevelRows - 1) * s + 2 * s < a.height;
}

__global__ void __launch_bounds__(detail::kLevelCols * detail::kLevelRows)
    unweighted_masked_kernel(const MaskedArgs a) {
  int x, y;
  if (!detail::level_pixel(a.width, a.height, a.spacing, a.per_class, &x, &y)) return;
  const bool inside = block_inside(a, blockIdx.x, blockIdx.y);
  if (a.in_step == 4) masked_pixel_any<4>(a, inside, x, y);
  else masked_pixel_any<1>(a, inside, x, y);
}

Status make_masked_args(PlaneGeometry g, int level, FloatPlane in, float* out, MaskedArgs* a) {
  constexpr const char* kStage = "unweighted_masked_level";
  if (Status s = detail::check_geometry(g, kStage); !s) return s;
  if (Status s = detail::check_level(level, kStage); !s) return s;
  if (in.data == nullptr) return detail::null_plane(kStage, "the input plane");
  if (out == nullptr) return detail::null_plane(kStage, "the output plane");
  if ((in.step != 1 && in.step != 4) || in.pitch < static_cast<std::ptrdiff_t>(g.width) * in.step)
    return {StatusCode::kInvalidArgument,
            "unweighted_masked_level: input step must be 1 or 4 and pitch >= width * step"};
  if (out == in.data) return {StatusCode::kInvalidArgument, "unweighted_masked_level: output aliases the input"};
  const detail::LevelRows rows = detail::level_rows(g.height, level);
  *a = {in.data, in.pitch, in.step, out, g.pitch, g.width, g.height, rows.spacing, rows.per_class};
  return Status::ok();
}

}  // namespace

Status launch_unweighted_masked_level(PlaneGeometry g, int level, FloatPlane in, float* out,
                                      cudaStream_t stream) {
  MaskedArgs a;
  if (Status s = make_masked_args(g, level, in, out, &a); !s) return s;
  const dim3 block(detail::kLevelCols, detail::kLevelRows);
  unweighted_masked_kernel<<<detail::level_grid(g.width, detail::level_rows(g.height, level)), block, 0,
                             stream>>>(a);
  DC_CUDA_LAUNCHED("unweighted_masked_kernel", stream);
  return Status::ok();
}

Status emulation::unweighted_masked_level(PlaneGeometry g, int level, FloatPlane in, float* out) {
  MaskedArgs a;
  if (Status s = make_masked_args(g, level, in, out, &a); !s) return s;
  detail::emulate_level_grid(g.width, g.height, detail::level_rows(g.height, level),
                             [&](int bx, int by, int x, int y) {
                               const bool inside = block_inside(a, bx, by);
                               if (a.in_step == 4) masked_pixel_any<4>(a, inside, x, y);
                               else masked_pixel_any<1>(a, inside, x, y);
                             });
  return Status::ok();
}

}  // namespace depthcue::cuda
