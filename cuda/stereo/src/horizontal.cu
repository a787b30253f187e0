// The horizontal paths of our SGM's strip aggregation (strip_common.cuh): ->
// and <- of every row, one warp a row and direction, into the two H volumes
// (SweepArgs::hpath; 8 bits a value where P2 + the census length < 256, else 16).
#include "strip_common.cuh"

namespace depthcue::cuda::stereo::detail {
namespace {

// ---- 1. The horizontal paths ---------------------------------------------------
// One warp walks row y in direction FWD (-> or <-) and writes L of every pixel.
// The right view's census for the lane's DPL disparities slides by one disparity
// per pixel (a shuffle a step). What a step reads from global memory (the left
// census, the right census entering the window, the grey level for adaptive P2)
// comes in chunks of 32 pixels, one value per lane, loaded one chunk ahead and
// broadcast by shuffles, so no step waits for a load.
template <int DPL, bool FWD, bool H8>
__device__ __forceinline__ void horizontal_row(const SweepArgs& a, int y, int lane, const std::uint16_t* p2tab) {
  constexpr int DP = 32 * DPL, HB = H8 ? 1 : 2;
  const int W = a.width, D = a.ndisp, dmin = a.dmin, k0 = lane * DPL;
  const Vec<DPL> mask = pad_mask<DPL>(k0, D);
  const std::uint32_t p1x2 = static_cast<std::uint32_t>(a.p1) * 0x10001u;
  const std::uint64_t* crow_l = a.census_left + static_cast<std::size_t>(y) * W;
  const std::uint64_t* crow_r = a.census_right + static_cast<std::size_t>(y) * W;
  const std::uint8_t* grow = a.grey + static_cast<std::size_t>(y) * W;
  const bool adaptive = a.adaptive != 0;
  auto right_census = [&](int xr) -> std::uint64_t { return xr >= 0 && xr < W ? crow_r[xr] : 0ull; };
  auto x_of = [&](int u) { return FWD ? u : W - 1 - u; };
  // The entering right census of pixel u: forward lane 0's k = 0, backward lane 31's k = DP - 1.
  const int enter = FWD ? -dmin : -dmin - (DP - 1);
  std::uint64_t cr[DPL];
#pragma unroll
  for (int j = 0; j < DPL; ++j) cr[j] = right_census(x_of(0) - dmin - (k0 + j));
  unsigned char* out = a.hpath[FWD ? 0 : 1] + static_cast<std::size_t>(y) * W * DP * HB;

  struct Chunk {
    std::uint64_t cl, cr;
    int g;
  };
  auto load_chunk = [&](int u0) {
    Chunk c{0ull, 0ull, 0};
    const int u = u0 + lane;
    if (u < W) {
      const int x = x_of(u);
      c.cl = crow_l[x];
      c.cr = right_census(x + enter);
      if (adaptive) c.g = grow[x];
    }
    return c;
  };
  Chunk cur = load_chunk(0), next{};
  Vec<DPL> Lh{};
  std::uint32_t mh = 0;
  int g_last = 0;
  for (int u0 = 0; u0 < W; u0 += 32) {
    if (u0 + 32 < W) next = load_chunk(u0 + 32);
    const int n = W - u0 < 32 ? W - u0 : 32;
    for (int i = 0; i < n; ++i) {
      const int u = u0 + i, x = x_of(u);
      const std::uint64_t cl = __shfl_sync(kFull, cur.cl, i);
      const std::uint64_t ce = __shfl_sync(kFull, cur.cr, i);
      if (u > 0) {  // slide the right census window to pixel u
        if constexpr (FWD) {
          const std::uint64_t in = __shfl_up_sync(kFull, cr[DPL - 1], 1);
#pragma unroll
          for (int j = DPL - 1; j > 0; --j) cr[j] = cr[j - 1];
          cr[0] = lane == 0 ? ce : in;
        } else {
          const std::uint64_t in = __shfl_down_sync(kFull, cr[0], 1);
#pragma unroll
          for (int j = 0; j < DPL - 1; ++j) cr[j] = cr[j + 1];
          cr[DPL - 1] = lane == 31 ? ce : in;
        }
      }
      Vec<DPL> C;
#pragma unroll
      for (int h = 0; h < DPL / 2; ++h) {
        std::uint32_t c2[2];
#pragma unroll
        for (int e = 0; e < 2; ++e) {
          const int j = 2 * h + e;
          const int xr = x - dmin - (k0 + j);
          const bool inside = static_cast<unsigned>(xr) < static_cast<unsigned>(W);
          c2[e] = static_cast<std::uint32_t>(sgm::matching_cost(cl, cr[j], inside, a.max_cost));
        }
        C.w[h] = c2[0] | (c2[1] << 16);
      }
      std::uint32_t p2h = a.p2;
      if (adaptive) {
        const int g = __shfl_sync(kFull, cur.g, i);
        if (u > 0) p2h = p2tab[g > g_last ? g - g_last : g_last - g];
        g_last = g;
      }
      Vec<DPL> Ln;
      std::uint32_t mn;
      path_step<DPL>(Lh, mh, u > 0, C, p1x2, p2h, mask, lane, Ln, &mn);
      store_h<DPL, H8>(out + (static_cast<std::size_t>(x) * DP + k0) * HB, Ln);
      Lh = Ln;
      mh = mn;
    }
    cur = next;
  }
}


template <int DPL, bool H8>
__global__ void __launch_bounds__(kHorizontalWarps * 32) horizontal_kernel(SweepArgs a) {
  __shared__ std::uint16_t p2tab[256];
  fill_p2_table(a, p2tab);
  __syncthreads();
  const int y = blockIdx.x * kHorizontalWarps + (threadIdx.x >> 5);
  if (y >= a.height) return;
  if (blockIdx.y == 0) {
    horizontal_row<DPL, true, H8>(a, y, threadIdx.x & 31, p2tab);
  } else {
    horizontal_row<DPL, false, H8>(a, y, threadIdx.x & 31, p2tab);
  }
}


template <int DPL, bool H8>
cudaError_t launch_h(const SweepArgs& a, cudaStream_t stream) {
  const dim3 grid((a.height + kHorizontalWarps - 1) / kHorizontalWarps, 2);
  horizontal_kernel<DPL, H8><<<grid, kHorizontalWarps * 32, 0, stream>>>(a);
  return cudaGetLastError();
}

}  // namespace

cudaError_t launch_horizontal(int dpl, bool h8, const SweepArgs& a, cudaStream_t stream) {
#define DC_CALL(D) (h8 ? launch_h<D, true>(a, stream) : launch_h<D, false>(a, stream))
  DC_DPL_CASES(DC_CALL)
#undef DC_CALL
}

}  // namespace depthcue::cuda::stereo::detail

#undef DC_STRIP
#undef DC_DPL_CASES
