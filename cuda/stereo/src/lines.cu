// The path-line aggregation of our SGM (docs/STEREO.md, "Our SGM on the GPU",
// Aggregation::kPathLines): every path on its own, one warp per path line, all
// directions in one launch, each path's costs L into a volume of its own (one
// byte per pixel and padded disparity where the census length + P2 < 256, else
// two); wta.cu adds the volumes and chooses.
//
// A path line is the chain of pixels one path visits in order: for -> and <- a
// row, for the vertical paths a column, for the diagonals an image diagonal
// starting on the first row or the first column the path enters from. Lines are
// independent of each other, so there are as many independent warps as lines
// (at 1920x1080 with 8 paths: 2 x 1080 + 2 x 1920 + 4 x 2999), against the strip
// passes' one warp per few image diagonals: the design trades bytes (the volumes
// are written once and read once, 2 bytes per path, pixel and disparity) for
// parallelism.
//
// A step of a line at pixel (x, y): the left census of (x, y) (one value for the
// warp) and the right census at x - dmin - k for the lane's DPL disparities k
// (DPL consecutive values, the warp's together coalesced), the grey levels for
// adaptive P2, then path_step() (path_step.cuh), or path_step_u8() on four bytes a
// word where every path cost fits a byte and a lane holds four disparities or
// more. Away from the row's ends every disparity's right pixel exists, and the
// step skips the per-disparity bounds. The next step's inputs are
// loaded before the current step is computed, so no step waits for its loads
// where the warp has another step to compute.
#include <type_traits>

#include "depthcue/stereo/sgm_formulas.h"
#include "path_step.cuh"
#include "stereo_kernels.h"

