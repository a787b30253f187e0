// The two wavefront sweeps of our SGM (docs/STEREO.md, "GPU implementation").
//
// Sweep coordinates (u, v): forward u = x, v = y; backward u = W-1-x, v = H-1-y.
// In them every sweep aggregates the same paths: H from (u-1, v), V from (u, v-1)
// and, for 8 paths, D1 from (u-1, v-1) and D2 from (u+1, v-1). Forward these are
// ->, down, down-right, down-left; backward <-, up, up-left, up-right.
//
// One warp per row v; lane l holds the disparity indices [l*DPL, (l+1)*DPL) as
// DPL/2 packed 16-bit pairs (padded to 32*DPL; indices >= num_disparities hold
// kBigCost). A block holds R consecutive rows and one extra warp. Row v hands its
// V/D1/D2 vectors and their minima, pixel by pixel, to row v+1 through a ring of
// RING entries in shared memory with two counters (entries produced, entries the
// consumer no longer needs; acquire/release at block scope). Row v+1 processes
// pixel u once row v has produced u+1 (8 paths) or u (4 paths), so rows run a
// couple of pixels apart, all at once. Between blocks the extra warp copies the
// block's last row out to a global buffer and releases a counter every
// `publish_every` pixels (gpu scope); the next block's extra warp polls it and
// copies the entries into that block's first ring. Blocks take their band number
// from an atomic ticket, so a band only ever waits for one that started earlier:
// no deadlock whatever the scheduling order.
//
// The forward sweep writes S_f = sum of its paths (16 bits per pixel and padded
// disparity). The backward sweep adds its own paths to S_f (prefetched with
// cp.async) and does winner-takes-all (argmin, the uniqueness test, the parabola,
// the confidence) and the right view's argmin along the diagonal (a rolling
// per-row buffer in shared memory) on the spot, so S is read once and never
// written.
#include <cuda/atomic>
#include <cuda_pipeline.h>

#include "depthcue/stereo/sgm_formulas.h"
#include "stereo_kernels.h"

