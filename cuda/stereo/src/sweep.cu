// The two wavefront sweeps of our SGM (docs/STEREO.md, "Our SGM on the GPU").
//
// Sweep coordinates (u, v): forward u = x, v = y; backward u = W-1-x, v = H-1-y.
// In them every sweep aggregates the same paths: H from (u-1, v), V from (u, v-1)
// and, for 8 paths, D1 from (u-1, v-1) and D2 from (u+1, v-1). Forward these are
// ->, down, down-right, down-left; backward <-, up, up-left, up-right.
//
// One warp per row v; lane l holds the disparity indices [l*DPL, (l+1)*DPL) as
// DPL/2 packed 16-bit pairs (padded to 32*DPL; indices >= num_disparities hold
// kPad). A block holds R consecutive rows and one hand-over warp. Row v hands its
// V/D1/D2 vectors and their minima, pixel by pixel, to row v+1 through a ring of
// RING entries in shared memory; row v+1 processes pixel u once row v has
// produced u+1 (8 paths) or u (4 paths), so rows run a couple of pixels apart,
// all at once. The last row of a block writes its entries to a global buffer,
// from which the next block's hand-over warp fills that block's first ring.
// Blocks take their band number from an atomic ticket, so a band only ever waits
// for one that started earlier: no deadlock whatever the scheduling order.
//
// Synchronisation without fences ("tagged words", like NCCL's LL protocol):
// every transferred 32-bit word carries two 12-bit values (path costs and minima
// are <= 62 + 4000 < 4096) and, in the top nibble of each half, an 8-bit tag that
// names the entry's generation (its ring lap and the sweep's epoch). A consumer
// polls its words with volatile loads until every word carries the expected tag;
// 32-bit stores are single-copy atomic, so a word with the right tag holds the
// right value whatever order the other words become visible in. Only the reverse
// direction uses a counter: the consumer's volatile store of how many entries it
// no longer needs, issued after the vote on the loaded words (so after the loads
// have returned: the PTX model alone does not order a relaxed load before a later
// relaxed store, so this relies on the store being issued after the loaded values
// were used), which the producer reads before it overwrites a slot. No
// acquire/release fences (a release orders every earlier memory operation of the
// warp, and the old hand-over warp's gpu-scope acquire invalidated the L1 at every
// poll; removing them gained 15 % in the forward sweep, docs/BENCHMARKS.md).
// Shared rings are zeroed at block start and the global buffer at allocation; tag
// 0 is never used.
//
// The right view's census for the lane's DPL disparities slides by one
// disparity per pixel: one shuffle and one load per step instead of DPL
// uncoalesced loads.
//
// The forward sweep writes S_f = sum of its paths (16 bits per pixel and padded
// disparity). The backward sweep adds its own paths to S_f (prefetched with
// cp.async) and does winner-takes-all (argmin, the uniqueness test, the parabola,
// the confidence) and the right view's argmin along the diagonal (a rolling
// per-row buffer in shared memory) on the spot, so S is read once and never
// written.
#include <cuda_pipeline.h>

#include "depthcue/stereo/sgm_formulas.h"
#include "stereo_kernels.h"

