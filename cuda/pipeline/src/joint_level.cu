// Stage decompose, one level: the joint pass of ALGORITHM.md ("Decompositions"
// 1-3) and the unweighted image level, in one kernel. The GPU twin of
// cpu::joint_level + cpu::unweighted_level.
//
// One thread per pixel p. For each of the 25 taps q (spacing 2^level, taps outside
// the image skipped):
//  - the image range weight w_I(p, q) from the Lab distance, shared by the
//    edge-avoiding image average and the disparity refinement (eq. 14);
//  - for a valid centre: w_D from the disparity difference, the ordinary sums and
//    the outline-refinement sums k', n' (eq. 15); missing taps have h' = 0 (eq. 13);
//  - for the unweighted image level: the separable B-spline, row sums normalised by
//    the taps inside the row, then the column sum normalised likewise (the same
//    order of operations as cpu::unweighted_level).
// A missing centre takes the gap-filling rule alone (eq. 12, c'(p) = 0) with the
// largest exponent subtracted before exp (ALGORITHM.md, Numerics).
//
// The tap sums run in the CPU reference's order (ty outer, tx inner) with the
// formulas of pixel_formulas.h, so the two differ by float rounding only (FMA
// contraction, here and in the CPU's x86-64-v3 clones). Loads go through the
// read-only cache; a block takes 8 rows of one residue class (see level_map.cuh),
// so each input row is fetched from L2 about once per block.
//
// Bytes per pixel (the fewest this stage can move): read c_i, D_i, g_i (28), write
// c_{i+1}, D_{i+1}, g_{i+1} (28); without the unweighted image 16 + 16.
#include <cuda_runtime.h>

#include <cmath>

#include "cuda_check.h"
#include "depthcue/cuda/host_emulation.h"
#include "depthcue/cuda/stages.h"
#include "depthcue/pixel_formulas.h"
#include "level_map.cuh"
#include "stage_common.h"