namespace depthcue::cuda::stereo::detail {
namespace {

namespace sgm = depthcue::stereo::sgm;

constexpr unsigned kFull = 0xFFFFFFFFu;
constexpr std::uint32_t kBig2 = sgm::kBigCost | (sgm::kBigCost << 16);
constexpr int kMaxChunks = 8;  // 16-byte chunks a lane of the extra warp moves per round

template <int DPL>
constexpr int max_threads() {
  return DPL >= 16 ? 256 : 512;
}
template <int DPL>
constexpr int prefetch_depth() {
  return DPL >= 16 ? 4 : 8;
}

template <int DPL>
struct Vec {
  std::uint32_t w[DPL / 2];
};

template <int DPL>
__device__ __forceinline__ void load_vec(const void* p, Vec<DPL>& v) {
  if constexpr (DPL == 2) {
    v.w[0] = *static_cast<const std::uint32_t*>(p);
  } else if constexpr (DPL == 4) {
    const uint2 t = *static_cast<const uint2*>(p);
    v.w[0] = t.x;
    v.w[1] = t.y;
  } else {
#pragma unroll
    for (int c = 0; c < DPL / 8; ++c) {
      const uint4 t = static_cast<const uint4*>(p)[c];
      v.w[4 * c] = t.x;
      v.w[4 * c + 1] = t.y;
      v.w[4 * c + 2] = t.z;
      v.w[4 * c + 3] = t.w;
    }
  }
}

template <int DPL>
__device__ __forceinline__ void store_vec(void* p, const Vec<DPL>& v) {
  if constexpr (DPL == 2) {
    *static_cast<std::uint32_t*>(p) = v.w[0];
  } else if constexpr (DPL == 4) {
    *static_cast<uint2*>(p) = make_uint2(v.w[0], v.w[1]);
  } else {
#pragma unroll
    for (int c = 0; c < DPL / 8; ++c)
      static_cast<uint4*>(p)[c] = make_uint4(v.w[4 * c], v.w[4 * c + 1], v.w[4 * c + 2], v.w[4 * c + 3]);
  }
}

template <int DPL>
__device__ __forceinline__ void copy_async(void* dst, const void* src) {
  if constexpr (DPL == 2) {
    __pipeline_memcpy_async(dst, src, 4);
  } else if constexpr (DPL == 4) {
    __pipeline_memcpy_async(dst, src, 8);
  } else {
#pragma unroll
    for (int c = 0; c < DPL / 8; ++c)
      __pipeline_memcpy_async(static_cast<uint4*>(dst) + c, static_cast<const uint4*>(src) + c, 16);
  }
}

__device__ __forceinline__ int ld_acquire_block(int* p) {
  return ::cuda::atomic_ref<int, ::cuda::thread_scope_block>(*p).load(::cuda::memory_order_acquire);
}
__device__ __forceinline__ void st_release_block(int* p, int v) {
  ::cuda::atomic_ref<int, ::cuda::thread_scope_block>(*p).store(v, ::cuda::memory_order_release);
}
__device__ __forceinline__ int ld_acquire_device(int* p) {
  return ::cuda::atomic_ref<int, ::cuda::thread_scope_device>(*p).load(::cuda::memory_order_acquire);
}
__device__ __forceinline__ void st_release_device(int* p, int v) {
  ::cuda::atomic_ref<int, ::cuda::thread_scope_device>(*p).store(v, ::cuda::memory_order_release);
}

// A spin that cannot hang the GPU: after ~4 s without progress the kernel traps
// (cudaErrorLaunchFailure), which the host reports, instead of waiting forever.
struct Watchdog {
  long long start = 0;
  __device__ __forceinline__ void check() {
    const long long now = clock64();
    if (start == 0) {
      start = now;
    } else if (now - start > (1ll << 33)) {
      __trap();
    }
  }
};
__device__ __forceinline__ void wait_at_least(int* counter, int value) {
  if (ld_acquire_block(counter) >= value) return;
  Watchdog w;
  while (ld_acquire_block(counter) < value) w.check();
}

// One path step for the lane's DPL disparities (docs/STEREO.md):
//   L(k) = C(k) + min(P(k), P(k-1) + P1, P(k+1) + P1, m + P2) - m
// where P is the predecessor's vector and m its minimum; with no predecessor
// (valid == false) P = 0 and m = 0, which gives L = C. Indices >= n are set to
// kBigCost. Returns the warp-wide minimum of the new vector in *out_min.
template <int DPL>
__device__ __forceinline__ void path_step(const Vec<DPL>& prev, std::uint32_t prev_min, bool valid,
                                          const Vec<DPL>& cost, std::uint32_t p1x2, std::uint32_t p2,
                                          const Vec<DPL>& mask, int lane, Vec<DPL>& out, std::uint32_t* out_min) {
  constexpr int NP = DPL / 2;
  std::uint32_t P[NP];
#pragma unroll
  for (int i = 0; i < NP; ++i) P[i] = valid ? prev.w[i] : 0u;
  const std::uint32_t m = valid ? prev_min : 0u;
  std::uint32_t left = __shfl_up_sync(kFull, P[NP - 1], 1);
  std::uint32_t right = __shfl_down_sync(kFull, P[0], 1);
  if (lane == 0) left = kBig2;
  if (lane == 31) right = kBig2;
  const std::uint32_t mp2 = (m + p2) * 0x10001u;
  const std::uint32_t m2 = m * 0x10001u;
  std::uint32_t mn = 0xFFFFFFFFu;
#pragma unroll
  for (int i = 0; i < NP; ++i) {
    const std::uint32_t lo = i == 0 ? left : P[i - 1];
    const std::uint32_t hi = i == NP - 1 ? right : P[i + 1];
    const std::uint32_t qm = __byte_perm(lo, P[i], 0x5432);  // (P(k-1), P(k)) for k = 2i, 2i+1
    const std::uint32_t qp = __byte_perm(P[i], hi, 0x5432);  // (P(k+1), P(k+2))
    const std::uint32_t t = __vimin3_u16x2(P[i], __viaddmin_u16x2(qm, p1x2, mp2), qp + p1x2);
    // t >= m in each half and the result < 2^16: plain 32-bit arithmetic is exact.
    std::uint32_t L = t + cost.w[i] - m2;
    L = (L & ~mask.w[i]) | (kBig2 & mask.w[i]);
    out.w[i] = L;
    mn = __vminu2(mn, L);
  }
  const std::uint32_t lo = mn & 0xFFFFu, hi = mn >> 16;
  *out_min = __reduce_min_sync(kFull, lo < hi ? lo : hi);
}

// Shared-memory layout of a block (host and device compute it alike).
struct Layout {
  std::size_t rings, prod, cons, p2tab, band, pf, total;
  int pf_stride;  // bytes per compute warp in the backward extras
};
__host__ __device__ inline Layout layout(bool forward, int dpl, int rows, int ring, int entry_bytes, int pf_depth) {
  Layout l{};
  const int dp = 32 * dpl;
  l.rings = 0;
  l.prod = static_cast<std::size_t>(rows + 1) * ring * entry_bytes;
  l.cons = l.prod + static_cast<std::size_t>(rows + 1) * 4;
  l.p2tab = (l.cons + static_cast<std::size_t>(rows + 1) * 4 + 15) / 16 * 16;
  l.band = l.p2tab + 256 * 2;
  l.pf = l.band + 16;
  l.pf_stride = forward ? 0 : pf_depth * dp * 2 + dp * 4;
  l.total = l.pf + static_cast<std::size_t>(l.pf_stride) * rows;
  return l;
}

template <int DPL, bool EIGHT>
__device__ __forceinline__ void handoff_warp(const SweepArgs& a, int band, int lane, unsigned char* rings, int* prod,
                                             int* cons) {
  const int R = a.rows_per_block, RING = a.ring, W = a.width, E = a.entry_bytes;
  const bool load = band > 0;
  const bool publish = band < a.bands - 1;
  if (!load && !publish) return;
  unsigned char* ring0 = rings;
  unsigned char* ring_last = rings + static_cast<std::size_t>(R) * RING * E;
  const std::size_t band_bytes = static_cast<std::size_t>(W) * E;
  const unsigned char* src = a.handoff + static_cast<std::size_t>(band > 0 ? band - 1 : 0) * band_bytes;
  unsigned char* dst = a.handoff + static_cast<std::size_t>(band) * band_bytes;
  int* flag_in = &a.control[1 + (band > 0 ? band - 1 : 0)];
  int* flag_out = &a.control[1 + band];
  const int cpe = E / 16;  // chunks per entry
  const int per_round = (kMaxChunks * 32) / cpe > 0 ? (kMaxChunks * 32) / cpe : 1;
  int loaded = 0, avail = 0, copied = 0, published = 0;
  Watchdog dog;
  while ((load && loaded < W) || (publish && published < W)) {
    bool progress = false;
    if (load && loaded < W) {
      if (avail <= loaded) avail = ld_acquire_device(flag_in);
      int lim = ld_acquire_block(&cons[0]) + RING;
      lim = lim < avail ? lim : avail;
      lim = lim < W ? lim : W;
      int n = lim - loaded;
      n = n < per_round ? n : per_round;
      if (n > 0) {
        const int total = n * cpe;
        uint4 buf[kMaxChunks];
#pragma unroll
        for (int c = 0; c < kMaxChunks; ++c) {
          const int i = lane + 32 * c;
          if (i < total) {
            const int e = loaded + i / cpe, o = i % cpe;
            buf[c] = __ldcg(reinterpret_cast<const uint4*>(src + static_cast<std::size_t>(e) * E) + o);
          }
        }
#pragma unroll
        for (int c = 0; c < kMaxChunks; ++c) {
          const int i = lane + 32 * c;
          if (i < total) {
            const int e = loaded + i / cpe, o = i % cpe;
            reinterpret_cast<uint4*>(ring0 + static_cast<std::size_t>(e & (RING - 1)) * E)[o] = buf[c];
          }
        }
        loaded += n;
        st_release_block(&prod[0], loaded);
        progress = true;
      }
    }
    if (publish && published < W) {
      const int p = ld_acquire_block(&prod[R]);
      if (p > copied) {
        int n = p - copied;
        n = n < per_round ? n : per_round;
        const int total = n * cpe;
#pragma unroll
        for (int c = 0; c < kMaxChunks; ++c) {
          const int i = lane + 32 * c;
          if (i < total) {
            const int e = copied + i / cpe, o = i % cpe;
            const uint4 v = reinterpret_cast<const uint4*>(ring_last + static_cast<std::size_t>(e & (RING - 1)) * E)[o];
            __stcg(reinterpret_cast<uint4*>(dst + static_cast<std::size_t>(e) * E) + o, v);
          }
        }
        copied += n;
        st_release_block(&cons[R], copied);
        progress = true;
      }
      if (copied > published && (copied - published >= a.publish_every || copied == W)) {
        st_release_device(flag_out, copied);  // every lane: releases its own stores
        published = copied;
        progress = true;
      }
    }
    if (progress) {
      dog.start = 0;
    } else {
      dog.check();
      __nanosleep(32);
    }
  }
}

template <int DPL, bool EIGHT, bool FWD>
__global__ void __launch_bounds__(max_threads<DPL>()) sweep_kernel(SweepArgs a) {
  constexpr int NV = EIGHT ? 3 : 1;  // vectors handed down: V (, D1, D2)
  constexpr int DP = 32 * DPL;
  constexpr int VB = DP * 2;  // bytes of one vector
  constexpr int PF = prefetch_depth<DPL>();
  constexpr int NP = DPL / 2;
  extern __shared__ __align__(16) unsigned char smem[];
  const int R = a.rows_per_block, RING = a.ring, W = a.width, H = a.height, E = a.entry_bytes;
  const Layout lay = layout(FWD, DPL, R, RING, E, PF);
  unsigned char* rings = smem + lay.rings;
  int* prod = reinterpret_cast<int*>(smem + lay.prod);
  int* cons = reinterpret_cast<int*>(smem + lay.cons);
  std::uint16_t* p2tab = reinterpret_cast<std::uint16_t*>(smem + lay.p2tab);
  int* band_s = reinterpret_cast<int*>(smem + lay.band);

  const int warp = threadIdx.x >> 5, lane = threadIdx.x & 31;
  if (threadIdx.x == 0) *band_s = atomicAdd(&a.control[0], 1);
  for (int i = threadIdx.x; i < R + 1; i += blockDim.x) {
    prod[i] = 0;
    cons[i] = 0;
  }
  for (int i = threadIdx.x; i < 256; i += blockDim.x)
    p2tab[i] = static_cast<std::uint16_t>(a.adaptive ? sgm::adaptive_p2(a.p1, a.p2, a.adaptive_scale, i) : a.p2);
  std::uint32_t* rbuf = nullptr;
  unsigned char* pfbuf = nullptr;
  if (!FWD && warp < R) {
    pfbuf = smem + lay.pf + static_cast<std::size_t>(lay.pf_stride) * warp;
    rbuf = reinterpret_cast<std::uint32_t*>(pfbuf + PF * VB);
    for (int i = lane; i < DP; i += 32) rbuf[i] = 0xFFFFFFFFu;
  }
  __syncthreads();
  const int band = *band_s;
  if (warp == R) {
    handoff_warp<DPL, EIGHT>(a, band, lane, rings, prod, cons);
    return;
  }

  // ---- one compute warp: row v -------------------------------------------------
  const int r = warp;
  const int v = band * R + r;
  if (v >= H) return;
  const bool has_pred = v > 0;
  const bool has_succ = r < R - 1 ? v + 1 < H : band < a.bands - 1;
  const int y = FWD ? v : H - 1 - v;
  const int step = FWD ? 1 : -1;  // image x and y of a path step: predecessor = p - step
  unsigned char* in_ring = rings + static_cast<std::size_t>(r) * RING * E;
  unsigned char* out_ring = rings + static_cast<std::size_t>(r + 1) * RING * E;
  int* in_prod = &prod[r];
  int* in_cons = &cons[r];
  int* out_prod = &prod[r + 1];
  int* out_cons = &cons[r + 1];

  const int D = a.ndisp, dmin = a.dmin;
  const int k0 = lane * DPL;
  Vec<DPL> mask;
#pragma unroll
  for (int i = 0; i < NP; ++i)
    mask.w[i] = (k0 + 2 * i >= D ? 0xFFFFu : 0u) | (k0 + 2 * i + 1 >= D ? 0xFFFF0000u : 0u);
  const std::uint32_t p1x2 = static_cast<std::uint32_t>(a.p1) * 0x10001u;
  const std::uint64_t* crow_l = a.census_left + static_cast<std::size_t>(y) * W;
  const std::uint64_t* crow_r = a.census_right + static_cast<std::size_t>(y) * W;
  const std::uint8_t* grey = a.grey;

  // Census of the next pixel, loaded one iteration ahead.
  std::uint64_t cl_next = 0, cr_next[DPL];
  auto fetch = [&](int u) {
    const int x = FWD ? u : W - 1 - u;
    cl_next = crow_l[x];
#pragma unroll
    for (int j = 0; j < DPL; ++j) {
      const int xr = x - dmin - (k0 + j);
      cr_next[j] = (k0 + j < D && xr >= 0 && xr < W) ? crow_r[xr] : 0ull;
    }
  };
  fetch(0);

  // Backward: S_f of the next PF pixels in flight (cp.async).
  auto issue_sf = [&](int u) {
    if (!FWD && u < W) {
      const int x = W - 1 - u;
      copy_async<DPL>(pfbuf + (u & (PF - 1)) * VB + k0 * 2, a.sum + (static_cast<std::size_t>(y) * W + x) * DP + k0);
    }
    __pipeline_commit();
  };
  if (!FWD) {
#pragma unroll
    for (int i = 0; i < PF - 1; ++i) issue_sf(i);
    // Right pixels that no left pixel can reach (xr + dmin >= W): no match.
    for (int xr = (W - dmin > 0 ? W - dmin : 0) + lane; xr < W; xr += 32)
      a.right_best[static_cast<std::size_t>(y) * W + xr] = -1;
  }

  Vec<DPL> Lh{};
  std::uint32_t mh = 0;
  for (int u = 0; u < W; ++u) {
    const int x = FWD ? u : W - 1 - u;
    // Costs.
    const std::uint64_t cl = cl_next;
    std::uint64_t cr[DPL];
#pragma unroll
    for (int j = 0; j < DPL; ++j) cr[j] = cr_next[j];
    if (u + 1 < W) fetch(u + 1);
    if (!FWD) issue_sf(u + PF - 1);
    Vec<DPL> C;
#pragma unroll
    for (int i = 0; i < NP; ++i) {
      std::uint32_t c2[2];
#pragma unroll
      for (int h = 0; h < 2; ++h) {
        const int j = 2 * i + h;
        const int xr = x - dmin - (k0 + j);
        const bool inside = xr >= 0 && xr < W;
        c2[h] = static_cast<std::uint32_t>(sgm::matching_cost(cl, cr[j], inside, a.max_cost));
      }
      C.w[i] = c2[0] | (c2[1] << 16);
    }
    // P2 of each path (adaptive: from the intensities of p and its predecessor).
    std::uint32_t p2h = a.p2, p2v = a.p2, p2d1 = a.p2, p2d2 = a.p2;
    if (a.adaptive) {
      const std::size_t row = static_cast<std::size_t>(y) * W;
      const int ip = grey[row + x];
      auto tab = [&](int q) { return static_cast<std::uint32_t>(p2tab[ip > q ? ip - q : q - ip]); };
      if (u > 0) p2h = tab(grey[row + static_cast<std::size_t>(x - step)]);
      if (has_pred) {
        const std::size_t prow = static_cast<std::size_t>(y - step) * W;
        p2v = tab(grey[prow + x]);
        if (u > 0) p2d1 = tab(grey[prow + static_cast<std::size_t>(x - step)]);
        if (u + 1 < W) p2d2 = tab(grey[prow + static_cast<std::size_t>(x + step)]);
      }
    }

    // H path (own row).
    Vec<DPL> Lh_new, sum;
    std::uint32_t mh_new;
    path_step<DPL>(Lh, mh, u > 0, C, p1x2, p2h, mask, lane, Lh_new, &mh_new);
    sum = Lh_new;

    // Paths from the row above.
    Vec<DPL> Pv{}, Pd1{}, Pd2{}, Lv, Ld1, Ld2;
    std::uint32_t pmv = 0, pmd1 = 0, pmd2 = 0, mv = 0, md1 = 0, md2 = 0;
    if (has_pred) {
      wait_at_least(in_prod, EIGHT ? (u + 2 < W ? u + 2 : W) : u + 1);
      const unsigned char* e = in_ring + static_cast<std::size_t>(u & (RING - 1)) * E;
      load_vec<DPL>(e + k0 * 2, Pv);
      pmv = reinterpret_cast<const std::uint32_t*>(e + NV * VB)[0];
      if constexpr (EIGHT) {
        if (u > 0) {
          const unsigned char* e1 = in_ring + static_cast<std::size_t>((u - 1) & (RING - 1)) * E;
          load_vec<DPL>(e1 + VB + k0 * 2, Pd1);
          pmd1 = reinterpret_cast<const std::uint32_t*>(e1 + NV * VB)[1];
        }
        if (u + 1 < W) {
          const unsigned char* e2 = in_ring + static_cast<std::size_t>((u + 1) & (RING - 1)) * E;
          load_vec<DPL>(e2 + 2 * VB + k0 * 2, Pd2);
          pmd2 = reinterpret_cast<const std::uint32_t*>(e2 + NV * VB)[2];
        }
      }
      // The entries below u are no longer needed (8 paths: u-1 was the last D1 use
      // of entry u-1; 4 paths: entry u was the only one used).
      st_release_block(in_cons, EIGHT ? u : u + 1);
    }
    path_step<DPL>(Pv, pmv, has_pred, C, p1x2, p2v, mask, lane, Lv, &mv);
#pragma unroll
    for (int i = 0; i < NP; ++i) sum.w[i] += Lv.w[i];
    if constexpr (EIGHT) {
      path_step<DPL>(Pd1, pmd1, has_pred && u > 0, C, p1x2, p2d1, mask, lane, Ld1, &md1);
      path_step<DPL>(Pd2, pmd2, has_pred && u + 1 < W, C, p1x2, p2d2, mask, lane, Ld2, &md2);
#pragma unroll
      for (int i = 0; i < NP; ++i) sum.w[i] += Ld1.w[i] + Ld2.w[i];
    }

    // Hand this pixel down to the next row.
    if (has_succ) {
      wait_at_least(out_cons, u - RING + 1);
      unsigned char* e = out_ring + static_cast<std::size_t>(u & (RING - 1)) * E;
      store_vec<DPL>(e + k0 * 2, Lv);
      if constexpr (EIGHT) {
        store_vec<DPL>(e + VB + k0 * 2, Ld1);
        store_vec<DPL>(e + 2 * VB + k0 * 2, Ld2);
      }
      if (lane == 0) {
        std::uint32_t* mins = reinterpret_cast<std::uint32_t*>(e + NV * VB);
        mins[0] = mv;
        if constexpr (EIGHT) {
          mins[1] = md1;
          mins[2] = md2;
        }
      }
      st_release_block(out_prod, u + 1);
    }
    Lh = Lh_new;
    mh = mh_new;

    const std::size_t pix = static_cast<std::size_t>(y) * W + x;
    if constexpr (FWD) {
      store_vec<DPL>(a.sum + pix * DP + k0, sum);
    } else {
      // S = S_f + this sweep's paths.
      __pipeline_wait_prior(PF - 1);
      Vec<DPL> T;
      load_vec<DPL>(pfbuf + (u & (PF - 1)) * VB + k0 * 2, T);
#pragma unroll
      for (int i = 0; i < NP; ++i) T.w[i] += sum.w[i];
      if (a.sum_dump) store_vec<DPL>(a.sum_dump + pix * DP + k0, T);
      // Winner-takes-all: (S << 16 | k) makes the argmin pick the smallest k on ties.
      std::uint32_t key = 0xFFFFFFFFu;
#pragma unroll
      for (int j = 0; j < DPL; ++j) {
        const std::uint32_t s = (j & 1) ? T.w[j / 2] >> 16 : T.w[j / 2] & 0xFFFFu;
        const std::uint32_t kv = (s << 16) | static_cast<std::uint32_t>(k0 + j);
        if (k0 + j < D && kv < key) key = kv;
      }
      key = __reduce_min_sync(kFull, key);
      const int kb = static_cast<int>(key & 0xFFFFu);
      const std::uint32_t s0 = key >> 16;
      std::uint32_t s2 = 0xFFFFFFFFu, nbr = 0;
#pragma unroll
      for (int j = 0; j < DPL; ++j) {
        const int k = k0 + j;
        const std::uint32_t s = (j & 1) ? T.w[j / 2] >> 16 : T.w[j / 2] & 0xFFFFu;
        if (k < D) {
          if ((k > kb ? k - kb : kb - k) > 1 && s < s2) s2 = s;
          if (k == kb - 1) nbr |= s << 16;
          if (k == kb + 1) nbr |= s;
        }
      }
      s2 = __reduce_min_sync(kFull, s2);
      nbr = __reduce_add_sync(kFull, nbr);
      if (lane == 0) {
        a.raw_conf[pix] = sgm::confidence(s0, s2);
        if (sgm::is_unique(s0, s2, a.uniqueness)) {
          const float off =
              (a.subpixel && kb > 0 && kb < D - 1) ? sgm::subpixel_offset(nbr >> 16, s0, nbr & 0xFFFFu) : 0.0f;
          a.best[pix] = static_cast<std::int16_t>(kb);
          a.raw_disp[pix] = sgm::disparity_value(dmin, kb, off);
        } else {
          a.best[pix] = -1;
          a.raw_disp[pix] = depthcue::px::kMissing;
        }
      }
      // Right view: left pixel x at index k is right pixel xr = x - dmin - k.
#pragma unroll
      for (int j = 0; j < DPL; ++j) {
        const int k = k0 + j;
        const int xr = x - dmin - k;
        if (k < D && xr >= 0 && xr < W) {
          const std::uint32_t s = (j & 1) ? T.w[j / 2] >> 16 : T.w[j / 2] & 0xFFFFu;
          const std::uint32_t kv = (s << 16) | static_cast<std::uint32_t>(k);
          std::uint32_t* slot = &rbuf[xr & (DP - 1)];
          if (kv < *slot) *slot = kv;
        }
      }
      __syncwarp();
      if (lane == 0) {
        const int xr = x - dmin;  // k = 0 was its last contribution
        if (xr >= 0 && xr < W) {
          std::uint32_t* slot = &rbuf[xr & (DP - 1)];
          a.right_best[static_cast<std::size_t>(y) * W + xr] =
              *slot == 0xFFFFFFFFu ? std::int16_t{-1} : static_cast<std::int16_t>(*slot & 0xFFFFu);
          *slot = 0xFFFFFFFFu;
        }
      }
      __syncwarp();
    }
  }
  if constexpr (!FWD) {
    __pipeline_wait_prior(0);
    // Right pixels whose k = 0 partner lies left of the image (min_disparity < 0).
    const int end = -dmin < W ? -dmin : W;
    for (int xr = lane; xr < end; xr += 32) {
      std::int16_t kb = -1;
      if (xr >= -dmin - D + 1) {
        const std::uint32_t s = rbuf[xr & (DP - 1)];
        if (s != 0xFFFFFFFFu) kb = static_cast<std::int16_t>(s & 0xFFFFu);
      }
      a.right_best[static_cast<std::size_t>(y) * W + xr] = kb;
    }
  }
}

template <int DPL, bool EIGHT, bool FWD>
cudaError_t launch_one(const SweepArgs& a, std::size_t smem, cudaStream_t stream) {
  const dim3 block((a.rows_per_block + 1) * 32);
  sweep_kernel<DPL, EIGHT, FWD><<<a.bands, block, smem, stream>>>(a);
  return cudaGetLastError();
}
template <int DPL, bool EIGHT, bool FWD>
cudaError_t set_limit(std::size_t smem) {
  return cudaFuncSetAttribute(sweep_kernel<DPL, EIGHT, FWD>, cudaFuncAttributeMaxDynamicSharedMemorySize,
                              static_cast<int>(smem));
}

}  // namespace

int sweep_entry_bytes(int dpl, bool eight) { return (eight ? 3 : 1) * 32 * dpl * 2 + 16; }

std::size_t sweep_smem_bytes(bool forward, int dpl, bool eight, int rows, int ring) {
  const int pf = dpl >= 16 ? 4 : 8;
  return layout(forward, dpl, rows, ring, sweep_entry_bytes(dpl, eight), pf).total;
}

int sweep_max_rows(int dpl) { return (dpl >= 16 ? 256 : 512) / 32 - 1; }

#define DC_SWEEP_CASES(CALL)                                         \
  switch (dpl) {                                                     \
    case 2: return eight ? (forward ? CALL(2, true, true) : CALL(2, true, false))     \
                         : (forward ? CALL(2, false, true) : CALL(2, false, false));  \
    case 4: return eight ? (forward ? CALL(4, true, true) : CALL(4, true, false))     \
                         : (forward ? CALL(4, false, true) : CALL(4, false, false));  \
    case 8: return eight ? (forward ? CALL(8, true, true) : CALL(8, true, false))     \
                         : (forward ? CALL(8, false, true) : CALL(8, false, false));  \
    case 16: return eight ? (forward ? CALL(16, true, true) : CALL(16, true, false))  \
                          : (forward ? CALL(16, false, true) : CALL(16, false, false)); \
    default: return cudaErrorInvalidValue;                           \
  }

cudaError_t sweep_set_smem_limit(bool forward, int dpl, bool eight, std::size_t bytes) {
#define DC_CALL(D, E, F) set_limit<D, E, F>(bytes)
  DC_SWEEP_CASES(DC_CALL)
#undef DC_CALL
}

cudaError_t launch_sweep(bool forward, int dpl, bool eight, const SweepArgs& a, std::size_t smem,
                         cudaStream_t stream) {
#define DC_CALL(D, E, F) launch_one<D, E, F>(a, smem, stream)
  DC_SWEEP_CASES(DC_CALL)
#undef DC_CALL
}

#undef DC_SWEEP_CASES

}  // namespace depthcue::cuda::stereo::detail