namespace depthcue::cuda::stereo::detail {
namespace {

namespace sgm = depthcue::stereo::sgm;

constexpr int kLineWarps = 4;  // lines a block

// The directions of travel r (the predecessor is p - r), in the reference's
// order (sgm_reference.h kPaths8 / kPaths4): path volume i holds direction i.
__constant__ int2 kDirs8[8] = {{1, 0}, {0, 1}, {1, 1}, {-1, 1}, {-1, 0}, {0, -1}, {-1, -1}, {1, -1}};
__constant__ int2 kDirs4[4] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};

// Lines of direction r: rows for the horizontal paths, columns for the vertical
// ones, W + H - 1 diagonals (starting on the entry row, then on the entry column).
__host__ __device__ inline int line_count(int dx, int dy, int W, int H) {
  return dy == 0 ? H : dx == 0 ? W : W + H - 1;
}

// The first pixel of line i of direction (dx, dy) and the line's length.
__device__ __forceinline__ void line_start(int dx, int dy, int W, int H, int i, int* xs, int* ys, int* n) {
  if (dy == 0) {
    *xs = dx > 0 ? 0 : W - 1;
    *ys = i;
  } else if (dx == 0) {
    *xs = i;
    *ys = dy > 0 ? 0 : H - 1;
  } else if (i < W) {
    *xs = i;
    *ys = dy > 0 ? 0 : H - 1;
  } else {
    const int j = i - W + 1;  // 1 .. H - 1: rows after the entry row
    *xs = dx > 0 ? 0 : W - 1;
    *ys = dy > 0 ? j : H - 1 - j;
  }
  const int nx = dx > 0 ? W - *xs : dx < 0 ? *xs + 1 : 1 << 30;
  const int ny = dy > 0 ? H - *ys : dy < 0 ? *ys + 1 : 1 << 30;
  *n = nx < ny ? nx : ny;
}

// What a step reads from global memory. `inside`: every right pixel of the warp's
// DP disparities (the padded ones too) lies inside the right image, which holds
// for all but the first dmin + DP - 1 and the last -dmin columns of a row: one test
// for the warp (x is the same in every lane) instead of one a disparity, the costs
// then need no outside case, and the lane's values come in 128-bit loads from the
// census copy that holds them aligned (launch_census). The warp's values span
// 256 DPL bytes and each load instruction touches 2 DPL cache lines of it: DPL
// 64-bit loads cost 2 DPL^2 L1 wavefronts a step, DPL / 2 128-bit ones half that.
// The L1 was the path-line kernel's limit (95 % of its throughput at 1080p / 128 /
// 8 with the 64-bit loads, H200, Nsight Compute).
template <int DPL>
struct StepIn {
  std::uint64_t cl;
  std::uint64_t cr[DPL];
  int g;
  bool inside;
};

// pix = y * W + x, kept by the caller from step to step.
template <int DPL>
__device__ __forceinline__ void load_step(const LineArgs& a, int x, std::size_t pix, int k0, StepIn<DPL>& s) {
  constexpr int DP = 32 * DPL;
  const int W = a.width;
  s.cl = __ldg(a.census_left + pix);
  const int xr0 = x - a.dmin - k0;  // the lane's first right pixel; then xr0 - j
  s.inside = x - a.dmin - (DP - 1) >= 0 && x - a.dmin < W;
  const std::uint64_t* right = a.census_right + (static_cast<std::ptrdiff_t>(pix) - a.dmin - k0);
  if (s.inside) {
    // The lane's DPL values are consecutive, lowest at i = pix - dmin - k0 - (DPL - 1);
    // copy (-i) mod 4 holds them 32-byte aligned (DPL >= 4), copy i mod 2 16-byte
    // aligned (DPL = 2: then every lane of the warp reads the same copy): DPL / 2
    // loads of 128 bits.
    const std::ptrdiff_t i = static_cast<std::ptrdiff_t>(pix) - a.dmin - k0 - (DPL - 1);
    const int sh = DPL >= 4 ? static_cast<int>(-i & 3) : static_cast<int>(i & 1);
    const auto* v = reinterpret_cast<const ulonglong2*>(a.census_right + sh * a.census_copy_stride + i + sh);
#pragma unroll
    for (int q = 0; q < DPL / 2; ++q) {
      const ulonglong2 e = __ldg(v + q);
      s.cr[DPL - 1 - 2 * q] = e.x;  // value i + 2q is disparity k0 + DPL - 1 - 2q
      s.cr[DPL - 2 - 2 * q] = e.y;
    }
  } else {
#pragma unroll
    for (int j = 0; j < DPL; ++j)
      s.cr[j] = static_cast<unsigned>(xr0 - j) < static_cast<unsigned>(W) ? __ldg(right - j) : 0ull;
  }
  s.g = a.adaptive ? static_cast<int>(__ldg(a.grey + pix)) : 0;
}

// The step's DPL matching costs, each at most the census length.
template <int DPL>
__device__ __forceinline__ void step_costs(const LineArgs& a, const StepIn<DPL>& s, int x, int k0,
                                           std::uint32_t (&c)[DPL]) {
  if (s.inside) {
#pragma unroll
    for (int j = 0; j < DPL; ++j) c[j] = static_cast<std::uint32_t>(sgm::matching_cost(s.cl, s.cr[j], true, a.max_cost));
  } else {
#pragma unroll
    for (int j = 0; j < DPL; ++j) {
      const int xr = x - a.dmin - (k0 + j);
      const bool inside = static_cast<unsigned>(xr) < static_cast<unsigned>(a.width);
      c[j] = static_cast<std::uint32_t>(sgm::matching_cost(s.cl, s.cr[j], inside, a.max_cost));
    }
  }
}

// U8: the 8-bit step (path_step_u8; only with H8 and DPL >= 4), else the 16-bit one.
template <int DPL, bool H8, bool DPX, bool U8>
__global__ void __launch_bounds__(kLineWarps * 32) path_lines_kernel(LineArgs a) {
  static_assert(!U8 || (H8 && DPL >= 4), "the 8-bit step stores bytes, four disparities a word");
  __shared__ std::uint16_t p2tab[256];
  for (int i = threadIdx.x; i < 256; i += blockDim.x)
    p2tab[i] = static_cast<std::uint16_t>(a.adaptive ? sgm::adaptive_p2(a.p1, a.p2, a.adaptive_scale, i) : a.p2);
  __syncthreads();
  const int W = a.width, H = a.height;
  // Which direction and line: a.first_line[d] is the first global line of direction d.
  const int line = static_cast<int>(blockIdx.x) * kLineWarps + static_cast<int>(threadIdx.x >> 5);
  if (line >= a.first_line[a.paths]) return;
  int slot = 0;
  while (line >= a.first_line[slot + 1]) ++slot;
  const int d = a.slot_dir[slot];
  const int2 r = a.paths == 8 ? kDirs8[d] : kDirs4[d];
  int x = 0, y = 0, n = 0;
  line_start(r.x, r.y, W, H, line - a.first_line[slot], &x, &y, &n);

  constexpr int DP = 32 * DPL, HB = H8 ? 1 : 2;
  using V = std::conditional_t<U8, Vec8<DPL>, Vec<DPL>>;
  const int lane = static_cast<int>(threadIdx.x & 31), k0 = lane * DPL;
  V mask;
  if constexpr (U8)
    mask = pad_mask8<DPL>(k0, a.ndisp);
  else
    mask = pad_mask<DPL>(k0, a.ndisp);
  const std::uint32_t p1x = static_cast<std::uint32_t>(a.p1) * (U8 ? 0x01010101u : 0x10001u);
  unsigned char* out = a.volume[d];
  const std::ptrdiff_t step_px = static_cast<std::ptrdiff_t>(r.y) * W + r.x;
  std::size_t pix = static_cast<std::size_t>(y) * W + x;

  StepIn<DPL> cur;
  load_step<DPL>(a, x, pix, k0, cur);
  StepIn<DPL> next = cur;
  V L{};
  std::uint32_t m = 0;
  int g_last = 0;
  for (int t = 0; t < n; ++t) {
    const std::size_t pix_next = static_cast<std::size_t>(static_cast<std::ptrdiff_t>(pix) + step_px);
    if (t + 1 < n) load_step<DPL>(a, x + r.x, pix_next, k0, next);
    std::uint32_t c[DPL];
    step_costs<DPL>(a, cur, x, k0, c);
    std::uint32_t p2 = static_cast<std::uint32_t>(a.p2);
    if (a.adaptive && t > 0) p2 = p2tab[cur.g > g_last ? cur.g - g_last : g_last - cur.g];
    g_last = cur.g;
    V C, Ln;
    std::uint32_t mn;
    if constexpr (U8) {
#pragma unroll
      for (int i = 0; i < DPL / 4; ++i)
        C.w[i] = c[4 * i] | (c[4 * i + 1] << 8) | (c[4 * i + 2] << 16) | (c[4 * i + 3] << 24);
      path_step_u8<DPL>(L, m, t > 0, C, p1x, p2, mask, lane, Ln, &mn);
      // The bytes are the volume's layout already (byte j = disparity k0 + j).
      unsigned char* o = out + pix * DP + k0;
      if constexpr (DPL == 4) {
        *reinterpret_cast<std::uint32_t*>(o) = Ln.w[0];
      } else if constexpr (DPL == 8) {
        *reinterpret_cast<uint2*>(o) = make_uint2(Ln.w[0], Ln.w[1]);
      } else {
#pragma unroll
        for (int q = 0; q < DPL / 16; ++q)
          reinterpret_cast<uint4*>(o)[q] = make_uint4(Ln.w[4 * q], Ln.w[4 * q + 1], Ln.w[4 * q + 2], Ln.w[4 * q + 3]);
      }
    } else {
#pragma unroll
      for (int h = 0; h < DPL / 2; ++h) C.w[h] = c[2 * h] | (c[2 * h + 1] << 16);
      path_step<DPL, DPX>(L, m, t > 0, C, p1x, p2, mask, lane, Ln, &mn);
      store_h<DPL, H8>(out + (pix * DP + k0) * HB, Ln);
    }
    L = Ln;
    m = mn;
    cur = next;
    x += r.x;
    y += r.y;
    pix = pix_next;
  }
}

template <int DPL, bool H8>
cudaError_t launch_dh(const LineArgs& a, cudaStream_t stream) {
  const int lines = a.first_line[a.paths];
  const int blocks = (lines + kLineWarps - 1) / kLineWarps;
  if constexpr (H8 && DPL >= 4) {
    if (a.u8) {
      path_lines_kernel<DPL, true, true, true><<<blocks, kLineWarps * 32, 0, stream>>>(a);
      return cudaGetLastError();
    }
  }
  if (a.dpx)
    path_lines_kernel<DPL, H8, true, false><<<blocks, kLineWarps * 32, 0, stream>>>(a);
  else
    path_lines_kernel<DPL, H8, false, false><<<blocks, kLineWarps * 32, 0, stream>>>(a);
  return cudaGetLastError();
}

template <int DPL>
cudaError_t launch_d(bool h8, const LineArgs& a, cudaStream_t stream) {
  return h8 ? launch_dh<DPL, true>(a, stream) : launch_dh<DPL, false>(a, stream);
}

}  // namespace

