// Private: the pixel a thread of a level kernel owns (see LevelRows in
// stage_common.h): x from the block column, the row from the residue-class order.
// Host-callable too, so the host emulation walks the very same grid.
#pragma once

#include <cuda_runtime.h>

#include <cmath>

#include "depthcue/cuda/stages.h"
#include "stage_common.h"

#if defined(__CUDA_ARCH__)
#define DC_UNROLL _Pragma("unroll")
#define DC_NO_UNROLL _Pragma("unroll 1")
#define DC_LDG(p) __ldg(p)
#define DC_FMUL_RN(a, b) __fmul_rn((a), (b))
#define DC_FSUB_RN(a, b) __fsub_rn((a), (b))
#else
// Host emulation: plain loads; a lone product or difference is never contracted.
#define DC_UNROLL
#define DC_NO_UNROLL
#define DC_LDG(p) (*(p))
#define DC_FMUL_RN(a, b) ((a) * (b))
#define DC_FSUB_RN(a, b) ((a) - (b))
#endif

namespace depthcue::cuda::detail {

// 16-byte loads and stores of a level pixel (one vector instruction on the GPU).
__host__ __device__ __forceinline__ PixelLabD load4(const PixelLabD* p) {
#if defined(__CUDA_ARCH__)
  const float4 v = __ldg(reinterpret_cast<const float4*>(p));
  return {v.x, v.y, v.z, v.w};
#else
  return *p;
#endif
}
__host__ __device__ __forceinline__ void store4(PixelLabD* p, PixelLabD v) {
#if defined(__CUDA_ARCH__)
  *reinterpret_cast<float4*>(p) = make_float4(v.L, v.a, v.b, v.d);
#else
  *p = v;
#endif
}

// 2^x with the hardware's ex2.approx.ftz (relative error <= 2^-22.5; results below
// the smallest normal float are 0). The host emulation uses exp2f, flushed alike.
__host__ __device__ __forceinline__ float exp2_approx(float x) {
#if defined(__CUDA_ARCH__)
  float r;
  asm("ex2.approx.ftz.f32 %0, %1;" : "=f"(r) : "f"(x));
  return r;
#else
  const float r = std::exp2(x);
  return r < 1.17549435e-38f ? 0.0f : r;
#endif
}

__host__ __device__ __forceinline__ bool level_pixel_at(int bx, int by, int tx, int ty, int width,
                                                        int height, int spacing, int per_class,
                                                        int* x, int* y) {
  *x = bx * kLevelCols + tx;
  const int j = by * kLevelRows + ty;
  const int cls = j / per_class;
  *y = cls + (j - cls * per_class) * spacing;
  return *x < width && cls < spacing && *y < height;
}

#if defined(__CUDACC__)
__device__ __forceinline__ bool level_pixel(int width, int height, int spacing, int per_class,
                                            int* x, int* y) {
  return level_pixel_at(blockIdx.x, blockIdx.y, threadIdx.x, threadIdx.y, width, height, spacing,
                        per_class, x, y);
}
#endif

inline dim3 level_grid(int width, const LevelRows& r) {
  return dim3(static_cast<unsigned>((width + kLevelCols - 1) / kLevelCols),
              static_cast<unsigned>((r.slots + kLevelRows - 1) / kLevelRows));
}

// True when the rows of block row `by` are all of one residue class; *y0 gets
// its first row (the block's rows are then y0, y0 + s, ..., y0 + 7 s).
__host__ __device__ __forceinline__ bool block_single_class(int spacing, int per_class, int by, int* y0) {
  const int j0 = by * kLevelRows, j1 = j0 + kLevelRows - 1;
  const int cls = j0 / per_class;
  *y0 = cls + (j0 - cls * per_class) * spacing;
  return j1 / per_class == cls;
}

// True when block (bx, by) is of one class and every 5x5 tap (spacing s) of each
// of its pixels lies inside the image.
__host__ __device__ __forceinline__ bool block_taps_inside(int width, int height, int spacing, int per_class,
                                                           int bx, int by) {
  const int s = spacing;
  const int x0 = bx * kLevelCols;
  if (x0 - 2 * s < 0 || x0 + kLevelCols - 1 + 2 * s >= width) return false;
  int y0;
  if (!block_single_class(spacing, per_class, by, &y0)) return false;
  return y0 - 2 * s >= 0 && y0 + (kLevelRows - 1) * s + 2 * s < height;
}

// A level kernel with a shared-memory phase, block by block on the host: for each
// block, block(bx, by) (the phase before __syncthreads), then pixel(bx, by, tx, ty,
// x, y) for each of its threads that owns a pixel (emulation).
template <typename Block, typename Pixel>
void emulate_level_blocks(int width, int height, const LevelRows& r, Block block, Pixel pixel) {
  const dim3 g = level_grid(width, r);
  for (unsigned by = 0; by < g.y; ++by)
    for (unsigned bx = 0; bx < g.x; ++bx) {
      const int ibx = static_cast<int>(bx), iby = static_cast<int>(by);
      block(ibx, iby);
      for (int ty = 0; ty < kLevelRows; ++ty)
        for (int tx = 0; tx < kLevelCols; ++tx) {
          int x, y;
          if (level_pixel_at(ibx, iby, tx, ty, width, height, r.spacing, r.per_class, &x, &y))
            pixel(ibx, iby, tx, ty, x, y);
        }
    }
}

// Runs body(bx, by, x, y) for every thread of a level grid, in launch order
// (emulation).
template <typename Body>
void emulate_level_grid(int width, int height, const LevelRows& r, Body body) {
  const dim3 g = level_grid(width, r);
  for (unsigned by = 0; by < g.y; ++by)
    for (unsigned bx = 0; bx < g.x; ++bx)
      for (int ty = 0; ty < kLevelRows; ++ty)
        for (int tx = 0; tx < kLevelCols; ++tx) {
          int x, y;
          if (level_pixel_at(static_cast<int>(bx), static_cast<int>(by), tx, ty, width, height, r.spacing,
                             r.per_class, &x, &y))
            body(static_cast<int>(bx), static_cast<int>(by), x, y);
        }
}

}  // namespace depthcue::cuda::detail
