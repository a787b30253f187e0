// Stage unweighted_disparity, one level: the masked B-spline average of the refined
// disparity (ALGORITHM.md "Decompositions" 4). The GPU twin of
// cpu::unweighted_level_masked: missing taps (< 0) and taps outside the image are
// skipped and the rest renormalised; a pixel with no valid tap stays missing.
// Only the coarse result U_c is kept: the recomposition needs sum_i U_d^i =
// D_c - U_c alone.
//
// Bytes per pixel: 4 read (level 0 reads D_c out of the 16-byte c_N pixels: the
// whole 16 come through the memory system), 4 written. The mask and the taps both
// factor by row and column, so the numerator and the normaliser are each separable:
// a block of one residue class sums rows first (shared memory), then columns; a
// block spanning two classes uses the 2-D form in the CPU reference's tap order.
// Blocks whose taps all lie inside the image skip the bounds checks.
#include <cuda_runtime.h>

#include "depthcue/cuda/cuda_check.h"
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
  return detail::block_taps_inside(a.width, a.height, a.spacing, a.per_class, bx, by);
}
__host__ __device__ __forceinline__ bool block_single_class(const MaskedArgs& a, int by, int* y0) {
  return detail::block_single_class(a.spacing, a.per_class, by, y0);
}

// The separable form, for a block of one residue class: the masked sums factor
// (the weight is a product of a row and a column tap, the mask is per tap), so the
// block first takes the row sums k_r = sum h(tx) m(q), n_r = sum h(tx) m(q) v(q)
// of its 12 rows (its 8 and 2 of the class above and below) x 32 columns into
// shared memory (1.5 per thread, 5 loads each), then each pixel sums its 5 rows:
// 12.5 loads and fewer instructions per pixel instead of 25. The sums differ from
// the 2-D order of the CPU reference by rounding only (tests/cuda/tolerances.h).
constexpr int kMaskedRows = detail::kLevelRows + 4;
constexpr int kMaskedItems = kMaskedRows * detail::kLevelCols;
constexpr int kMaskedThreads = detail::kLevelCols * detail::kLevelRows;
struct MaskedRowSums {
  float k[kMaskedRows][detail::kLevelCols];
  float n[kMaskedRows][detail::kLevelCols];
};

// Row sums of item i (row y0 + (i / 32 - 2) s, column x0 + i % 32); items outside
// the image are not needed and stay unwritten.
template <bool kBorder, int kStep>
__host__ __device__ __forceinline__ void masked_rows_item(const MaskedArgs& a, int x0, int y0, int i,
                                                          MaskedRowSums* r) {
  const int k = i / detail::kLevelCols, col = i - k * detail::kLevelCols;
  const int x = x0 + col, qy = y0 + (k - 2) * a.spacing;
  if (x >= a.width || qy < 0 || qy >= a.height) return;
  const int s = a.spacing;
  const float* row = a.in + static_cast<std::ptrdiff_t>(qy) * a.in_pitch + static_cast<std::ptrdiff_t>(x) * kStep;
  float rk = 0.0f, rn = 0.0f;
  DC_UNROLL
  for (int tx = -2; tx <= 2; ++tx) {
    const int qx = x + tx * s;
    if (kBorder && (qx < 0 || qx >= a.width)) continue;
    const float v = DC_LDG(row + tx * s * kStep);
    const float hv = v >= 0.0f ? px::bspline_tap(tx) : 0.0f;  // missing: weight 0
    rk += hv;
    rn += hv * v;
  }
  r->k[k][col] = rk;
  r->n[k][col] = rn;
}

template <bool kBorder>
__host__ __device__ __forceinline__ void masked_pixel_rows(const MaskedArgs& a, const MaskedRowSums& r, int x,
                                                           int y, int lc, int lr) {
  const int s = a.spacing;
  float n = 0.0f, k = 0.0f;
  DC_UNROLL
  for (int ty = -2; ty <= 2; ++ty) {
    const int qy = y + ty * s;
    if (kBorder && (qy < 0 || qy >= a.height)) continue;
    const float hy = px::bspline_tap(ty);
    k += hy * r.k[lr + 2 + ty][lc];
    n += hy * r.n[lr + 2 + ty][lc];
  }
  a.out[static_cast<std::ptrdiff_t>(y) * a.out_pitch + x] = k > 0.0f ? n / k : px::kMissing;
}

template <int kStep>
__device__ __forceinline__ void masked_block(const MaskedArgs& a) {
  __shared__ MaskedRowSums rows;
  int x, y, y0;
  const bool active = detail::level_pixel(a.width, a.height, a.spacing, a.per_class, &x, &y);
  const bool inside = block_inside(a, blockIdx.x, blockIdx.y);
  if (!block_single_class(a, blockIdx.y, &y0)) {  // rare: the 2-D form
    if (active) masked_pixel_any<kStep>(a, inside, x, y);
    return;
  }
  const int x0 = blockIdx.x * detail::kLevelCols;
  for (int i = threadIdx.y * detail::kLevelCols + threadIdx.x; i < kMaskedItems; i += kMaskedThreads) {
    if (inside) masked_rows_item<false, kStep>(a, x0, y0, i, &rows);
    else masked_rows_item<true, kStep>(a, x0, y0, i, &rows);
  }
  __syncthreads();
  if (!active) return;
  if (inside) masked_pixel_rows<false>(a, rows, x, y, threadIdx.x, threadIdx.y);
  else masked_pixel_rows<true>(a, rows, x, y, threadIdx.x, threadIdx.y);
}

__global__ void __launch_bounds__(kMaskedThreads) unweighted_masked_kernel(const MaskedArgs a) {
  // Every branch before the block's barrier is uniform over the block.
  if (a.in_step == 4) masked_block<4>(a);
  else masked_block<1>(a);
}

// The kernel, block by block, on the host.
template <int kStep>
void emulate_masked(const MaskedArgs& a, const detail::LevelRows& lr) {
  MaskedRowSums rows;
  bool inside = false, single = false;
  detail::emulate_level_blocks(
      a.width, a.height, lr,
      [&](int bx, int by) {
        int y0;
        inside = block_inside(a, bx, by);
        single = block_single_class(a, by, &y0);
        if (single)
          for (int i = 0; i < kMaskedItems; ++i) {
            if (inside) masked_rows_item<false, kStep>(a, bx * detail::kLevelCols, y0, i, &rows);
            else masked_rows_item<true, kStep>(a, bx * detail::kLevelCols, y0, i, &rows);
          }
      },
      [&](int, int, int tx, int ty, int x, int y) {
        if (!single) masked_pixel_any<kStep>(a, inside, x, y);
        else if (inside) masked_pixel_rows<false>(a, rows, x, y, tx, ty);
        else masked_pixel_rows<true>(a, rows, x, y, tx, ty);
      });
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
  const detail::LevelRows lr = detail::level_rows(g.height, level);
  if (a.in_step == 4) emulate_masked<4>(a, lr);
  else emulate_masked<1>(a, lr);
  return Status::ok();
}

}  // namespace depthcue::cuda
