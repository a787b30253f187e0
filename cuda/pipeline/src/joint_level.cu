// Stage decompose, one level: the joint pass of ALGORITHM.md ("Decompositions"
// 1-3) and the unweighted image level, in one kernel. The GPU twin of
// cpu::joint_level + cpu::unweighted_level.
//
// One thread per pixel p. Each level pixel is one 16-byte PixelLabD (L, a, b of
// c_i and D_i), so a tap q is one aligned vector load. For each of the 25 taps
// (spacing 2^level, taps outside the image skipped):
//  - the image range weight w_I(p, q) from the Lab distance, shared by the
//    edge-avoiding image average and the disparity refinement (eq. 14);
//  - the disparity weight w_D and, for a valid centre, the ordinary sums and the
//    outline-refinement sums k', n' (eq. 15); missing taps have h' = 0 (eq. 13);
//  - the unweighted image level: the separable B-spline, row sums normalised by
//    the taps inside the row, then the column sum normalised likewise (the order
//    of cpu::unweighted_level; inside the image every normalisation is by 1).
//    A block of one residue class needs the row sums of 12 rows (its 8 and 2 above
//    and below in the class) x 32 columns: its threads compute them once into
//    shared memory (1.5 per thread instead of 5 each, 7.5 loads instead of 25)
//    before the joint taps, and each pixel sums its 5 from there afterwards, so
//    the joint loop holds no unweighted accumulators (registers: as without the
//    unweighted pass). A block that spans two classes computes its pixels' 5 row
//    sums itself, with the same function and so the same values.
// A missing centre takes the gap-filling rule alone (eq. 12, c'(p) = 0) with the
// largest exponent subtracted before exp (ALGORITHM.md, Numerics). The centre tap
// needs no exp (w_I = w_D = 1, w'_D = 0), as in the CPU reference.
//
// The tap sums run in the CPU reference's order (ty outer, tx inner) with the
// formulas of pixel_formulas.h; the range weights' exp is the hardware ex2 by
// default or px::exp_neg (RangeExp, docs/CUDA.md). A block whose taps all fall
// inside the image (most blocks of the fine levels) runs a copy of the body
// without bounds checks. A block takes 8 rows of one residue class (level_map.cuh),
// so each input row is fetched from L2 about once per block.
//
// Bytes per pixel (the fewest this stage can move): read c_i+D_i, g_i (32), write
// c_{i+1}+D_{i+1}, g_{i+1} (32); without the unweighted image 16 + 16; at level 0
// g_0 is c_0 (16 + 32).
#include <cuda_runtime.h>

#include <cmath>

#include "depthcue/cuda/cuda_check.h"
#include "depthcue/cuda/host_emulation.h"
#include "depthcue/cuda/stages.h"
#include "depthcue/pixel_formulas.h"
#include "level_map.cuh"
#include "stage_common.h"

