// The CPU reference of the depth-cue pipeline. See cpu_reference.h and
// ALGORITHM.md. Loops are arranged tap-outer, pixel-inner over one row, so that
// the compiler vectorises the pixel loop; the arithmetic is pixel_formulas.h's.
#include "depthcue/cpu_reference.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#if defined(_OPENMP)
#include <omp.h>
#endif

#include "depthcue/pixel_formulas.h"

// On x86-64 the hottest loops are also compiled for x86-64-v3 (AVX2 + FMA) and
// chosen at load time (GNU ifunc); every other CPU (aarch64, the VM tests'
// baseline x86-64) runs the portable build of the same source. Not under
// ThreadSanitizer: an ifunc resolver is instrumented like any function and runs
// while the dynamic loader relocates the program, before the TSan runtime is set
// up, so every program linking this file crashed before main() (the tsan preset).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__) && \
    !defined(__SANITIZE_THREAD__)
#define DEPTHCUE_HOT_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define DEPTHCUE_HOT_CLONES
#endif

namespace depthcue::cpu {
namespace {

// A 256-entry table of srgb_to_linear over the 8-bit codes (the same function,
// evaluated once).
struct SrgbTable {
  float v[256];
  SrgbTable() {
    for (int i = 0; i < 256; ++i) v[i] = px::srgb_to_linear(static_cast<float>(i) * (1.0f / 255.0f));
  }
};
const SrgbTable& srgb_table() {
  static const SrgbTable t;
  return t;
}


// One tap of the joint pass over a run of n pixels: p[] are the centres, q[] the
// tap's pixels (already offset). Accumulates the image EAAW sums and the
// disparity sums of the valid-centre rule. Kept free of branches and with
// restrict pointers so that it vectorises.
DEPTHCUE_HOT_CLONES
void joint_taps(const float* __restrict pL, const float* __restrict pa, const float* __restrict pb,
                const float* __restrict pd, const float* __restrict qL, const float* __restrict qa,
                const float* __restrict qb, const float* __restrict qd, int n, float hw, float inv_si,
                float inv_sd, float* __restrict kI, float* __restrict nL, float* __restrict na,
                float* __restrict nb, float* __restrict kD, float* __restrict nD,
                float* __restrict kP, float* __restrict nP) {
  for (int x = 0; x < n; ++x) {
    const float dL = pL[x] - qL[x], da = pa[x] - qa[x], db = pb[x] - qb[x];
    const float wI = px::range_weight(dL * dL + da * da + db * db, inv_si);
    const float hwI = hw * wI;
    kI[x] += hwI;
    nL[x] += hwI * qL[x];
    na[x] += hwI * qa[x];
    nb[x] += hwI * qb[x];
    // Disparity, valid-centre rule; missing taps have h' = 0 (eq. 13).
    const float dq = qd[x];
    const float hv = hw * static_cast<float>(dq >= 0.0f);
    const float dd = pd[x] - dq;
    const float wD = px::range_weight(dd * dd, inv_sd);
    const float wP = (1.0f - wD) * wI;  // eq. 14
    kD[x] += hv * wD;
    nD[x] += hv * wD * dq;
    kP[x] += hv * wP;  // eq. 15
    nP[x] += hv * wP * dq;
  }
}

// The centre tap of the joint pass (q = p): both range weights are 1 and the
// refinement weight (1 - w_D) w_I is 0; a missing centre adds nothing to the
// disparity sums (h' = 0).
DEPTHCUE_HOT_CLONES
void centre_tap(const float* __restrict pL, const float* __restrict pa, const float* __restrict pb,
                const float* __restrict pd, int n, float hw, float* __restrict kI, float* __restrict nL,
                float* __restrict na, float* __restrict nb, float* __restrict kD, float* __restrict nD) {
  for (int x = 0; x < n; ++x) {
    kI[x] += hw;
    nL[x] += hw * pL[x];
    na[x] += hw * pa[x];
    nb[x] += hw * pb[x];
    const float hv = hw * static_cast<float>(pd[x] >= 0.0f);
    kD[x] += hv;
    nD[x] += hv * pd[x];
  }
}

// Missing centre (eq. 12): c'(p) = 0, the gap-filling rule alone, with the
// largest exponent subtracted before exp (ALGORITHM.md, Numerics). Every tap
// missing: stays missing.
float fill_missing_centre(const ImageF& disp, int x, int y, int s, float inv_sd) {
  const int w = disp.width(), h = disp.height();
  float emax = -INFINITY;
  for (int ty = -2; ty <= 2; ++ty) {
    const int qy = y + ty * s;
    if (qy < 0 || qy >= h) continue;
    const float* qd = disp.row(qy);
    for (int tx = -2; tx <= 2; ++tx) {
      const int q = x + tx * s;
      if (q < 0 || q >= w || !(qd[q] >= 0.0f)) continue;
      emax = std::max(emax, -qd[q] * qd[q] * inv_sd);
    }
  }
  if (emax == -INFINITY) return px::kMissing;
  float k = 0.0f, n = 0.0f;
  for (int ty = -2; ty <= 2; ++ty) {
    const int qy = y + ty * s;
    if (qy < 0 || qy >= h) continue;
    const float* qd = disp.row(qy);
    for (int tx = -2; tx <= 2; ++tx) {
      const int q = x + tx * s;
      if (q < 0 || q >= w || !(qd[q] >= 0.0f)) continue;
      const float hwD = px::bspline_tap(tx) * px::bspline_tap(ty) * px::exp_neg(-qd[q] * qd[q] * inv_sd - emax);
      k += hwD;
      n += hwD * qd[q];
    }
  }
  return n / k;
}

// acc += a * x over n values.
DEPTHCUE_HOT_CLONES
void axpy(const float* __restrict x, int n, float a, float* __restrict acc) {
  for (int i = 0; i < n; ++i) acc[i] += a * x[i];
}

// One tap of the masked unweighted pass: missing values (< 0) get weight 0.
DEPTHCUE_HOT_CLONES
void masked_taps(const float* __restrict q, int n, float hw, float* __restrict k, float* __restrict acc) {
  for (int x = 0; x < n; ++x) {
    const float v = static_cast<float>(q[x] >= 0.0f);
    k[x] += hw * v;
    acc[x] += hw * v * q[x];
  }
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

void srgb8_to_lab(ImageView<const std::uint8_t> rgb, LabPlanes& lab) {
  lab.resize(rgb.width, rgb.height);
  const float* lut = srgb_table().v;
  const int w = rgb.width;
#pragma omp parallel for schedule(static)
  for (int y = 0; y < rgb.height; ++y) {
    const std::uint8_t* s = rgb.row(y);
    float* L = lab.L.row(y);
    float* A = lab.a.row(y);
    float* B = lab.b.row(y);
    for (int x = 0; x < w; ++x) {
      const px::Lab c = px::linear_rgb_to_lab(lut[s[3 * x]], lut[s[3 * x + 1]], lut[s[3 * x + 2]]);
      L[x] = c.L;
      A[x] = c.a;
      B[x] = c.b;
    }
  }
}

void lab_to_srgb8(const LabPlanes& lab, ImageView<std::uint8_t> rgb) {
  const int w = lab.width();
#pragma omp parallel for schedule(static)
  for (int y = 0; y < lab.height(); ++y) {
    const float* L = lab.L.row(y);
    const float* A = lab.a.row(y);
    const float* B = lab.b.row(y);
    std::uint8_t* d = rgb.row(y);
    for (int x = 0; x < w; ++x) px::lab_to_srgb8({L[x], A[x], B[x]}, d[3 * x], d[3 * x + 1], d[3 * x + 2]);
  }
}

long long sanitize_disparity(ImageView<const float> in, ImageF& out) {
  out.resize(in.width, in.height);
  long long valid = 0;
#pragma omp parallel for schedule(static) reduction(+ : valid)
  for (int y = 0; y < in.height; ++y) {
    const float* s = in.row(y);
    float* d = out.row(y);
    for (int x = 0; x < in.width; ++x) {
      const bool ok = px::is_valid_disparity(s[static_cast<std::ptrdiff_t>(x) * in.channels]);
      d[x] = ok ? s[static_cast<std::ptrdiff_t>(x) * in.channels] : px::kMissing;
      valid += ok;
    }
  }
  return valid;
}

namespace {

// The eight running sums of one row of the joint pass.
struct JointSums {
  float *kI, *nL, *na, *nb, *kD, *nD, *kP, *nP;
  JointSums at(int x) const { return {kI + x, nL + x, na + x, nb + x, kD + x, nD + x, kP + x, nP + x}; }
};

// One pair of rows (y, y2 = y + ty s), y2 != y, at a horizontal tap offset: the
// range weights of p = (x, y) and q = (x + off, y2) are symmetric, so they are
// computed once (pair_weights) and added to p's sums with tap q and to q's sums
// with tap p (side_sums), each side with its own h' = h [tap valid] (eq. 13).
DEPTHCUE_HOT_CLONES
void pair_weights(const float* __restrict pL, const float* __restrict pa, const float* __restrict pb,
                  const float* __restrict pd, const float* __restrict qL, const float* __restrict qa,
                  const float* __restrict qb, const float* __restrict qd, int n, float inv_si, float inv_sd,
                  float* __restrict wI, float* __restrict wD) {
  for (int x = 0; x < n; ++x) {
    const float dL = pL[x] - qL[x], da = pa[x] - qa[x], db = pb[x] - qb[x];
    wI[x] = px::range_weight(dL * dL + da * da + db * db, inv_si);  // eq. 3
    const float dd = pd[x] - qd[x];
    wD[x] = px::range_weight(dd * dd, inv_sd);
  }
}
DEPTHCUE_HOT_CLONES
void side_sums(const float* __restrict wI, const float* __restrict wD, float hw, const float* __restrict tL,
               const float* __restrict ta, const float* __restrict tb, const float* __restrict td, int n,
               float* __restrict kI, float* __restrict nL, float* __restrict na, float* __restrict nb,
               float* __restrict kD, float* __restrict nD, float* __restrict kP, float* __restrict nP) {
  for (int x = 0; x < n; ++x) {
    const float hwI = hw * wI[x];
    kI[x] += hwI;
    nL[x] += hwI * tL[x];
    na[x] += hwI * ta[x];
    nb[x] += hwI * tb[x];
    const float hv = hw * static_cast<float>(td[x] >= 0.0f);
    const float wP = (1.0f - wD[x]) * wI[x];  // eq. 14
    kD[x] += hv * wD[x];
    nD[x] += hv * wD[x] * td[x];
    kP[x] += hv * wP;  // eq. 15
    nP[x] += hv * wP * td[x];
  }
}

// Per-thread ring of row sums for the band-wise joint pass (grown, never shrunk).
struct JointRing {
  std::vector<float> data;
  std::vector<float> wI, wD;  // one pair's weights
  int rows = 0, width = 0;
  void resize(int r, int w) {
    rows = r;
    width = w;
    const std::size_t need = static_cast<std::size_t>(r) * static_cast<std::size_t>(w) * 8;
    if (data.size() < need) data.assign(need, 0.0f);
    if (wI.size() < static_cast<std::size_t>(w)) {
      wI.assign(static_cast<std::size_t>(w), 0.0f);
      wD.assign(static_cast<std::size_t>(w), 0.0f);
    }
  }
  JointSums row(int slot) {
    float* b = data.data() + static_cast<std::size_t>(slot) * width * 8;
    const std::size_t w = static_cast<std::size_t>(width);
    return {b, b + w, b + 2 * w, b + 3 * w, b + 4 * w, b + 5 * w, b + 6 * w, b + 7 * w};
  }
};

}  // namespace

void joint_level(const LabPlanes& img, const ImageF& disp, int level, float sigma_image,
                 float sigma_disparity, float epsilon, LabPlanes& img_next, ImageF& disp_next) {
  const int w = img.width();
  const int h = img.height();
  img_next.resize(w, h);
  disp_next.resize(w, h);
  const int s = px::tap_spacing(level);
  const float inv_si = 1.0f / px::level_sigma(sigma_image, level);
  const float inv_sd = 1.0f / px::level_sigma(sigma_disparity, level);

  // Each thread takes a band of rows and walks it top to bottom. A row pair
  // (y, y + ty s) with ty = 1, 2 is weighed once and added to both rows' sums
  // (the range weights are symmetric), so the sums of row y + ty s are kept in a
  // ring of 2s + 1 rows until they are complete. Pairs that cross the band's
  // upper edge are added to the band's side only (the rows above belong to the
  // band above, which adds them to its own side). Taps within a row (ty = 0)
  // are weighed per centre.
  const int ring_rows = 2 * s + 1;
#pragma omp parallel
  {
#if defined(_OPENMP)
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
#else
    const int t = 0, nt = 1;
#endif
    const int b0 = static_cast<int>(static_cast<long long>(h) * t / nt);
    const int b1 = static_cast<int>(static_cast<long long>(h) * (t + 1) / nt);
    static thread_local JointRing ring;
    ring.resize(ring_rows, w);
    auto slot = [&](int y) { return (y - b0) % ring_rows; };
    auto zero = [&](int y) {
      JointSums r = ring.row(slot(y));
      std::fill_n(r.kI, static_cast<std::size_t>(w) * 8, 0.0f);
    };
    for (int y = b0; y < std::min(b1, b0 + 2 * s); ++y) zero(y);

    for (int y = std::max(0, b0 - 2 * s); y < b1; ++y) {
      const bool in_band = y >= b0;
      if (in_band && y + 2 * s < b1) zero(y + 2 * s);  // first touched now, by the ty = 2 pairs
      const float* pL = img.L.row(y);
      const float* pa = img.a.row(y);
      const float* pb = img.b.row(y);
      const float* pd = disp.row(y);
      if (in_band) {
        JointSums acc = ring.row(slot(y));
        for (int tx = -2; tx <= 2; ++tx) {
          const float hw = px::bspline_tap(tx) * px::bspline_tap(0);
          if (tx == 0) {  // the centre: w_I = w_D = 1, w'_D = 0, no exp needed
            centre_tap(pL, pa, pb, pd, w, hw, acc.kI, acc.nL, acc.na, acc.nb, acc.kD, acc.nD);
            continue;
          }
          const int off = tx * s;
          const int x0 = std::max(0, -off);
          const int x1 = std::min(w, w - off);
          if (x1 <= x0) continue;
          const JointSums a = acc.at(x0);
          joint_taps(pL + x0, pa + x0, pb + x0, pd + x0, pL + x0 + off, pa + x0 + off, pb + x0 + off,
                     pd + x0 + off, x1 - x0, hw, inv_si, inv_sd, a.kI, a.nL, a.na, a.nb, a.kD, a.nD,
                     a.kP, a.nP);
        }
      }
      for (int ty = 1; ty <= 2; ++ty) {
        const int y2 = y + ty * s;
        if (y2 >= h) break;  // tap outside the image: weight 0
        const bool p_side = in_band;
        const bool q_side = y2 >= b0 && y2 < b1;
        if (!p_side && !q_side) continue;
        const float* qL = img.L.row(y2);
        const float* qa = img.a.row(y2);
        const float* qb = img.b.row(y2);
        const float* qd = disp.row(y2);
        JointSums sp = p_side ? ring.row(slot(y)) : JointSums{};
        JointSums sq = q_side ? ring.row(slot(y2)) : JointSums{};
        for (int tx = -2; tx <= 2; ++tx) {
          const float hw = px::bspline_tap(tx) * px::bspline_tap(ty);
          const int off = tx * s;
          const int x0 = std::max(0, -off);
          const int x1 = std::min(w, w - off);
          if (x1 <= x0) continue;
          const int n = x1 - x0;
          pair_weights(pL + x0, pa + x0, pb + x0, pd + x0, qL + x0 + off, qa + x0 + off, qb + x0 + off,
                       qd + x0 + off, n, inv_si, inv_sd, ring.wI.data(), ring.wD.data());
          if (p_side) {
            const JointSums a = sp.at(x0);
            side_sums(ring.wI.data(), ring.wD.data(), hw, qL + x0 + off, qa + x0 + off, qb + x0 + off,
                      qd + x0 + off, n, a.kI, a.nL, a.na, a.nb, a.kD, a.nD, a.kP, a.nP);
          }
          if (q_side) {
            const JointSums a = sq.at(x0 + off);
            side_sums(ring.wI.data(), ring.wD.data(), hw, pL + x0, pa + x0, pb + x0, pd + x0, n, a.kI,
                      a.nL, a.na, a.nb, a.kD, a.nD, a.kP, a.nP);
          }
        }
      }
      // Row y is now complete: it got every pair (y - ty s, y) in earlier
      // iterations (from the halo above the band too) and (y, y + ty s) now.
      if (!in_band) continue;
      const JointSums acc = ring.row(slot(y));
      float* oL = img_next.L.row(y);
      float* oa = img_next.a.row(y);
      float* ob = img_next.b.row(y);
      float* od = disp_next.row(y);
      for (int x = 0; x < w; ++x) {
        const float inv = 1.0f / acc.kI[x];  // >= the centre tap's h > 0
        oL[x] = acc.nL[x] * inv;
        oa[x] = acc.na[x] * inv;
        ob[x] = acc.nb[x] * inv;
        if (pd[x] >= 0.0f) {
          // eq. 16 where a border-bleeding artefact is detected, else the
          // ordinary edge-avoiding average (kD >= the centre's h > 0).
          od[x] = acc.kP[x] > epsilon ? acc.nP[x] / acc.kP[x] : acc.nD[x] / acc.kD[x];
        } else {
          od[x] = fill_missing_centre(disp, x, y, s, inv_sd);
        }
      }
    }
  }
}

void unweighted_level(const ImageF& in, int level, ImageF& out, ImageF& tmp) {
  const int w = in.width();
  const int h = in.height();
  out.resize(w, h);
  tmp.resize(w, h);
  const int s = px::tap_spacing(level);
  // Horizontal pass into tmp, normalised by the taps inside the row. Interior
  // pixels (all five taps inside) take the vectorised tap-outer loop; the border
  // pixels the normalised scalar one.
  const int lo = std::min(w, 2 * s);
  const int hi = std::max(lo, w - 2 * s);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    const float* src = in.row(y);
    float* dst = tmp.row(y);
    auto border = [&](int x) {
      float n = 0.0f, k = 0.0f;
      for (int t = -2; t <= 2; ++t) {
        const int q = x + t * s;
        if (q < 0 || q >= w) continue;
        const float hw = px::bspline_tap(t);
        k += hw;
        n += hw * src[q];
      }
      dst[x] = n / k;
    };
    for (int x = 0; x < lo; ++x) border(x);
    for (int x = hi; x < w; ++x) border(x);
    if (hi > lo) {
      std::fill(dst + lo, dst + hi, 0.0f);
      for (int t = -2; t <= 2; ++t) axpy(src + lo + t * s, hi - lo, px::bspline_tap(t), dst + lo);
    }
  }
  // Vertical pass into out (the in-bounds set is a product, so the separable
  // normalisation equals the 2-D one).
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y) {
    float* dst = out.row(y);
    float k = 0.0f;
    for (int t = -2; t <= 2; ++t) {
      const int qy = y + t * s;
      if (qy >= 0 && qy < h) k += px::bspline_tap(t);
    }
    const float inv = 1.0f / k;
    std::fill_n(dst, w, 0.0f);
    for (int t = -2; t <= 2; ++t) {
      const int qy = y + t * s;
      if (qy < 0 || qy >= h) continue;
      axpy(tmp.row(qy), w, px::bspline_tap(t) * inv, dst);
    }
  }
}

void unweighted_level_masked(const ImageF& in, int level, ImageF& out) {
  const int w = in.width();
  const int h = in.height();
  out.resize(w, h);
  const int s = px::tap_spacing(level);
#pragma omp parallel
  {
    static thread_local std::vector<float> kbuf, nbuf;
    if (static_cast<int>(kbuf.size()) < w) {
      kbuf.assign(static_cast<std::size_t>(w), 0.0f);
      nbuf.assign(static_cast<std::size_t>(w), 0.0f);
    }
#pragma omp for schedule(static)
    for (int y = 0; y < h; ++y) {
      float* __restrict k = kbuf.data();
      float* __restrict n = nbuf.data();
      std::fill_n(k, w, 0.0f);
      std::fill_n(n, w, 0.0f);
      for (int ty = -2; ty <= 2; ++ty) {
        const int qy = y + ty * s;
        if (qy < 0 || qy >= h) continue;
        const float* __restrict src = in.row(qy);
        for (int tx = -2; tx <= 2; ++tx) {
          const int off = tx * s;
          const int x0 = std::max(0, -off);
          const int x1 = std::min(w, w - off);
          const float hw = px::bspline_tap(tx) * px::bspline_tap(ty);
          masked_taps(src + x0 + off, x1 - x0, hw, k + x0, n + x0);
        }
      }
      float* dst = out.row(y);
      for (int x = 0; x < w; ++x) dst[x] = k[x] > 0.0f ? n[x] / k[x] : px::kMissing;
    }
  }
}

namespace {

// d = c - c_next into `detail`, for each plane.
void store_detail(const ImageF& c, const ImageF& next, ImageF& detail) {
  detail.resize(c.width(), c.height());
#pragma omp parallel for schedule(static)
  for (int y = 0; y < c.height(); ++y) {
    const float* a = c.row(y);
    const float* b = next.row(y);
    float* d = detail.row(y);
    for (int x = 0; x < c.width(); ++x) d[x] = a[x] - b[x];
  }
}
// The same for a disparity plane: 0 where either value is missing.
void store_disparity_detail(const ImageF& c, const ImageF& next, ImageF& detail) {
  detail.resize(c.width(), c.height());
#pragma omp parallel for schedule(static)
  for (int y = 0; y < c.height(); ++y) {
    const float* a = c.row(y);
    const float* b = next.row(y);
    float* d = detail.row(y);
    for (int x = 0; x < c.width(); ++x) d[x] = (a[x] >= 0.0f && b[x] >= 0.0f) ? a[x] - b[x] : 0.0f;
  }
}
void copy_plane(const ImageF& src, ImageF& dst) {
  dst.resize(src.width(), src.height());
#pragma omp parallel for schedule(static)
  for (int y = 0; y < src.height(); ++y) std::copy_n(src.row(y), src.width(), dst.row(y));
}
void copy_lab(const LabPlanes& src, LabPlanes& dst) {
  for (int c = 0; c < 3; ++c) copy_plane(src.plane(c), dst.plane(c));
}

}  // namespace

void decompose(const LabPlanes& lab, const ImageF& disparity, const Params& p, Decomposition& dec,
               FrameTimings* timings, const ImageF* refined) {
  const int w = lab.width();
  const int h = lab.height();
  const int n = p.levels;
  dec.levels = n;
  auto t0 = std::chrono::steady_clock::now();

  // Joint pass: image EAAW + disparity (sharing w_I), level by level.
  const LabPlanes* img = &lab;
  const ImageF* disp = &disparity;
  for (int i = 0; i < n; ++i) {
    LabPlanes& img_next = dec.img_work[i & 1];
    ImageF& disp_next = dec.disp_work[i & 1];
    joint_level(*img, *disp, i, p.sigma_image, p.sigma_disparity, p.epsilon, img_next, disp_next);
    for (int c = 0; c < 3; ++c) store_detail(img->plane(c), img_next.plane(c), dec.B_d[i].plane(c));
    img = &img_next;
    disp = &disp_next;
  }
  copy_lab(*img, dec.B_c);
  copy_plane(refined ? *refined : *disp, dec.D_c);
  if (timings) timings->add("eaaw_decompose", ms_since(t0));

  // Unweighted image decomposition.
  t0 = std::chrono::steady_clock::now();
  const LabPlanes* g = &lab;
  for (int i = 0; i < n; ++i) {
    LabPlanes& next = dec.gauss_work[i & 1];
    next.resize(w, h);
    for (int c = 0; c < 3; ++c) {
      unweighted_level(g->plane(c), i, next.plane(c), dec.tmp);
      store_detail(g->plane(c), next.plane(c), dec.G_d[i].plane(c));
    }
    g = &next;
  }
  copy_lab(*g, dec.G_c);
  if (timings) timings->add("unweighted_image", ms_since(t0));

  // Unweighted disparity decomposition of D_c (missing taps skipped).
  t0 = std::chrono::steady_clock::now();
  const ImageF* u = &dec.D_c;
  for (int i = 0; i < n; ++i) {
    ImageF& next = dec.disp_work[i & 1];
    unweighted_level_masked(*u, i, next);
    store_disparity_detail(*u, next, dec.U_d[i]);
    u = &next;
  }
  copy_plane(*u, dec.U_c);
  if (timings) timings->add("unweighted_disparity", ms_since(t0));
}

void recompose(const LabPlanes& lab, const Decomposition& dec, const Params& p, LabPlanes& out) {
  const int w = lab.width();
  const int h = lab.height();
  const int n = dec.levels;
  out.resize(w, h);
  const DofModel m = make_dof_model(p);
  const EffectSwitches e = p.effects;

#pragma omp parallel
  {
    // Row scratch: the defocus level and the DOF and local-contrast sums.
    static thread_local std::vector<float> scratch;
    if (scratch.size() < static_cast<std::size_t>(w) * 7) scratch.assign(static_cast<std::size_t>(w) * 7, 0.0f);
#pragma omp for schedule(static)
    for (int y = 0; y < h; ++y) {
      float* __restrict eta = scratch.data();
      float* __restrict dL = eta + w;
      float* __restrict da = dL + w;
      float* __restrict db = da + w;
      float* __restrict cL = db + w;
      float* __restrict ca = cL + w;
      float* __restrict cb = ca + w;
      const float* dc = dec.D_c.row(y);
      const float* uc = dec.U_c.row(y);
      for (int x = 0; x < w; ++x) {
        const float d = dc[x];
        // Blur-discontinuity removal: in front of the focus use the blurred U_c.
        const float r = d >= 0.0f ? px::blur_radius(px::blur_disparity(d, uc[x], m), m) : 0.0f;  // missing: in focus
        eta[x] = px::defocus_level(r);
      }
      if (e.dof || e.local_contrast) {
        std::copy_n(dec.G_c.L.row(y), w, dL);
        std::copy_n(dec.G_c.a.row(y), w, da);
        std::copy_n(dec.G_c.b.row(y), w, db);
        std::copy_n(dec.B_c.L.row(y), w, cL);
        std::copy_n(dec.B_c.a.row(y), w, ca);
        std::copy_n(dec.B_c.b.row(y), w, cb);
        for (int i = n - 1; i >= 0; --i) {
          const float* gL = dec.G_d[i].L.row(y);
          const float* ga = dec.G_d[i].a.row(y);
          const float* gb = dec.G_d[i].b.row(y);
          const float* bL = dec.B_d[i].L.row(y);
          const float* ba = dec.B_d[i].a.row(y);
          const float* bb = dec.B_d[i].b.row(y);
          const float gamma = p.gamma[i];
          for (int x = 0; x < w; ++x) {
            const float beta = px::level_beta(i, eta[x]);
            dL[x] += beta * gL[x];  // eq. 19
            da[x] += beta * ga[x];
            db[x] += beta * gb[x];
            const float g = gamma * beta;  // eq. 23 (erratum: gain and beta inside the sum)
            cL[x] += g * bL[x];
            ca[x] += g * ba[x];
            cb[x] += g * bb[x];
          }
        }
      }
      const float* iL = lab.L.row(y);
      const float* ia = lab.a.row(y);
      const float* ib = lab.b.row(y);
      float* oL = out.L.row(y);
      float* oa = out.a.row(y);
      float* ob = out.b.row(y);
      for (int x = 0; x < w; ++x) {
        px::Lab o{iL[x], ia[x], ib[x]};
        if (e.dof && e.local_contrast) {
          const float th = px::contrast_blend_theta(px::level_beta(0, eta[x]));  // eq. 24-25
          o = {th * cL[x] + (1.0f - th) * dL[x], th * ca[x] + (1.0f - th) * da[x],
               th * cb[x] + (1.0f - th) * db[x]};
        } else if (e.dof) {
          o = {dL[x], da[x], db[x]};
        } else if (e.local_contrast) {
          o = {cL[x], ca[x], cb[x]};
        }
        const float d = dc[x];
        const bool valid = d >= 0.0f;
        if (e.depth_usm && valid && uc[x] >= 0.0f) o.L += p.rho * (d - uc[x]);  // eq. 26: rho sum U_d
        if (e.desaturation && valid && !px::in_front_of_focus(d, m)) {       // eq. 27, Z > z0
          const float f = px::desaturation_factor(eta[x], p.xi);
          o.a *= f;
          o.b *= f;
        }
        oL[x] = o.L;
        oa[x] = o.a;
        ob[x] = o.b;
      }
    }
  }
}

}  // namespace depthcue::cpu