namespace depthcue::cuda {
namespace {

struct JointArgs {
  const float* inL;
  const float* inA;
  const float* inB;
  const float* inD;
  const float* gL;  // unweighted input (may equal inL.. at level 0)
  const float* gA;
  const float* gB;
  float* outL;
  float* outA;
  float* outB;
  float* outD;
  float* ogL;
  float* ogA;
  float* ogB;
  int width, height;
  std::ptrdiff_t pitch;
  int spacing, per_class;
  float inv_si, inv_sd, epsilon;
};

// The per-pixel body, shared by the kernel and the host emulation.
template <bool kGauss>
__host__ __device__ __forceinline__ void joint_pixel(const JointArgs& a, int x, int y) {
  const int s = a.spacing;
  const std::ptrdiff_t P = a.pitch;
  const std::ptrdiff_t pi = static_cast<std::ptrdiff_t>(y) * P + x;
  const float pL = DC_LDG(a.inL + pi), pa = DC_LDG(a.inA + pi), pb = DC_LDG(a.inB + pi);
  const float pd = DC_LDG(a.inD + pi);
  const bool pvalid = pd >= 0.0f;
  const bool gsame = a.gL == a.inL && a.gA == a.inA && a.gB == a.inB;

  float kI = 0.0f, nL = 0.0f, na = 0.0f, nb = 0.0f;
  float kD = 0.0f, nD = 0.0f, kP = 0.0f, nP = 0.0f;
  float vL = 0.0f, va = 0.0f, vb = 0.0f;  // unweighted: column sums
  float inv_kv = 1.0f;
  if (kGauss) {
    float kv = 0.0f;
DC_UNROLL
    for (int t = -2; t <= 2; ++t) {
      const int qy = y + t * s;
      if (qy >= 0 && qy < a.height) kv += px::bspline_tap(t);
    }
    inv_kv = 1.0f / kv;
  }

DC_UNROLL
  for (int ty = -2; ty <= 2; ++ty) {
    const int qy = y + ty * s;
    if (qy < 0 || qy >= a.height) continue;  // tap outside the image: weight 0
    const std::ptrdiff_t row = static_cast<std::ptrdiff_t>(qy) * P;
    float hL = 0.0f, ha = 0.0f, hb = 0.0f, hk = 0.0f;  // unweighted: row sums
DC_UNROLL
    for (int tx = -2; tx <= 2; ++tx) {
      const int qx = x + tx * s;
      if (qx < 0 || qx >= a.width) continue;
      const std::ptrdiff_t q = row + qx;
      const float hw = px::bspline_tap(tx) * px::bspline_tap(ty);
      if (tx == 0 && ty == 0) {
        // The centre: w_I = w_D = 1 and w'_D = 0, no exp needed (as the CPU does).
        kI += hw;
        nL += hw * pL;
        na += hw * pa;
        nb += hw * pb;
        if (pvalid) {
          kD += hw;
          nD += hw * pd;
        }
        if (kGauss) {
          const float ht = px::bspline_tap(tx);
          hk += ht;
          hL += ht * (gsame ? pL : DC_LDG(a.gL + q));
          ha += ht * (gsame ? pa : DC_LDG(a.gA + q));
          hb += ht * (gsame ? pb : DC_LDG(a.gB + q));
        }
        continue;
      }
      const float qL = DC_LDG(a.inL + q), qa = DC_LDG(a.inA + q), qb = DC_LDG(a.inB + q);
      const float dL = pL - qL, da = pa - qa, db = pb - qb;
      const float wI = px::range_weight(dL * dL + da * da + db * db, a.inv_si);
      const float hwI = hw * wI;
      kI += hwI;
      nL += hwI * qL;
      na += hwI * qa;
      nb += hwI * qb;
      if (pvalid) {
        // Valid centre; a missing tap adds nothing (h' = 0, eq. 13).
        const float dq = DC_LDG(a.inD + q);
        if (dq >= 0.0f) {
          const float dd = pd - dq;
          const float wD = px::range_weight(dd * dd, a.inv_sd);
          const float wP = (1.0f - wD) * wI;  // eq. 14
          const float hD = hw * wD;
          const float hP = hw * wP;
          kD += hD;
          nD += hD * dq;
          kP += hP;  // eq. 15
          nP += hP * dq;
        }
      }
      if (kGauss) {
        const float ht = px::bspline_tap(tx);
        float gl, ga, gb;
        if (gsame) {
          gl = qL;
          ga = qa;
          gb = qb;
        } else {
          gl = DC_LDG(a.gL + q);
          ga = DC_LDG(a.gA + q);
          gb = DC_LDG(a.gB + q);
        }
        hk += ht;
        hL += ht * gl;
        ha += ht * ga;
        hb += ht * gb;
      }
    }
    if (kGauss) {
      if (hk != 1.0f) {  // a row cut by the image border (inside, the taps sum to 1 exactly)
        hL = hL / hk;
        ha = ha / hk;
        hb = hb / hk;
      }
      const float wv = px::bspline_tap(ty) * inv_kv;
      vL += wv * hL;
      va += wv * ha;
      vb += wv * hb;
    }
  }

  const float inv = 1.0f / kI;  // >= the centre tap's h > 0
  a.outL[pi] = nL * inv;
  a.outA[pi] = na * inv;
  a.outB[pi] = nb * inv;
  if (kGauss) {
    a.ogL[pi] = vL;
    a.ogA[pi] = va;
    a.ogB[pi] = vb;
  }

  float od;
  if (pvalid) {
    // eq. 16 where border bleeding is detected, else the edge-avoiding average.
    od = kP > a.epsilon ? nP / kP : nD / kD;
  } else {
    // Missing centre (eq. 12): gap filling alone, largest exponent subtracted.
    float emax = -INFINITY;
DC_UNROLL
    for (int ty = -2; ty <= 2; ++ty) {
      const int qy = y + ty * s;
      if (qy < 0 || qy >= a.height) continue;
      const std::ptrdiff_t row = static_cast<std::ptrdiff_t>(qy) * P;
DC_UNROLL
      for (int tx = -2; tx <= 2; ++tx) {
        const int qx = x + tx * s;
        if (qx < 0 || qx >= a.width) continue;
        const float dq = DC_LDG(a.inD + row + qx);
        if (!(dq >= 0.0f)) continue;
        emax = fmaxf(emax, DC_FMUL_RN(DC_FMUL_RN(-dq, dq), a.inv_sd));
      }
    }
    if (emax == -INFINITY) {
      od = px::kMissing;  // every tap missing: stays missing
    } else {
      float k = 0.0f, n = 0.0f;
DC_UNROLL
      for (int ty = -2; ty <= 2; ++ty) {
        const int qy = y + ty * s;
        if (qy < 0 || qy >= a.height) continue;
        const std::ptrdiff_t row = static_cast<std::ptrdiff_t>(qy) * P;
DC_UNROLL
        for (int tx = -2; tx <= 2; ++tx) {
          const int qx = x + tx * s;
          if (qx < 0 || qx >= a.width) continue;
          const float dq = DC_LDG(a.inD + row + qx);
          if (!(dq >= 0.0f)) continue;
          // The same rounded exponent as in the max, so the largest tap gets exp(0) = 1.
          const float e = DC_FSUB_RN(DC_FMUL_RN(DC_FMUL_RN(-dq, dq), a.inv_sd), emax);
          const float hwD = px::bspline_tap(tx) * px::bspline_tap(ty) * px::exp_neg(e);
          k += hwD;
          n += hwD * dq;
        }
      }
      od = n / k;
    }
  }
  a.outD[pi] = od;
}

template <bool kGauss>
__global__ void __launch_bounds__(detail::kLevelCols * detail::kLevelRows)
    joint_level_kernel(const JointArgs a) {
  int x, y;
  if (detail::level_pixel(a.width, a.height, a.spacing, a.per_class, &x, &y)) joint_pixel<kGauss>(a, x, y);
}

// Checks the arguments and fills the kernel's (shared by launch and emulation).
Status make_joint_args(PlaneGeometry g, int level, float sigma_image, float sigma_disparity, float epsilon,
                       ConstLabDevice img, const float* disp, LabDevice img_next, float* disp_next,
                       ConstLabDevice gauss, LabDevice gauss_next, JointArgs* out) {
  constexpr const char* kStage = "joint_level";
  if (Status s = detail::check_geometry(g, kStage); !s) return s;
  if (Status s = detail::check_level(level, kStage); !s) return s;
  if (img.empty()) return detail::null_plane(kStage, "an image input plane");
  if (disp == nullptr) return detail::null_plane(kStage, "the disparity input");
  if (img_next.empty()) return detail::null_plane(kStage, "an image output plane");
  if (disp_next == nullptr) return detail::null_plane(kStage, "the disparity output");
  if (!gauss.empty() && gauss_next.empty()) return detail::null_plane(kStage, "an unweighted output plane");
  if (!(sigma_image > 0.0f) || !(sigma_disparity > 0.0f))
    return {StatusCode::kInvalidArgument, "joint_level: sigma_image and sigma_disparity must be > 0"};
  const detail::LevelRows rows = detail::level_rows(g.height, level);
  JointArgs a{};
  a.inL = img.L;
  a.inA = img.a;
  a.inB = img.b;
  a.inD = disp;
  a.gL = gauss.L;
  a.gA = gauss.a;
  a.gB = gauss.b;
  a.outL = img_next.L;
  a.outA = img_next.a;
  a.outB = img_next.b;
  a.outD = disp_next;
  a.ogL = gauss_next.L;
  a.ogA = gauss_next.a;
  a.ogB = gauss_next.b;
  a.width = g.width;
  a.height = g.height;
  a.pitch = g.pitch;
  a.spacing = rows.spacing;
  a.per_class = rows.per_class;
  // As the CPU reference computes them (host float arithmetic).
  a.inv_si = 1.0f / px::level_sigma(sigma_image, level);
  a.inv_sd = 1.0f / px::level_sigma(sigma_disparity, level);
  a.epsilon = epsilon;
  *out = a;
  return Status::ok();
}

}  // namespace

Status launch_joint_level(PlaneGeometry g, int level, float sigma_image, float sigma_disparity,
                          float epsilon, ConstLabDevice img, const float* disp, LabDevice img_next,
                          float* disp_next, ConstLabDevice gauss, LabDevice gauss_next,
                          cudaStream_t stream) {
  JointArgs a;
  if (Status s = make_joint_args(g, level, sigma_image, sigma_disparity, epsilon, img, disp, img_next, disp_next,
                                 gauss, gauss_next, &a);
      !s)
    return s;
  const dim3 block(detail::kLevelCols, detail::kLevelRows);
  const dim3 grid = detail::level_grid(g.width, detail::level_rows(g.height, level));
  if (!gauss.empty()) {
    joint_level_kernel<true><<<grid, block, 0, stream>>>(a);
    DC_CUDA_LAUNCHED("joint_level_kernel<unweighted>", stream);
  } else {
    joint_level_kernel<false><<<grid, block, 0, stream>>>(a);
    DC_CUDA_LAUNCHED("joint_level_kernel", stream);
  }
  return Status::ok();
}

Status emulation::joint_level(PlaneGeometry g, int level, float sigma_image, float sigma_disparity, float epsilon,
                              ConstLabDevice img, const float* disp, LabDevice img_next, float* disp_next,
                              ConstLabDevice gauss, LabDevice gauss_next) {
  JointArgs a;
  if (Status s = make_joint_args(g, level, sigma_image, sigma_disparity, epsilon, img, disp, img_next, disp_next,
                                 gauss, gauss_next, &a);
      !s)
    return s;
  const bool with_gauss = !gauss.empty();
  detail::emulate_level_grid(g.width, g.height, detail::level_rows(g.height, level), [&](int x, int y) {
    if (with_gauss) joint_pixel<true>(a, x, y);
    else joint_pixel<false>(a, x, y);
  });
  return Status::ok();
}

namespace detail {
// Used by GpuDepthCue::create to tell "no kernel image for this device" apart.
cudaError_t probe_kernel_image() {
  cudaFuncAttributes attr;
  return cudaFuncGetAttributes(&attr, joint_level_kernel<true>);
}
}  // namespace detail

}  // namespace depthcue::cuda