namespace depthcue::cuda {
namespace {

struct JointArgs {
  const PixelLabD* in;    // c_i, D_i
  const PixelLabD* gin;   // g_i, or null; may equal in (level 0)
  PixelLabD* out;         // c_{i+1}, D_{i+1}
  PixelLabD* gout;        // g_{i+1}
  int width, height;
  std::ptrdiff_t pitch;
  int spacing, per_class;
  float inv_si, inv_sd;  // 1 / sigma_i (polynomial exp)
  float k_si, k_sd;      // log2(e) / sigma_i (hardware exp2)
  float epsilon;
};

// exp(-d2 / sigma) for d2 >= 0: w = 2^(-d2 k), k = log2(e) / sigma.
template <bool kHw>
__host__ __device__ __forceinline__ float range_w(float d2, float inv, float k) {
  if (kHw) return detail::exp2_approx(-(d2 * k));
  return px::range_weight(d2, inv);
}

// How a pixel gets the unweighted image's row sums: none (no unweighted pass),
// computed by itself, or read from its block's shared rows.
enum GaussMode : int { kNoGauss = 0, kOwnRows = 1, kSharedRows = 2 };

// Rows of the unweighted row sums a block of one residue class keeps: its
// kLevelRows rows and 2 more of the class above and below.
constexpr int kGaussRows = detail::kLevelRows + 4;
struct GaussRowSums {
  float L[kGaussRows][detail::kLevelCols];
  float a[kGaussRows][detail::kLevelCols];
  float b[kGaussRows][detail::kLevelCols];
};

// The unweighted row sum of g_i on row qy (inside the image) at column x: the 5
// horizontal B-spline taps, normalised by the taps inside the row.
template <bool kBorder>
__host__ __device__ __forceinline__ void gauss_row_sum(const JointArgs& a, int x, int qy, float* oL, float* oa,
                                                       float* ob) {
  const int s = a.spacing;
  const PixelLabD* grow = a.gin + static_cast<std::ptrdiff_t>(qy) * a.pitch;
  float hL = 0.0f, ha = 0.0f, hb = 0.0f, hk = 0.0f;
  DC_UNROLL
  for (int tx = -2; tx <= 2; ++tx) {
    const int qx = x + tx * s;
    if (kBorder && (qx < 0 || qx >= a.width)) continue;
    const float ht = px::bspline_tap(tx);
    const PixelLabD g = detail::load4(grow + qx);
    if (kBorder) hk += ht;
    hL += ht * g.L;
    ha += ht * g.a;
    hb += ht * g.b;
  }
  if (kBorder && hk != 1.0f) {  // a row cut by the image border (inside, the taps sum to 1 exactly)
    hL = hL / hk;
    ha = ha / hk;
    hb = hb / hk;
  }
  *oL = hL;
  *oa = ha;
  *ob = hb;
}

// The per-pixel body, shared by the kernel and the host emulation. kG: GaussMode;
// for kSharedRows, rows holds the block's row sums and (lc, lr) is the thread's
// column and row in the block.
template <int kG, bool kBorder, bool kHw>
__host__ __device__ __forceinline__ void joint_pixel(const JointArgs& a, int x, int y,
                                                     const GaussRowSums* rows = nullptr, int lc = 0,
                                                     int lr = 0) {
  constexpr bool kGauss = kG != kNoGauss;
  const int s = a.spacing;
  const std::ptrdiff_t P = a.pitch;
  const std::ptrdiff_t pi = static_cast<std::ptrdiff_t>(y) * P + x;
  const PixelLabD c = detail::load4(a.in + pi);
  const bool pvalid = c.d >= 0.0f;

  float kI = 0.0f, nL = 0.0f, na = 0.0f, nb = 0.0f;
  float kD = 0.0f, nD = 0.0f, kP = 0.0f, nP = 0.0f;

  // All 25 taps unrolled (measured fastest, docs/CUDA.md): every tap's loads in
  // flight.
  DC_UNROLL
  for (int ty = -2; ty <= 2; ++ty) {
    const int qy = y + ty * s;
    if (kBorder && (qy < 0 || qy >= a.height)) continue;  // tap outside the image: weight 0
    const PixelLabD* row = a.in + static_cast<std::ptrdiff_t>(qy) * P;
    DC_UNROLL
    for (int tx = -2; tx <= 2; ++tx) {
      const int qx = x + tx * s;
      if (kBorder && (qx < 0 || qx >= a.width)) continue;
      const float hw = px::bspline_tap(tx) * px::bspline_tap(ty);
      PixelLabD q;
      if (tx == 0 && ty == 0) {
        // The centre: w_I = w_D = 1 and w'_D = 0, no exp needed (as the CPU does).
        q = c;
        kI += hw;
        nL += hw * c.L;
        na += hw * c.a;
        nb += hw * c.b;
        if (pvalid) {
          kD += hw;
          nD += hw * c.d;
        }
      } else {
        q = detail::load4(row + qx);
        const float dL = c.L - q.L, da = c.a - q.a, db = c.b - q.b;
        const float wI = range_w<kHw>(dL * dL + da * da + db * db, a.inv_si, a.k_si);
        const float hwI = hw * wI;
        kI += hwI;
        nL += hwI * q.L;
        na += hwI * q.a;
        nb += hwI * q.b;
        // Disparity, valid-centre rule; a missing tap has h' = 0 (eq. 13). Computed
        // for every centre (selects, no branch); a missing centre ignores the sums.
        const float dd = c.d - q.d;
        const float wD = range_w<kHw>(dd * dd, a.inv_sd, a.k_sd);
        const float hv = q.d >= 0.0f ? hw : 0.0f;
        const float wP = (1.0f - wD) * wI;  // eq. 14
        const float hD = hv * wD;
        const float hP = hv * wP;
        kD += hD;
        nD += hD * q.d;
        kP += hP;  // eq. 15
        nP += hP * q.d;
      }
    }
  }

  float od;
  if (pvalid) {
    // eq. 16 where border bleeding is detected, else the edge-avoiding average.
    const bool refine = kP > a.epsilon;
    od = (refine ? nP : nD) / (refine ? kP : kD);
  } else {
    // Missing centre (eq. 12): gap filling alone, largest exponent subtracted. The
    // exponents are in the units of the exp used (natural or base 2).
    const float kexp = kHw ? a.k_sd : a.inv_sd;
    float emax = -INFINITY;
    DC_UNROLL
    for (int ty = -2; ty <= 2; ++ty) {
      const int qy = y + ty * s;
      if (kBorder && (qy < 0 || qy >= a.height)) continue;
      const PixelLabD* row = a.in + static_cast<std::ptrdiff_t>(qy) * P;
      DC_UNROLL
      for (int tx = -2; tx <= 2; ++tx) {
        const int qx = x + tx * s;
        if (kBorder && (qx < 0 || qx >= a.width)) continue;
        const float dq = DC_LDG(&row[qx].d);
        if (!(dq >= 0.0f)) continue;
        emax = fmaxf(emax, DC_FMUL_RN(DC_FMUL_RN(-dq, dq), kexp));
      }
    }
    if (emax == -INFINITY) {
      od = px::kMissing;  // every tap missing: stays missing
    } else {
      float k = 0.0f, n = 0.0f;
      DC_UNROLL
      for (int ty = -2; ty <= 2; ++ty) {
        const int qy = y + ty * s;
        if (kBorder && (qy < 0 || qy >= a.height)) continue;
        const PixelLabD* row = a.in + static_cast<std::ptrdiff_t>(qy) * P;
        DC_UNROLL
        for (int tx = -2; tx <= 2; ++tx) {
          const int qx = x + tx * s;
          if (kBorder && (qx < 0 || qx >= a.width)) continue;
          const float dq = DC_LDG(&row[qx].d);
          if (!(dq >= 0.0f)) continue;
          // The same rounded exponent as in the max, so the largest tap gets exp(0) = 1.
          const float e = DC_FSUB_RN(DC_FMUL_RN(DC_FMUL_RN(-dq, dq), kexp), emax);
          const float hwD = px::bspline_tap(tx) * px::bspline_tap(ty) *
                            (kHw ? detail::exp2_approx(e) : px::exp_neg(e));
          k += hwD;
          n += hwD * dq;
        }
      }
      od = n / k;
    }
  }
  const float inv = 1.0f / kI;  // >= the centre tap's h > 0
  detail::store4(a.out + pi, {nL * inv, na * inv, nb * inv, od});

  if (kGauss) {
    // The unweighted image: the column sum of the 5 row sums, normalised by the
    // rows inside the image.
    float inv_kv = 1.0f;
    if (kBorder) {
      float kv = 0.0f;
      DC_UNROLL
      for (int t = -2; t <= 2; ++t) {
        const int qy = y + t * s;
        if (qy >= 0 && qy < a.height) kv += px::bspline_tap(t);
      }
      inv_kv = 1.0f / kv;
    }
    float vL = 0.0f, va = 0.0f, vb = 0.0f;
    DC_UNROLL
    for (int ty = -2; ty <= 2; ++ty) {
      const int qy = y + ty * s;
      if (kBorder && (qy < 0 || qy >= a.height)) continue;
      float hL, ha, hb;
      if (kG == kSharedRows) {
        hL = rows->L[lr + 2 + ty][lc];
        ha = rows->a[lr + 2 + ty][lc];
        hb = rows->b[lr + 2 + ty][lc];
      } else {
        gauss_row_sum<kBorder>(a, x, qy, &hL, &ha, &hb);
      }
      const float wv = kBorder ? px::bspline_tap(ty) * inv_kv : px::bspline_tap(ty);
      vL += wv * hL;
      va += wv * ha;
      vb += wv * hb;
    }
    detail::store4(a.gout + pi, {vL, va, vb, 0.0f});
  }
}

// The row sums of a block of one residue class (first row y0, first column x0)
// into rows: item i = k * kLevelCols + col is row y0 + (k - 2) s, column x0 + col;
// items outside the image are not needed and are left unwritten. Thread t of the
// block computes items t, t + threads, ... (the host emulation runs every t).
template <bool kBorder>
__host__ __device__ __forceinline__ void gauss_rows_item(const JointArgs& a, int x0, int y0, int i,
                                                         GaussRowSums* rows) {
  const int k = i / detail::kLevelCols, col = i - k * detail::kLevelCols;
  const int x = x0 + col, qy = y0 + (k - 2) * a.spacing;
  if (x >= a.width || qy < 0 || qy >= a.height) return;
  gauss_row_sum<kBorder>(a, x, qy, &rows->L[k][col], &rows->a[k][col], &rows->b[k][col]);
}

__host__ __device__ __forceinline__ bool block_single_class(const JointArgs& a, int by, int* y0) {
  return detail::block_single_class(a.spacing, a.per_class, by, y0);
}
__host__ __device__ __forceinline__ bool block_inside(const JointArgs& a, int bx, int by) {
  return detail::block_taps_inside(a.width, a.height, a.spacing, a.per_class, bx, by);
}

constexpr int kLevelThreads = detail::kLevelCols * detail::kLevelRows;
constexpr int kGaussItems = kGaussRows * detail::kLevelCols;

template <bool kHw>
__global__ void __launch_bounds__(kLevelThreads) joint_level_kernel(const JointArgs a) {
  int x, y;
  if (!detail::level_pixel(a.width, a.height, a.spacing, a.per_class, &x, &y)) return;
  if (block_inside(a, blockIdx.x, blockIdx.y)) joint_pixel<kNoGauss, false, kHw>(a, x, y);
  else joint_pixel<kNoGauss, true, kHw>(a, x, y);
}

// With the unweighted image level. Every branch before __syncthreads is uniform
// over the block. DC_JOINT_GAUSS_MIN_BLOCKS: blocks per SM asked of the register
// allocator (3: 77 registers, no spill; 4: 64 registers, 40 bytes spilled).
#ifndef DC_JOINT_GAUSS_MIN_BLOCKS
#define DC_JOINT_GAUSS_MIN_BLOCKS 3
#endif
template <bool kHw>
__global__ void __launch_bounds__(kLevelThreads, DC_JOINT_GAUSS_MIN_BLOCKS) joint_gauss_level_kernel(const JointArgs a) {
  __shared__ GaussRowSums rows;
  int x, y, y0;
  const bool active = detail::level_pixel(a.width, a.height, a.spacing, a.per_class, &x, &y);
  const bool inside = block_inside(a, blockIdx.x, blockIdx.y);
  if (!block_single_class(a, blockIdx.y, &y0)) {  // rare: the block spans two classes
    if (active) joint_pixel<kOwnRows, true, kHw>(a, x, y);
    return;
  }
  const int x0 = blockIdx.x * detail::kLevelCols;
  for (int i = threadIdx.y * detail::kLevelCols + threadIdx.x; i < kGaussItems; i += kLevelThreads) {
    if (inside) gauss_rows_item<false>(a, x0, y0, i, &rows);
    else gauss_rows_item<true>(a, x0, y0, i, &rows);
  }
  __syncthreads();
  if (!active) return;
  if (inside) joint_pixel<kSharedRows, false, kHw>(a, x, y, &rows, threadIdx.x, threadIdx.y);
  else joint_pixel<kSharedRows, true, kHw>(a, x, y, &rows, threadIdx.x, threadIdx.y);
}

// Checks the arguments and fills the kernel's (shared by launch and emulation).
Status make_joint_args(PlaneGeometry g, int level, float sigma_image, float sigma_disparity, float epsilon,
                       const PixelLabD* img, PixelLabD* img_next, const PixelLabD* gauss, PixelLabD* gauss_next,
                       JointArgs* out) {
  constexpr const char* kStage = "joint_level";
  if (Status s = detail::check_geometry(g, kStage); !s) return s;
  if (Status s = detail::check_level(level, kStage); !s) return s;
  if (img == nullptr) return detail::null_plane(kStage, "the input level");
  if (img_next == nullptr) return detail::null_plane(kStage, "the output level");
  if (gauss != nullptr && gauss_next == nullptr) return detail::null_plane(kStage, "the unweighted output level");
  if (img_next == img || (gauss != nullptr && (gauss_next == gauss || gauss_next == img)))
    return {StatusCode::kInvalidArgument, "joint_level: an output aliases an input"};
  if (!(sigma_image > 0.0f) || !(sigma_disparity > 0.0f))
    return {StatusCode::kInvalidArgument, "joint_level: sigma_image and sigma_disparity must be > 0"};
  const detail::LevelRows rows = detail::level_rows(g.height, level);
  JointArgs a{};
  a.in = img;
  a.gin = gauss;
  a.out = img_next;
  a.gout = gauss_next;
  a.width = g.width;
  a.height = g.height;
  a.pitch = g.pitch;
  a.spacing = rows.spacing;
  a.per_class = rows.per_class;
  // As the CPU reference computes them (host float arithmetic).
  const float si = px::level_sigma(sigma_image, level), sd = px::level_sigma(sigma_disparity, level);
  a.inv_si = 1.0f / si;
  a.inv_sd = 1.0f / sd;
  a.k_si = static_cast<float>(1.4426950408889634 / static_cast<double>(si));
  a.k_sd = static_cast<float>(1.4426950408889634 / static_cast<double>(sd));
  a.epsilon = epsilon;
  *out = a;
  return Status::ok();
}

}  // namespace

Status launch_joint_level(PlaneGeometry g, int level, float sigma_image, float sigma_disparity, float epsilon,
                          const PixelLabD* img, PixelLabD* img_next, const PixelLabD* gauss, PixelLabD* gauss_next,
                          cudaStream_t stream, RangeExp exp) {
  JointArgs a;
  if (Status s = make_joint_args(g, level, sigma_image, sigma_disparity, epsilon, img, img_next, gauss, gauss_next,
                                 &a);
      !s)
    return s;
  const dim3 block(detail::kLevelCols, detail::kLevelRows);
  const dim3 grid = detail::level_grid(g.width, detail::level_rows(g.height, level));
  const bool hw = exp == RangeExp::kHardware;
  if (gauss != nullptr) {
    if (hw) joint_gauss_level_kernel<true><<<grid, block, 0, stream>>>(a);
    else joint_gauss_level_kernel<false><<<grid, block, 0, stream>>>(a);
    DC_CUDA_LAUNCHED("joint_gauss_level_kernel", stream);
  } else {
    if (hw) joint_level_kernel<true><<<grid, block, 0, stream>>>(a);
    else joint_level_kernel<false><<<grid, block, 0, stream>>>(a);
    DC_CUDA_LAUNCHED("joint_level_kernel", stream);
  }
  return Status::ok();
}

Status emulation::joint_level(PlaneGeometry g, int level, float sigma_image, float sigma_disparity, float epsilon,
                              const PixelLabD* img, PixelLabD* img_next, const PixelLabD* gauss,
                              PixelLabD* gauss_next, RangeExp exp) {
  JointArgs a;
  if (Status s = make_joint_args(g, level, sigma_image, sigma_disparity, epsilon, img, img_next, gauss, gauss_next,
                                 &a);
      !s)
    return s;
  const bool hw = exp == RangeExp::kHardware;
  const detail::LevelRows lr = detail::level_rows(g.height, level);
  if (gauss == nullptr) {
    detail::emulate_level_grid(g.width, g.height, lr, [&](int bx, int by, int x, int y) {
      if (block_inside(a, bx, by)) hw ? joint_pixel<kNoGauss, false, true>(a, x, y) : joint_pixel<kNoGauss, false, false>(a, x, y);
      else hw ? joint_pixel<kNoGauss, true, true>(a, x, y) : joint_pixel<kNoGauss, true, false>(a, x, y);
    });
    return Status::ok();
  }
  // joint_gauss_level_kernel block by block: the shared row sums first, then the pixels.
  GaussRowSums rows;
  bool inside = false, single = false;
  detail::emulate_level_blocks(
      g.width, g.height, lr,
      [&](int bx, int by) {
        int y0;
        inside = block_inside(a, bx, by);
        single = block_single_class(a, by, &y0);
        if (single)
          for (int i = 0; i < kGaussItems; ++i) {
            if (inside) gauss_rows_item<false>(a, bx * detail::kLevelCols, y0, i, &rows);
            else gauss_rows_item<true>(a, bx * detail::kLevelCols, y0, i, &rows);
          }
      },
      [&](int, int, int tx, int ty, int x, int y) {
        if (!single) {
          hw ? joint_pixel<kOwnRows, true, true>(a, x, y) : joint_pixel<kOwnRows, true, false>(a, x, y);
        } else if (inside) {
          hw ? joint_pixel<kSharedRows, false, true>(a, x, y, &rows, tx, ty)
             : joint_pixel<kSharedRows, false, false>(a, x, y, &rows, tx, ty);
        } else {
          hw ? joint_pixel<kSharedRows, true, true>(a, x, y, &rows, tx, ty)
             : joint_pixel<kSharedRows, true, false>(a, x, y, &rows, tx, ty);
        }
      });
  return Status::ok();
}

namespace detail {
// Used by GpuDepthCue::create to tell "no kernel image for this device" apart.
cudaError_t probe_kernel_image() {
  cudaFuncAttributes attr;
  return cudaFuncGetAttributes(&attr, joint_gauss_level_kernel<true>);
}
}  // namespace detail

}  // namespace depthcue::cuda