namespace depthcue::cuda::stereo::detail {
namespace {

namespace sgm = depthcue::stereo::sgm;

constexpr unsigned kFull = 0xFFFFFFFFu;
// Padded disparity lanes and the missing neighbours at the range's ends: larger
// than any path cost (<= 62 + 4000) and only 12 bits, so a transferred word keeps
// its tag bits free; four of them (S_f) plus four more (S) still fit 16 bits.
constexpr std::uint32_t kPad2 = 0x0FFF0FFFu;
constexpr std::uint32_t kTagMask = 0xF000F000u;  // the tag bits of a transferred word
constexpr int kMaxChunks = 8;                    // 16-byte chunks a lane of the hand-over warp moves per round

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

// ---- Volatile (relaxed, strong) accesses for the tagged transfers ------------
__device__ __forceinline__ unsigned smem_addr(const void* p) {
  return static_cast<unsigned>(__cvta_generic_to_shared(p));
}
__device__ __forceinline__ std::uint32_t ld_vol_s32(const void* p) {
  std::uint32_t v;
  asm volatile("ld.volatile.shared.u32 %0, [%1];" : "=r"(v) : "r"(smem_addr(p)));
  return v;
}
__device__ __forceinline__ void st_vol_s32(void* p, std::uint32_t v) {
  asm volatile("st.volatile.shared.u32 [%0], %1;" ::"r"(smem_addr(p)), "r"(v));
}
__device__ __forceinline__ void st_vol_s128(void* p, uint4 v) {
  asm volatile("st.volatile.shared.v4.u32 [%0], {%1, %2, %3, %4};" ::"r"(smem_addr(p)), "r"(v.x), "r"(v.y),
               "r"(v.z), "r"(v.w));
}
__device__ __forceinline__ uint4 ld_vol_g128(const void* p) {
  uint4 v;
  asm volatile("ld.volatile.global.v4.u32 {%0, %1, %2, %3}, [%4];"
               : "=r"(v.x), "=r"(v.y), "=r"(v.z), "=r"(v.w)
               : "l"(p));
  return v;
}
__device__ __forceinline__ void st_vol_g128(void* p, uint4 v) {
  asm volatile("st.volatile.global.v4.u32 [%0], {%1, %2, %3, %4};" ::"l"(p), "r"(v.x), "r"(v.y), "r"(v.z),
               "r"(v.w));
}

// The tag of entry e: bit 7 set (so never 0, the zeroed state), bits 0..6 the
// entry's ring lap plus the sweep's epoch base. Placed in bits 12..15 (low nibble)
// and 28..31 (high nibble) of every transferred word.
__device__ __forceinline__ std::uint32_t tag_pattern(int e, int ring_shift, int base) {
  const std::uint32_t t = 0x80u | ((static_cast<std::uint32_t>(e >> ring_shift) + static_cast<std::uint32_t>(base)) & 0x7Fu);
  return ((t & 0xFu) << 12) | ((t >> 4) << 28);
}

// A lane's DPL values of one vector, tagged (stores) or checked and untagged
// (loads: *bad collects the tag bits that differ from `pat`).
template <int DPL>
__device__ __forceinline__ void st_vol_vec_shared(void* p, const Vec<DPL>& v, std::uint32_t pat) {
  const unsigned a = smem_addr(p);
  if constexpr (DPL == 2) {
    asm volatile("st.volatile.shared.u32 [%0], %1;" ::"r"(a), "r"(v.w[0] | pat));
  } else if constexpr (DPL == 4) {
    asm volatile("st.volatile.shared.v2.u32 [%0], {%1, %2};" ::"r"(a), "r"(v.w[0] | pat), "r"(v.w[1] | pat));
  } else {
#pragma unroll
    for (int c = 0; c < DPL / 8; ++c)
      asm volatile("st.volatile.shared.v4.u32 [%0], {%1, %2, %3, %4};" ::"r"(a + 16 * c), "r"(v.w[4 * c] | pat),
                   "r"(v.w[4 * c + 1] | pat), "r"(v.w[4 * c + 2] | pat), "r"(v.w[4 * c + 3] | pat));
  }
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
      st_vol_g128(static_cast<uint4*>(p) + c,
                  make_uint4(v.w[4 * c] | pat, v.w[4 * c + 1] | pat, v.w[4 * c + 2] | pat, v.w[4 * c + 3] | pat));
  }
}
template <int DPL>
__device__ __forceinline__ void ld_vol_vec_shared(const void* p, Vec<DPL>& v, std::uint32_t pat, std::uint32_t* bad) {
  const unsigned a = smem_addr(p);
  if constexpr (DPL == 2) {
    asm volatile("ld.volatile.shared.u32 %0, [%1];" : "=r"(v.w[0]) : "r"(a));
  } else if constexpr (DPL == 4) {
    asm volatile("ld.volatile.shared.v2.u32 {%0, %1}, [%2];" : "=r"(v.w[0]), "=r"(v.w[1]) : "r"(a));
  } else {
#pragma unroll
    for (int c = 0; c < DPL / 8; ++c)
      asm volatile("ld.volatile.shared.v4.u32 {%0, %1, %2, %3}, [%4];"
                   : "=r"(v.w[4 * c]), "=r"(v.w[4 * c + 1]), "=r"(v.w[4 * c + 2]), "=r"(v.w[4 * c + 3])
                   : "r"(a + 16 * c));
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

// One path step for the lane's DPL disparities (docs/STEREO.md):
//   L(k) = C(k) + min(P(k), P(k-1) + P1, P(k+1) + P1, m + P2) - m
// where P is the predecessor's vector and m its minimum; with no predecessor
// (valid == false) P = 0 and m = 0, which gives L = C. Indices >= n are set to
// kPad. Returns the warp-wide minimum of the new vector in *out_min.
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
  if (lane == 0) left = kPad2;
  if (lane == 31) right = kPad2;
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
    L = (L & ~mask.w[i]) | (kPad2 & mask.w[i]);
    out.w[i] = L;
    mn = __vminu2(mn, L);
  }
  const std::uint32_t lo = mn & 0xFFFFu, hi = mn >> 16;
  *out_min = __reduce_min_sync(kFull, lo < hi ? lo : hi);
}

// Shared-memory layout of a block (host and device compute it alike): ring r
// (r < R) is row r's input; ring 0 is filled by the hand-over warp.
struct Layout {
  std::size_t rings, cons, p2tab, band, pf, total;
  int pf_stride;  // bytes per compute warp in the backward extras
};
__host__ __device__ inline Layout layout(bool forward, int dpl, int rows, int ring, int entry_bytes, int pf_depth) {
  Layout l{};
  const int dp = 32 * dpl;
  l.rings = 0;
  l.cons = static_cast<std::size_t>(rows) * ring * entry_bytes;
  l.p2tab = (l.cons + static_cast<std::size_t>(rows) * 4 + 15) / 16 * 16;
  l.band = l.p2tab + 256 * 2;
  l.pf = l.band + 16;
  l.pf_stride = forward ? 0 : pf_depth * dp * 2 + dp * 4;
  l.total = l.pf + static_cast<std::size_t>(l.pf_stride) * rows;
  return l;
}

// The hand-over warp of band b > 0: copies band b-1's last row, entry by entry as
// its words arrive with the right tag, from the global buffer into ring 0, never
// past the slots that row 0 has released.
__device__ __forceinline__ void handoff_warp(const SweepArgs& a, int band, int lane, unsigned char* ring0, int* cons0,
                                             int ring_shift) {
  if (band == 0) return;
  const int RING = a.ring, W = a.width, E = a.entry_bytes;
  const unsigned char* src = a.handoff + static_cast<std::size_t>(band - 1) * W * E;
  const int cpe = E / 16;  // chunks per entry
  const int per_round = (kMaxChunks * 32) / cpe > 0 ? (kMaxChunks * 32) / cpe : 1;
  int loaded = 0, free_to = 0;  // entries below free_to may be written into ring 0
  Watchdog dog;
  while (loaded < W) {
    if (free_to <= loaded) {
      free_to = static_cast<int>(ld_vol_s32(cons0)) + RING;  // entry e needs cons0 >= e - RING + 1
      if (free_to > W) free_to = W;
      if (free_to <= loaded) {
        dog.check();
        continue;
      }
    }
    int n = free_to - loaded;
    n = n < per_round ? n : per_round;
    const int total = n * cpe;
    uint4 buf[kMaxChunks];
    unsigned first_bad = static_cast<unsigned>(n);
#pragma unroll
    for (int c = 0; c < kMaxChunks; ++c) {
      const int i = lane + 32 * c;
      if (i < total) {
        const int e = loaded + i / cpe, o = i % cpe;
        buf[c] = ld_vol_g128(src + static_cast<std::size_t>(e) * E + 16 * o);
        const std::uint32_t pat = tag_pattern(e, ring_shift, a.tag_base);
        if ((((buf[c].x ^ pat) | (buf[c].y ^ pat) | (buf[c].z ^ pat) | (buf[c].w ^ pat)) & kTagMask) != 0u) {
          const unsigned rel = static_cast<unsigned>(i / cpe);
          first_bad = rel < first_bad ? rel : first_bad;
        }
      }
    }
    first_bad = __reduce_min_sync(kFull, first_bad);  // entries [loaded, loaded + first_bad) are complete
    const int ok = static_cast<int>(first_bad) * cpe;
#pragma unroll
    for (int c = 0; c < kMaxChunks; ++c) {
      const int i = lane + 32 * c;
      if (i < ok) {
        const int e = loaded + i / cpe, o = i % cpe;
        st_vol_s128(ring0 + static_cast<std::size_t>(e & (RING - 1)) * E + 16 * o, buf[c]);
      }
    }
    loaded += static_cast<int>(first_bad);
    if (first_bad > 0) {
      dog.start = 0;
    } else {
      dog.check();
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
  const int ring_shift = __ffs(RING) - 1;
  const Layout lay = layout(FWD, DPL, R, RING, E, PF);
  unsigned char* rings = smem + lay.rings;
  int* cons = reinterpret_cast<int*>(smem + lay.cons);
  std::uint16_t* p2tab = reinterpret_cast<std::uint16_t*>(smem + lay.p2tab);
  int* band_s = reinterpret_cast<int*>(smem + lay.band);

  const int warp = threadIdx.x >> 5, lane = threadIdx.x & 31;
  if (threadIdx.x == 0) *band_s = atomicAdd(&a.control[0], 1);
  // Zeroed rings: tag 0 never matches, so nothing a previous block left here does.
  for (std::size_t i = threadIdx.x; i < lay.cons / 16; i += blockDim.x)
    reinterpret_cast<uint4*>(rings)[i] = make_uint4(0u, 0u, 0u, 0u);
  for (int i = threadIdx.x; i < R; i += blockDim.x) cons[i] = 0;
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
    handoff_warp(a, band, lane, rings, &cons[0], ring_shift);
    return;
  }

  // ---- one compute warp: row v -------------------------------------------------
  const int r = warp;
  const int v = band * R + r;
  if (v >= H) return;
  const bool has_pred = v > 0;
  const bool has_succ = v + 1 < H;
  const bool succ_in_block = has_succ && r + 1 < R;  // else the next band reads the global buffer
  const int y = FWD ? v : H - 1 - v;
  const int step = FWD ? 1 : -1;  // image x and y of a path step: predecessor = p - step
  const unsigned char* in_ring = rings + static_cast<std::size_t>(r) * RING * E;
  unsigned char* out_ring = rings + static_cast<std::size_t>(r + 1) * RING * E;  // used when succ_in_block
  unsigned char* gout = a.handoff + static_cast<std::size_t>(band) * W * E;      // used when !succ_in_block
  int* in_cons = &cons[r];
  int* out_cons = &cons[r + 1 < R ? r + 1 : r];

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

  // Census: the left pixel's, and the right pixels xr = x - dmin - (k0 + j) of the
  // lane's disparities, which slide by one disparity per pixel (the lane at the
  // range's leading end loads the new one, one pixel ahead).
  auto right_census = [&](int xr) -> std::uint64_t { return xr >= 0 && xr < W ? crow_r[xr] : 0ull; };
  std::uint64_t cl = crow_l[FWD ? 0 : W - 1], cr[DPL];
#pragma unroll
  for (int j = 0; j < DPL; ++j) cr[j] = right_census((FWD ? 0 : W - 1) - dmin - (k0 + j));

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
  int out_free = 0;  // the successor's last seen release count (ring slots below it + RING are free)
  for (int u = 0; u < W; ++u) {
    const int x = FWD ? u : W - 1 - u;
    // The next pixel's census, in flight during this step.
    std::uint64_t cl_next = 0, edge_next = 0;
    if (u + 1 < W) {
      const int xn = x + step;
      cl_next = crow_l[xn];
      if (FWD && lane == 0) edge_next = right_census(xn - dmin);
      if (!FWD && lane == 31) edge_next = right_census(xn - dmin - (DP - 1));
    }
    if (!FWD) issue_sf(u + PF - 1);
    // Costs.
    Vec<DPL> C;
#pragma unroll
    for (int i = 0; i < NP; ++i) {
      std::uint32_t c2[2];
#pragma unroll
      for (int h = 0; h < 2; ++h) {
        const int j = 2 * i + h;
        const int xr = x - dmin - (k0 + j);
        const bool inside = static_cast<unsigned>(xr) < static_cast<unsigned>(W);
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

    // Paths from the row above: poll the entries until every word carries its tag.
    Vec<DPL> Pv{}, Pd1{}, Pd2{}, Lv, Ld1, Ld2;
    std::uint32_t pmv = 0, pmd1 = 0, pmd2 = 0, mv = 0, md1 = 0, md2 = 0;
    if (has_pred) {
      const bool d1 = EIGHT && u > 0, d2 = EIGHT && u + 1 < W;
      const unsigned char* e0 = in_ring + static_cast<std::size_t>(u & (RING - 1)) * E;
      const unsigned char* e1 = in_ring + static_cast<std::size_t>((u - 1) & (RING - 1)) * E;
      const unsigned char* e2 = in_ring + static_cast<std::size_t>((u + 1) & (RING - 1)) * E;
      const std::uint32_t t0 = tag_pattern(u, ring_shift, a.tag_base);
      const std::uint32_t t1 = tag_pattern(u - 1, ring_shift, a.tag_base);
      const std::uint32_t t2 = tag_pattern(u + 1, ring_shift, a.tag_base);
      Watchdog dog;
      for (;;) {
        std::uint32_t bad = 0;
        ld_vol_vec_shared<DPL>(e0 + k0 * 2, Pv, t0, &bad);
        pmv = ld_vol_s32(e0 + NV * VB) ^ t0;
        bad |= pmv;
        if constexpr (EIGHT) {
          if (d1) {
            ld_vol_vec_shared<DPL>(e1 + VB + k0 * 2, Pd1, t1, &bad);
            pmd1 = ld_vol_s32(e1 + NV * VB + 4) ^ t1;
            bad |= pmd1;
          }
          if (d2) {
            ld_vol_vec_shared<DPL>(e2 + 2 * VB + k0 * 2, Pd2, t2, &bad);
            pmd2 = ld_vol_s32(e2 + NV * VB + 8) ^ t2;
            bad |= pmd2;
          }
        }
        if (__all_sync(kFull, (bad & kTagMask) == 0u)) break;
        dog.check();
      }
      // The entries below u (8 paths: u-1 was the last D1 use of entry u-1; 4 paths:
      // entry u was the only one used) are no longer needed. Issued after the vote
      // on the loaded words, so after every lane's loads have returned.
      if (lane == 0) st_vol_s32(in_cons, static_cast<std::uint32_t>(EIGHT ? u : u + 1));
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

    // Hand this pixel down to the next row (tagged words, no fence).
    if (has_succ) {
      const std::uint32_t t = tag_pattern(u, ring_shift, a.tag_base);
      const uint4 mins = EIGHT ? make_uint4(mv | t, md1 | t, md2 | t, t) : make_uint4(mv | t, t, t, t);
      if (succ_in_block) {
        if (out_free < u - RING + 1) {
          Watchdog dog;
          for (;;) {
            out_free = static_cast<int>(ld_vol_s32(out_cons));
            if (out_free >= u - RING + 1) break;
            dog.check();
          }
        }
        unsigned char* e = out_ring + static_cast<std::size_t>(u & (RING - 1)) * E;
        st_vol_vec_shared<DPL>(e + k0 * 2, Lv, t);
        if constexpr (EIGHT) {
          st_vol_vec_shared<DPL>(e + VB + k0 * 2, Ld1, t);
          st_vol_vec_shared<DPL>(e + 2 * VB + k0 * 2, Ld2, t);
        }
        if (lane == 0) st_vol_s128(e + NV * VB, mins);
      } else {
        unsigned char* e = gout + static_cast<std::size_t>(u) * E;
        st_vol_vec_global<DPL>(e + k0 * 2, Lv, t);
        if constexpr (EIGHT) {
          st_vol_vec_global<DPL>(e + VB + k0 * 2, Ld1, t);
          st_vol_vec_global<DPL>(e + 2 * VB + k0 * 2, Ld2, t);
        }
        if (lane == 0) st_vol_g128(e + NV * VB, mins);
      }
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
    // Slide the census window to the next pixel.
    if (u + 1 < W) {
      cl = cl_next;
      if constexpr (FWD) {
        const std::uint64_t in = __shfl_up_sync(kFull, cr[DPL - 1], 1);
#pragma unroll
        for (int j = DPL - 1; j > 0; --j) cr[j] = cr[j - 1];
        cr[0] = lane == 0 ? edge_next : in;
      } else {
        const std::uint64_t in = __shfl_down_sync(kFull, cr[0], 1);
#pragma unroll
        for (int j = 0; j < DPL - 1; ++j) cr[j] = cr[j + 1];
        cr[DPL - 1] = lane == 31 ? edge_next : in;
      }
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
