// Private: what the strip aggregation's kernels share (horizontal.cu,
// strip_line_groups.cu; docs/STEREO.md, "Our SGM on the GPU"):
// the H volumes' loads, the tagged hand-over words between strips, the matching
// costs of a pixel, the backward pass's winner-takes-all and right-view keys, and
// the launchers' dispatch macros. Every path is combined into 16-bit sums as it is
// aggregated, three kernels a frame:
//
// Sweep coordinates (u, v): forward u = x, v = y; backward u = W-1-x, v = H-1-y.
// In them each direction has the same four paths: H from (u-1, v), V from (u, v-1)
// and, for 8 paths, D1 from (u-1, v-1) and D2 from (u+1, v-1). Forward these are
// ->, down, down-right, down-left; backward <-, up, up-left, up-right.
//
// 1. horizontal.cu: the two H paths (-> and <-), one warp per row and direction,
//    every row independent (a chain of W path steps), each into a volume of its own.
// 2. the forward strip pass: V, D1, D2 top to bottom, S_f = -> + V + D1 + D2.
// 3. the backward strip pass: the mirror image, adds <- and S_f and runs
//    winner-takes-all (or, with SweepArgs::total set, stores S for wta.cu).
// Both strip passes are strip_line_groups.cu's kernel: each warp owns G
// consecutive lines of its strip. (A kernel with one warp per pixel of a strip row
// was slower in every row measured, at 132 and at 16 SMs, and was removed;
// docs/BENCHMARKS.md.)
//
// Hand-over without fences ("tagged words", like NCCL's LL protocol): every
// transferred 32-bit word carries two 12-bit values (path costs and minima are
// <= 62 + 4000 < 4096) and, in the top nibble of each half, an 8-bit tag naming
// the sweep (its epoch). A buffer entry (strip boundary, row) is written once per
// sweep, so the tag need not name anything else. A consumer polls its words with
// volatile loads until every word carries the expected tag; 32-bit stores are
// single-copy atomic, so a word with the right tag holds the right value whatever
// order the other words become visible in. The buffer is zeroed at allocation
// and tag 0 is never used; consecutive sweeps use different epochs.
//
// Strips take their number from an atomic ticket, so a strip only ever waits for
// one that started earlier: no deadlock whatever the scheduling order.
#pragma once

#include <cuda_pipeline.h>

#include <mutex>

#include "depthcue/stereo/sgm_formulas.h"
#include "path_step.cuh"
#include "stereo_kernels.h"

