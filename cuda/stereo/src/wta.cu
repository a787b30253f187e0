// Winner-takes-all as a stage of its own (docs/STEREO.md, "Our SGM on the GPU"):
// when the backward pass stores the total S instead of choosing on the spot
// (SweepArgs::total), this kernel reads S (with concurrent passes: S_f and S_b,
// and where the horizontal paths ran beside the strips their two volumes too,
// added as they are loaded; with the path lines every path's volume) and produces what the fused backward
// pass does: k* (winner-takes-all, the smallest k on ties), the uniqueness test,
// the parabola, the confidence, and the right view's keys min(S << 16 | k).
//
// One thread per pixel: a block takes kWtaThreads consecutive pixels of a row,
// copies their S (kWtaThreads x P 16-bit values) into shared memory with
// coalesced 16-byte loads, then every thread scans its own pixel's P values
// (rows padded by 16 bytes, so the 16-byte reads of eight threads hit distinct
// banks). The right view's keys go into a shared window of the row (one entry
// per right pixel the block's pixels reach), then to global memory with one
// atomicMin per entry.
#include "depthcue/stereo/sgm_formulas.h"
#include "stereo_kernels.h"

namespace depthcue::cuda::stereo::detail {
namespace {

namespace sgm = depthcue::stereo::sgm;

constexpr int kWtaThreads = 64;

template <int P>
struct WtaLayout {
  static constexpr int kRowHalves = P + 8;  // 16-bit values a tile row (16 bytes of padding)
  static constexpr int kWindow = kWtaThreads + P - 1;
  static constexpr std::size_t kTileBytes = static_cast<std::size_t>(kWtaThreads) * kRowHalves * 2;
  static constexpr std::size_t kBytes = kTileBytes + static_cast<std::size_t>(kWindow) * 4;
};

// Chunk i (8 values) of a path volume from value `first` on, as packed 16-bit
// pairs: 8 bytes unpacked (bytes = 1) or 16 bytes as they are (bytes = 2).
__device__ __forceinline__ uint4 load_chunk(const unsigned char* volume, int bytes, std::size_t first, int i) {
  if (bytes == 1) {
    const uint2 b = __ldg(reinterpret_cast<const uint2*>(volume + first) + i);
    return make_uint4(__byte_perm(b.x, 0u, 0x4140), __byte_perm(b.x, 0u, 0x4342), __byte_perm(b.y, 0u, 0x4140),
                      __byte_perm(b.y, 0u, 0x4342));
  }
  return __ldg(reinterpret_cast<const uint4*>(volume + first * 2) + i);
}

template <int P>
__global__ void __launch_bounds__(kWtaThreads) wta_kernel(WtaArgs a) {
  using L = WtaLayout<P>;
  extern __shared__ __align__(16) unsigned char smem[];
  std::uint16_t* tile = reinterpret_cast<std::uint16_t*>(smem);
  std::uint32_t* win = reinterpret_cast<std::uint32_t*>(smem + L::kTileBytes);
  const int W = a.width, D = a.ndisp, dmin = a.dmin;
  const int t = static_cast<int>(threadIdx.x);
  const int x0 = static_cast<int>(blockIdx.x) * kWtaThreads, y = static_cast<int>(blockIdx.y);
  const int n = min(kWtaThreads, W - x0);  // pixels of this block
  const std::size_t row = static_cast<std::size_t>(y) * W;

  constexpr int C = P / 8;  // 16-byte chunks a pixel
  if (a.npaths > 0) {
    // Path lines: S = the sum of the path volumes' values (each half <= 8 * 4095 <
    // 2^16, so the 32-bit adds never carry).
    const std::size_t first = (row + x0) * P;  // the block's first value
    uint4* dump = a.dump ? reinterpret_cast<uint4*>(a.dump + first) : nullptr;
    for (int i = t; i < n * C; i += kWtaThreads) {
      const int p = i / C, c = i % C;
      uint4 q = make_uint4(0u, 0u, 0u, 0u);
      for (int d = 0; d < a.npaths; ++d) {
        const uint4 v = load_chunk(a.paths[d], a.hbytes, first, i);
        q.x += v.x;
        q.y += v.y;
        q.z += v.z;
        q.w += v.w;
      }
      *reinterpret_cast<uint4*>(tile + p * L::kRowHalves + c * 8) = q;
      if (dump) dump[i] = q;
    }
  } else if (a.total2 == nullptr) {
    const uint4* src = reinterpret_cast<const uint4*>(a.total + (row + x0) * P);
    for (int i = t; i < n * C; i += kWtaThreads) {
      const int p = i / C, c = i % C;
      *reinterpret_cast<uint4*>(tile + p * L::kRowHalves + c * 8) = __ldg(src + i);
    }
  } else {
    // S = S_f + S_b (+ both H paths where they ran beside the strips): each half
    // <= 8 * 4095 < 2^16, so the 32-bit adds never carry.
    const uint4* src = reinterpret_cast<const uint4*>(a.total + (row + x0) * P);
    const uint4* src2 = reinterpret_cast<const uint4*>(a.total2 + (row + x0) * P);
    uint4* dump = a.dump ? reinterpret_cast<uint4*>(a.dump + (row + x0) * P) : nullptr;
    const std::size_t first = (row + x0) * P;  // the block's first value
    for (int i = t; i < n * C; i += kWtaThreads) {
      const int p = i / C, c = i % C;
      uint4 q = __ldg(src + i);
      const uint4 r = __ldg(src2 + i);
      q.x += r.x;
      q.y += r.y;
      q.z += r.z;
      q.w += r.w;
      if (a.hpath[0]) {
        // The two H paths' 8 values of this chunk: 8 bytes (unpacked to pairs) or 16.
#pragma unroll
        for (int d = 0; d < 2; ++d) {
          const uint4 hv = load_chunk(a.hpath[d], a.hbytes, first, i);
          q.x += hv.x;
          q.y += hv.y;
          q.z += hv.z;
          q.w += hv.w;
        }
      }
      *reinterpret_cast<uint4*>(tile + p * L::kRowHalves + c * 8) = q;
      if (dump) dump[i] = q;
    }
  }
  for (int i = t; i < L::kWindow; i += kWtaThreads) win[i] = 0xFFFFFFFFu;
  __syncthreads();

  if (t < n) {
    const int x = x0 + t;
    const std::uint16_t* s = tile + t * L::kRowHalves;
    // f(k, w) for every pair word w of the pixel (disparities k and k + 1).
    auto each_pair = [&](auto&& f) {
#pragma unroll 4
      for (int c = 0; c < C; ++c) {
        const uint4 q = *reinterpret_cast<const uint4*>(s + c * 8);
        const std::uint32_t w[4] = {q.x, q.y, q.z, q.w};
#pragma unroll
        for (int j = 0; j < 4; ++j) f(c * 8 + 2 * j, w[j]);
      }
    };
    // (S << 16 | k): the argmin picks the smallest k on ties.
    std::uint32_t key = 0xFFFFFFFFu;
    each_pair([&](int k, std::uint32_t w) {
      if (k < D) key = min(key, __byte_perm(static_cast<std::uint32_t>(k), w, 0x5410));
      if (k + 1 < D) key = min(key, __byte_perm(static_cast<std::uint32_t>(k + 1), w, 0x7610));
    });
    const int kb = static_cast<int>(key & 0xFFFFu);
    const std::uint32_t sb0 = key >> 16;
    std::uint32_t s2 = 0xFFFFFFFFu;
    each_pair([&](int k, std::uint32_t w) {
      if (k < D && static_cast<unsigned>(k - kb + 1) > 2u) s2 = min(s2, w & 0xFFFFu);
      if (k + 1 < D && static_cast<unsigned>(k + 1 - kb + 1) > 2u) s2 = min(s2, w >> 16);
    });
    const std::size_t pix = row + x;
    a.raw_conf[pix] = sgm::confidence(sb0, s2);
    if (sgm::is_unique(sb0, s2, a.uniqueness)) {
      float off = 0.0f;
      if (a.subpixel && kb > 0 && kb < D - 1) off = sgm::subpixel_offset(s[kb - 1], sb0, s[kb + 1]);
      a.best[pix] = static_cast<std::int16_t>(kb);
      a.raw_disp[pix] = sgm::disparity_value(dmin, kb, off);
    } else {
      a.best[pix] = -1;
      a.raw_disp[pix] = depthcue::px::kMissing;
    }
    // Right view: left pixel x at index k is right pixel xr = x - dmin - k, window
    // entry xr - (x0 - dmin - (P - 1)) = t + P - 1 - k; valid for k in [klo, khi].
    // (An empty range, x - dmin < 0 or x - dmin - W + 1 > D - 1, matches no k.)
    const int khi = min(D - 1, x - dmin);
    int klo = max(0, x - dmin - W + 1);
    if (khi < klo) klo = 1 << 20;
    const unsigned span = khi >= klo ? static_cast<unsigned>(khi - klo) : 0u;
    std::uint32_t* wt = win + t + (P - 1);
    each_pair([&](int k, std::uint32_t w) {
      if (static_cast<unsigned>(k - klo) <= span) atomicMin(wt - k, __byte_perm(static_cast<std::uint32_t>(k), w, 0x5410));
      if (static_cast<unsigned>(k + 1 - klo) <= span)
        atomicMin(wt - (k + 1), __byte_perm(static_cast<std::uint32_t>(k + 1), w, 0x7610));
    });
  }
  __syncthreads();
  const int xr_lo = x0 - dmin - (P - 1);
  for (int i = t; i < L::kWindow; i += kWtaThreads) {
    const std::uint32_t k = win[i];
    if (k != 0xFFFFFFFFu) atomicMin(&a.right_key[row + (xr_lo + i)], k);
  }
}

// The right view's winner of every right pixel from the keys the winner-takes-all
// left (min of S << 16 | k), for the left-right check.
__global__ void __launch_bounds__(256) right_best_kernel(const std::uint32_t* key, std::int16_t* out, int n) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  const std::uint32_t k = key[i];
  out[i] = k == 0xFFFFFFFFu ? std::int16_t{-1} : static_cast<std::int16_t>(k & 0xFFFFu);
}

template <int P>
cudaError_t launch_p(const WtaArgs& a, cudaStream_t stream) {
  constexpr std::size_t smem = WtaLayout<P>::kBytes;
  if constexpr (smem > 48 * 1024) {
    // Once per process (the value never changes, so no instance can lower it).
    static const cudaError_t limit =
        cudaFuncSetAttribute(wta_kernel<P>, cudaFuncAttributeMaxDynamicSharedMemorySize, static_cast<int>(smem));
    if (limit != cudaSuccess) return limit;
  }
  const dim3 grid((a.width + kWtaThreads - 1) / kWtaThreads, a.height);
  wta_kernel<P><<<grid, kWtaThreads, smem, stream>>>(a);
  return cudaGetLastError();
}

}  // namespace

cudaError_t launch_wta(int padded, const WtaArgs& a, cudaStream_t stream) {
  switch (padded) {
    case 64: return launch_p<64>(a, stream);
    case 128: return launch_p<128>(a, stream);
    case 256: return launch_p<256>(a, stream);
    case 512: return launch_p<512>(a, stream);
    default: return cudaErrorInvalidValue;
  }
}

cudaError_t launch_right_best(const std::uint32_t* key, std::int16_t* out, int n, cudaStream_t stream) {
  right_best_kernel<<<(n + 255) / 256, 256, 0, stream>>>(key, out, n);
  return cudaGetLastError();
}

}  // namespace depthcue::cuda::stereo::detail