void path_line_layout(int paths, int width, int height, LineArgs* a) {
  static const int dirs8[8][2] = {{1, 0}, {0, 1}, {1, 1}, {-1, 1}, {-1, 0}, {0, -1}, {-1, -1}, {1, -1}};
  static const int dirs4[4][2] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
  // The longest lines first (rows, then columns, then the diagonals, of which many
  // are short), so that the launch does not end on a few long lines.
  static const int order8[8] = {0, 4, 1, 5, 2, 3, 6, 7};
  static const int order4[4] = {0, 2, 1, 3};
  const bool wide = width >= height;
  a->paths = paths;
  a->first_line[0] = 0;
  for (int s = 0; s < paths; ++s) {
    int d = paths == 8 ? order8[s] : order4[s];
    // Taller than wide: the columns are the longer lines.
    if (!wide && s < 4) d = paths == 8 ? order8[(s + 2) % 4] : order4[(s + 2) % 4];
    a->slot_dir[s] = d;
    const int* r = paths == 8 ? dirs8[d] : dirs4[d];
    a->first_line[s + 1] = a->first_line[s] + line_count(r[0], r[1], width, height);
  }
}

cudaError_t launch_path_lines(int dpl, bool h8, const LineArgs& a, cudaStream_t stream) {
  if (a.first_line[a.paths] <= 0) return cudaErrorInvalidValue;
  switch (dpl) {
    case 2: return launch_d<2>(h8, a, stream);
    case 4: return launch_d<4>(h8, a, stream);
    case 8: return launch_d<8>(h8, a, stream);
    case 16: return launch_d<16>(h8, a, stream);
    default: return cudaErrorInvalidValue;
  }
}

}  // namespace depthcue::cuda::stereo::detail