namespace depthcue::cuda::stereo::detail {
namespace {

namespace sgm = depthcue::stereo::sgm;

constexpr std::uint32_t kTagMask = 0xF000F000u;  // the tag bits of a transferred word
constexpr int kGroupThreads = 256;                // at most 8 warps a line-group block (255 registers a thread)
constexpr int kHorizontalWarps = 4;               // rows a horizontal block

// A hand-over entry (and a strip row slot): three path vectors of 32 * dpl 16-bit
// values, then their minima in 16 bytes.
__host__ __device__ constexpr int entry_bytes(int dpl) { return 3 * 32 * dpl * 2 + 16; }

// The raw words of a lane's part of an H volume entry (loaded without being
// unpacked, so that a prefetch does not wait for its load) and their unpacking.
template <int DPL, bool H8>
struct HRaw {
  static constexpr int kWords = H8 ? (DPL >= 4 ? DPL / 4 : 1) : DPL / 2;
  std::uint32_t w[kWords];
};
template <int DPL, bool H8>
__device__ __forceinline__ void load_h_raw(const void* p, HRaw<DPL, H8>& r) {
  if constexpr (!H8) {
    Vec<DPL> v;
    load_vec<DPL>(p, v);
#pragma unroll
    for (int i = 0; i < DPL / 2; ++i) r.w[i] = v.w[i];
  } else if constexpr (DPL == 2) {
    r.w[0] = static_cast<std::uint32_t>(*static_cast<const std::uint16_t*>(p));
  } else if constexpr (DPL == 4) {
    r.w[0] = *static_cast<const std::uint32_t*>(p);
  } else if constexpr (DPL == 8) {
    const uint2 t = *static_cast<const uint2*>(p);
    r.w[0] = t.x;
    r.w[1] = t.y;
  } else {
    const uint4 t = *static_cast<const uint4*>(p);
    r.w[0] = t.x;
    r.w[1] = t.y;
    r.w[2] = t.z;
    r.w[3] = t.w;
  }
}
template <int DPL, bool H8>
__device__ __forceinline__ void unpack_h(const HRaw<DPL, H8>& r, Vec<DPL>& v) {
  if constexpr (!H8) {
#pragma unroll
    for (int i = 0; i < DPL / 2; ++i) v.w[i] = r.w[i];
  } else if constexpr (DPL == 2) {
    v.w[0] = __byte_perm(r.w[0], 0u, 0x4140);
  } else {
#pragma unroll
    for (int i = 0; i < DPL / 4; ++i) {
      v.w[2 * i] = __byte_perm(r.w[i], 0u, 0x4140);
      v.w[2 * i + 1] = __byte_perm(r.w[i], 0u, 0x4342);
    }
  }
}
template <int DPL, bool H8>
__device__ __forceinline__ void load_h(const void* p, Vec<DPL>& v) {
  HRaw<DPL, H8> r;
  load_h_raw<DPL, H8>(p, r);
  unpack_h<DPL, H8>(r, v);
}

// ---- Volatile (relaxed, strong) global accesses for the tagged transfers -----
__device__ __forceinline__ std::uint32_t ld_vol_g32(const void* p) {
  std::uint32_t v;
  asm volatile("ld.volatile.global.u32 %0, [%1];" : "=r"(v) : "l"(p));
  return v;
}
__device__ __forceinline__ void st_vol_g32(void* p, std::uint32_t v) {
  asm volatile("st.volatile.global.u32 [%0], %1;" ::"l"(p), "r"(v));
}

// The tag of a sweep: bit 7 set (so never 0, the zeroed state), bits 0..6 the
// sweep's epoch. Placed in bits 12..15 (low nibble) and 28..31 (high nibble) of
// every transferred word.
__device__ __forceinline__ std::uint32_t tag_pattern(int epoch) {
  const std::uint32_t t = 0x80u | (static_cast<std::uint32_t>(epoch) & 0x7Fu);
  return ((t & 0xFu) << 12) | ((t >> 4) << 28);
}

template <int DPL>
__device__ __forceinline__ void st_vol_vec_global(void* p, const Vec<DPL>& v, std::uint32_t pat) {
  if constexpr (DPL == 2) {
    asm volatile("st.volatile.global.u32 [%0], %1;" ::"l"(p), "r"(v.w[0] | pat));
  } else if constexpr (DPL == 4) {
    asm volatile("st.volatile.global.v2.u32 [%0], {%1, %2};" ::"l"(p), "r"(v.w[0] | pat), "r"(v.w[1] | pat));
  } else {
#pragma unroll
    for (int c = 0; c < DPL / 8; ++c)
      asm volatile("st.volatile.global.v4.u32 [%0], {%1, %2, %3, %4};" ::"l"(static_cast<uint4*>(p) + c),
                   "r"(v.w[4 * c] | pat), "r"(v.w[4 * c + 1] | pat), "r"(v.w[4 * c + 2] | pat),
                   "r"(v.w[4 * c + 3] | pat));
  }
}
// Loads a lane's words, removes the tag and collects in *bad the tag bits that
// differ from `pat`.
template <int DPL>
__device__ __forceinline__ void ld_vol_vec_global(const void* p, Vec<DPL>& v, std::uint32_t pat, std::uint32_t* bad) {
  if constexpr (DPL == 2) {
    asm volatile("ld.volatile.global.u32 %0, [%1];" : "=r"(v.w[0]) : "l"(p));
  } else if constexpr (DPL == 4) {
    asm volatile("ld.volatile.global.v2.u32 {%0, %1}, [%2];" : "=r"(v.w[0]), "=r"(v.w[1]) : "l"(p));
  } else {
#pragma unroll
    for (int c = 0; c < DPL / 8; ++c)
      asm volatile("ld.volatile.global.v4.u32 {%0, %1, %2, %3}, [%4];"
                   : "=r"(v.w[4 * c]), "=r"(v.w[4 * c + 1]), "=r"(v.w[4 * c + 2]), "=r"(v.w[4 * c + 3])
                   : "l"(static_cast<const uint4*>(p) + c));
  }
#pragma unroll
  for (int i = 0; i < DPL / 2; ++i) {
    v.w[i] ^= pat;
    *bad |= v.w[i];
  }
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

// Polls one handed-over vector and its minimum word until all carry the tag.
template <int DPL>
__device__ __forceinline__ void poll_vec(const unsigned char* vec, const unsigned char* min_word, int k0,
                                         std::uint32_t pat, Vec<DPL>& v, std::uint32_t* m) {
  Watchdog dog;
  for (;;) {
    std::uint32_t bad = 0;
    ld_vol_vec_global<DPL>(vec + k0 * 2, v, pat, &bad);
    *m = ld_vol_g32(min_word) ^ pat;
    bad |= *m;
    if (__all_sync(kFull, (bad & kTagMask) == 0u)) return;
    dog.check();
  }
}

// The raw (tagged) words of a lane's part of a handed-over vector.
template <int DPL>
__device__ __forceinline__ void ld_vol_raw(const void* p, Vec<DPL>& v) {
  std::uint32_t unused = 0;
  ld_vol_vec_global<DPL>(p, v, 0u, &unused);
}
// An early-loaded vector: true (and the untagged values) if every word of the
// warp carried the tag, else false (the caller polls).
template <int DPL>
__device__ __forceinline__ bool take_early(const Vec<DPL>& raw, std::uint32_t raw_min, std::uint32_t pat, Vec<DPL>& v,
                                           std::uint32_t* m) {
  std::uint32_t bad = 0;
#pragma unroll
  for (int i = 0; i < DPL / 2; ++i) {
    v.w[i] = raw.w[i] ^ pat;
    bad |= v.w[i];
  }
  *m = raw_min ^ pat;
  bad |= *m;
  return __all_sync(kFull, (bad & kTagMask) == 0u);
}

// The costs of left pixel (x, y) for the lane's DPL disparity indices.
template <int DPL>
__device__ __forceinline__ Vec<DPL> pixel_costs(const SweepArgs& a, int x, int y, int k0) {
  const int W = a.width;
  const std::uint64_t cl = a.census_left[static_cast<std::size_t>(y) * W + x];
  const std::uint64_t* crow_r = a.census_right + static_cast<std::size_t>(y) * W;
  Vec<DPL> C;
#pragma unroll
  for (int i = 0; i < DPL / 2; ++i) {
    std::uint32_t c2[2];
#pragma unroll
    for (int h = 0; h < 2; ++h) {
      const int xr = x - a.dmin - (k0 + 2 * i + h);
      const bool inside = static_cast<unsigned>(xr) < static_cast<unsigned>(W);
      c2[h] = static_cast<std::uint32_t>(sgm::matching_cost(cl, inside ? crow_r[xr] : 0ull, inside, a.max_cost));
    }
    C.w[i] = c2[0] | (c2[1] << 16);
  }
  return C;
}


__device__ __forceinline__ void fill_p2_table(const SweepArgs& a, std::uint16_t* p2tab) {
  for (int i = threadIdx.x; i < 256; i += blockDim.x)
    p2tab[i] = static_cast<std::uint16_t>(a.adaptive ? sgm::adaptive_p2(a.p1, a.p2, a.adaptive_scale, i) : a.p2);
}

// Backward, the pixel's total T: winner-takes-all (the smallest k on ties), the
// uniqueness test, the parabola and the confidence; every lane gets the results.
struct Wta {
  std::int16_t best;
  float disp, conf;
};
template <int DPL>
__device__ __forceinline__ Wta wta_of(const SweepArgs& a, const Vec<DPL>& T, int k0) {
  const int D = a.ndisp;
  // (S << 16 | k): the argmin picks the smallest k on ties.
  std::uint32_t key = 0xFFFFFFFFu;
#pragma unroll
  for (int jj = 0; jj < DPL; ++jj) {
    const std::uint32_t sv = (jj & 1) ? T.w[jj / 2] >> 16 : T.w[jj / 2] & 0xFFFFu;
    const std::uint32_t kv = (sv << 16) | static_cast<std::uint32_t>(k0 + jj);
    if (k0 + jj < D && kv < key) key = kv;
  }
  key = __reduce_min_sync(kFull, key);
  const int kb = static_cast<int>(key & 0xFFFFu);
  const std::uint32_t sb0 = key >> 16;
  std::uint32_t s2 = 0xFFFFFFFFu, nbr = 0;
#pragma unroll
  for (int jj = 0; jj < DPL; ++jj) {
    const int k = k0 + jj;
    const std::uint32_t sv = (jj & 1) ? T.w[jj / 2] >> 16 : T.w[jj / 2] & 0xFFFFu;
    if (k < D) {
      if ((k > kb ? k - kb : kb - k) > 1 && sv < s2) s2 = sv;
      if (k == kb - 1) nbr |= sv << 16;
      if (k == kb + 1) nbr |= sv;
    }
  }
  s2 = __reduce_min_sync(kFull, s2);
  nbr = __reduce_add_sync(kFull, nbr);
  Wta r;
  r.conf = sgm::confidence(sb0, s2);
  if (sgm::is_unique(sb0, s2, a.uniqueness)) {
    const float off =
        (a.subpixel && kb > 0 && kb < D - 1) ? sgm::subpixel_offset(nbr >> 16, sb0, nbr & 0xFFFFu) : 0.0f;
    r.best = static_cast<std::int16_t>(kb);
    r.disp = sgm::disparity_value(a.dmin, kb, off);
  } else {
    r.best = -1;
    r.disp = depthcue::px::kMissing;
  }
  return r;
}

// The right view's keys of the pixel's total T into the row's window
// (wrow[wbase - k] for disparity index k, wbase = x - x_lo + DP - 1): left pixel x
// at index k is right pixel xr = x - dmin - k.
template <int DPL>
__device__ __forceinline__ void right_keys(const SweepArgs& a, const Vec<DPL>& T, int k0, int x, bool valid,
                                           std::uint32_t* wrow, int wbase) {
#pragma unroll
  for (int jj = 0; jj < DPL; ++jj) {
    const int k = k0 + jj;
    const int xr = x - a.dmin - k;
    if (valid && k < a.ndisp && xr >= 0 && xr < a.width) {
      const std::uint32_t sv = (jj & 1) ? T.w[jj / 2] >> 16 : T.w[jj / 2] & 0xFFFFu;
      atomicMin(&wrow[wbase - k], (sv << 16) | static_cast<std::uint32_t>(k));
    }
  }
}

// Backward, all of a pixel's outputs: the raw maps (lane 0) and the right keys.
template <int DPL>
__device__ __forceinline__ void finish_pixel(const SweepArgs& a, const Vec<DPL>& T, int k0, int lane,
                                             std::size_t pix, int x, std::uint32_t* wrow, int wbase) {
  const Wta r = wta_of<DPL>(a, T, k0);
  if (lane == 0) {
    a.raw_conf[pix] = r.conf;
    a.best[pix] = r.best;
    a.raw_disp[pix] = r.disp;
  }
  right_keys<DPL>(a, T, k0, x, true, wrow, wbase);
}

// Backward: the right-view window of strip row vr (lines s0 .. s0 + X - 1) to the
// global keys, and reset it for the row after next.
template <bool EIGHT>
__device__ __forceinline__ void flush_window(const SweepArgs& a, std::uint32_t* w, int vr, int s0, int X, int DP) {
  const int W = a.width, H = a.height;
  const int y = H - 1 - vr;
  const int x_lo = W - s0 - X + (EIGHT ? vr : 0);
  for (int i = threadIdx.x; i < X + DP - 1; i += blockDim.x) {
    const std::uint32_t key = w[i];
    if (key != 0xFFFFFFFFu) {
      const int xr = x_lo + i - (DP - 1) - a.dmin;
      atomicMin(&a.right_key[static_cast<std::size_t>(y) * W + xr], key);
      w[i] = 0xFFFFFFFFu;
    }
  }
}

// A strip block's start: its strip number from the ticket (strips start in ticket
// order, so a strip only ever waits for an earlier one), the P2 table, backward the
// right-view windows reset.
template <bool FWD>
__device__ __forceinline__ int begin_strip(const SweepArgs& a, int* ticket, std::uint16_t* p2tab, std::uint32_t* win,
                                           int win_words) {
  if (threadIdx.x == 0) *ticket = atomicAdd(&a.control[0], 1);
  fill_p2_table(a, p2tab);
  if constexpr (!FWD) {
    for (int i = threadIdx.x; i < win_words; i += blockDim.x) win[i] = 0xFFFFFFFFu;
  }
  __syncthreads();
  return *ticket;
}
// The rows a strip of lines [s0, s0 + X) has pixels in.
template <bool EIGHT>
__device__ __forceinline__ void strip_rows(int s0, int X, int W, int H, int* v0, int* v1) {
  *v0 = EIGHT ? max(0, s0 - W + 1) : 0;
  *v1 = EIGHT ? min(H - 1, s0 + X - 1) : H - 1;
}


// A kernel's dynamic shared memory limit is an attribute of the kernel, shared by
// every GpuSgm of the process: only ever raised (under a lock), so that a smaller
// instance's initialize() cannot lower it under a larger one's.
std::mutex g_limit_mutex;
template <typename Kernel>
cudaError_t raise_limit(Kernel kernel, std::size_t smem) {
  std::lock_guard<std::mutex> lock(g_limit_mutex);
  cudaFuncAttributes fa{};
  cudaError_t e = cudaFuncGetAttributes(&fa, kernel);
  if (e != cudaSuccess || static_cast<std::size_t>(fa.maxDynamicSharedSizeBytes) >= smem) return e;
  return cudaFuncSetAttribute(kernel, cudaFuncAttributeMaxDynamicSharedMemorySize, static_cast<int>(smem));
}

}  // namespace
}  // namespace depthcue::cuda::stereo::detail

// The launchers' dispatch over the kernels' template parameters (each .cu
// #undefs them at its end).
#define DC_DPL_CASES(CALL)             \
  switch (dpl) {                       \
    case 2: return CALL(2);            \
    case 4: return CALL(4);            \
    case 8: return CALL(8);            \
    case 16: return CALL(16);          \
    default: return cudaErrorInvalidValue; \
  }
#define DC_STRIP(D, FN, ...)                                                                          \
  (eight ? (forward ? (h8 ? FN<D, true, true, true>(__VA_ARGS__) : FN<D, true, true, false>(__VA_ARGS__))      \
                    : (h8 ? FN<D, true, false, true>(__VA_ARGS__) : FN<D, true, false, false>(__VA_ARGS__)))   \
         : (forward ? (h8 ? FN<D, false, true, true>(__VA_ARGS__) : FN<D, false, true, false>(__VA_ARGS__))    \
                    : (h8 ? FN<D, false, false, true>(__VA_ARGS__) : FN<D, false, false, false>(__VA_ARGS__))))
