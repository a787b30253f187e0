// The refined disparity of Refinement::kFillMedian on the GPU (cpu::fill_median,
// depthcue/fill_median.h), three kernels:
//
//   fill_rows_kernel        one block a row: each thread takes a chunk of the row,
//                           finds its first and last valid pixel, thread 0 scans
//                           the chunks' bounds, then each thread fills its chunk's
//                           holes from the nearest valid pixels left and right (the
//                           farther one inside the row, the one there is at its ends)
//                           and the row says whether it had a valid pixel;
//   fill_empty_rows_kernel  a row without a valid pixel copies the nearest row above
//                           that had one, else the nearest below;
//   fill_median_kernel      a warp a row segment of 32 pixels: a valid pixel takes
//                           its value, and the warp computes each hole's weighted
//                           median together (px::fill_median_at's rule, its per-tap
//                           loops over the lanes; integer sums, so the same bits);
//                           written to D_c (the d of c_levels).
//
// host_emulation.h runs the first two bodies on the CPU, and for the third
// px::fill_median_at itself, a thread a pixel (the GPU parity tests compare the
// warp's form with cpu::fill_median bit for bit).
#include "cuda_check.h"
#include "depthcue/cuda/host_emulation.h"
#include "depthcue/cuda/stages.h"
#include "depthcue/fill_median.h"
#include "depthcue/pixel_formulas.h"
#include "stage_common.h"

namespace depthcue::cuda {
namespace {

constexpr int kFillThreads = 256;

struct FillArgs {
  PlaneGeometry g;
  const PixelLabD* level0 = nullptr;  // D_0: the sanitised input disparity
  const std::uint8_t* rgb = nullptr;
  std::ptrdiff_t rgb_stride = 0;  // bytes
  const FillMedianTables* tables = nullptr;
  float* filled = nullptr;  // g.pitch floats a row
  int* row_has = nullptr;   // g.height
  PixelLabD* dc = nullptr;  // c_levels: its d receives D_c
};

// A hole's value before the next valid pixel to its right is known.
constexpr float kNoNext = -2.0f;

DC_HD int chunk_size(int width) { return (width + kFillThreads - 1) / kFillThreads; }

// Thread t's chunk of row y: its first and last valid index (-1: none).
DC_HD void chunk_bounds(const FillArgs& a, int y, int t, int* first, int* last) {
  const int c = chunk_size(a.g.width), x0 = t * c, x1 = x0 + c < a.g.width ? x0 + c : a.g.width;
  const PixelLabD* row = a.level0 + static_cast<std::ptrdiff_t>(y) * a.g.pitch;
  *first = -1;
  *last = -1;
  for (int x = x0; x < x1; ++x)
    if (px::is_valid_disparity(row[x].d)) {
      if (*first < 0) *first = x;
      *last = x;
    }
}

// Fills thread t's chunk given the last valid index before it (prev) and the
// first after it (next), -1 for none: right to left the next valid value, then
// left to right the hole's value (background_fill's rule).
DC_HD void fill_chunk(const FillArgs& a, int y, int t, int prev, int next) {
  const int c = chunk_size(a.g.width), x0 = t * c, x1 = x0 + c < a.g.width ? x0 + c : a.g.width;
  const PixelLabD* row = a.level0 + static_cast<std::ptrdiff_t>(y) * a.g.pitch;
  float* out = a.filled + static_cast<std::ptrdiff_t>(y) * a.g.pitch;
  float nv = next >= 0 ? row[next].d : kNoNext;
  for (int x = x1 - 1; x >= x0; --x) {
    const float d = row[x].d;
    if (px::is_valid_disparity(d)) {
      nv = d;
    } else {
      out[x] = nv;
    }
  }
  float pv = prev >= 0 ? row[prev].d : kNoNext;
  for (int x = x0; x < x1; ++x) {
    const float d = row[x].d;
    if (px::is_valid_disparity(d)) {
      out[x] = d;
      pv = d;
      continue;
    }
    const float n = out[x];
    if (pv != kNoNext) {
      out[x] = n != kNoNext ? (pv < n ? pv : n) : pv;
    } else {
      out[x] = n != kNoNext ? n : px::kMissing;
    }
  }
}

// Thread 0's scan over the chunks' bounds: prev[t] = the last valid index before
// chunk t, next[t] = the first after it (-1: none); returns whether the row has one.
DC_HD bool scan_chunks(const int* first, const int* last, int* prev, int* next) {
  int p = -1;
  for (int t = 0; t < kFillThreads; ++t) {
    prev[t] = p;
    if (last[t] >= 0) p = last[t];
  }
  int n = -1;
  for (int t = kFillThreads - 1; t >= 0; --t) {
    next[t] = n;
    if (first[t] >= 0) n = first[t];
  }
  return p >= 0;
}

// The nearest row with a valid pixel above y, else below; -1 if none.
DC_HD int source_row(const int* row_has, int height, int y) {
  for (int r = y - 1; r >= 0; --r)
    if (row_has[r]) return r;
  for (int r = y + 1; r < height; ++r)
    if (row_has[r]) return r;
  return -1;
}

DC_HD float refined_at(const FillArgs& a, int x, int y, float* vals, std::int32_t* wts) {
  const std::ptrdiff_t i = static_cast<std::ptrdiff_t>(y) * a.g.pitch + x;
  const float f = a.filled[i];
  if (px::is_valid_disparity(a.level0[i].d) || !px::is_valid_disparity(f)) return f;
  return px::fill_median_at(a.filled, static_cast<int>(a.g.pitch), a.rgb, static_cast<int>(a.rgb_stride), a.g.width,
                            a.g.height, x, y, a.tables->space, a.tables->colour, a.tables->radius, vals, wts);
}

__global__ void __launch_bounds__(kFillThreads) fill_rows_kernel(FillArgs a) {
  __shared__ int first[kFillThreads], last[kFillThreads], prev[kFillThreads], next[kFillThreads];
  const int y = static_cast<int>(blockIdx.x), t = static_cast<int>(threadIdx.x);
  chunk_bounds(a, y, t, &first[t], &last[t]);
  __syncthreads();
  if (t == 0) a.row_has[y] = scan_chunks(first, last, prev, next) ? 1 : 0;
  __syncthreads();
  fill_chunk(a, y, t, prev[t], next[t]);
}

__global__ void __launch_bounds__(kFillThreads) fill_empty_rows_kernel(FillArgs a) {
  const int y = static_cast<int>(blockIdx.x);
  if (a.row_has[y]) return;
  __shared__ int src;
  if (threadIdx.x == 0) src = source_row(a.row_has, a.g.height, y);
  __syncthreads();
  float* out = a.filled + static_cast<std::ptrdiff_t>(y) * a.g.pitch;
  const float* in = src >= 0 ? a.filled + static_cast<std::ptrdiff_t>(src) * a.g.pitch : nullptr;
  for (int x = static_cast<int>(threadIdx.x); x < a.g.width; x += kFillThreads) out[x] = in ? in[x] : px::kMissing;
}

// Taps a lane takes of the largest window: lane l takes taps l, l + 32, ...
constexpr int kTapSlots = (kFillMedianMaxTaps + 31) / 32;

// One warp a row segment of 32 pixels (the level kernels' block shape): a valid
// pixel, or a hole without any valid tap value, takes its filled value; then the
// warp computes each hole's weighted median together, the window's taps spread
// over the lanes (their values as ordered bits and their weights in registers),
// the total and every bisection step's sum by one warp reduction. It is
// px::fill_median_at's rule (the smallest tap value whose taps at or below it
// carry at least half of the total weight, found by bisection over the values'
// bits) with the per-tap loops split over the lanes: the sums are of integers,
// so the result is the same bit for bit, and no thread holds a window in local
// memory or idles while a neighbour's hole is computed.
__global__ void __launch_bounds__(detail::kLevelCols * detail::kLevelRows) fill_median_kernel(FillArgs a) {
  const int lane = static_cast<int>(threadIdx.x);
  const int x = static_cast<int>(blockIdx.x * blockDim.x + threadIdx.x);
  const int y = static_cast<int>(blockIdx.y * blockDim.y + threadIdx.y);
  if (y >= a.g.height) return;  // the warp's row: all or none of its lanes
  const std::ptrdiff_t i = static_cast<std::ptrdiff_t>(y) * a.g.pitch + x;
  const bool inside = x < a.g.width;
  const float f = inside ? a.filled[i] : 0.0f;
  const bool hole = inside && !px::is_valid_disparity(a.level0[i].d) && px::is_valid_disparity(f);
  if (inside && !hole) a.dc[i].d = f;
  unsigned holes = __ballot_sync(0xFFFFFFFFu, hole);
  if (holes == 0u) return;

  const int r = a.tables->radius, side = 2 * r + 1, taps = side * side;
  const int W = a.g.width, H = a.g.height;
  const int pitch = static_cast<int>(a.g.pitch);
  const std::ptrdiff_t rs = a.rgb_stride;
  while (holes != 0u) {
    const int src = __ffs(holes) - 1;
    holes &= holes - 1u;
    const int px_ = __shfl_sync(0xFFFFFFFFu, x, src);
    const std::uint8_t* c0 = a.rgb + static_cast<std::ptrdiff_t>(y) * rs + 3 * px_;
    const int R = c0[0], G = c0[1], B = c0[2];
    std::uint32_t bits[kTapSlots];
    std::int32_t wts[kTapSlots];
    std::int32_t total = 0;
    std::uint32_t lo = 0xFFFFFFFFu, hi = 0;
#pragma unroll
    for (int k = 0; k < kTapSlots; ++k) {
      const int t = lane + 32 * k;
      bits[k] = 0;
      wts[k] = 0;
      if (t >= taps) continue;
      const int dy = t / side - r, dx = t % side - r;
      const int yy = y + dy, xx = px_ + dx;
      if (yy < 0 || yy >= H || xx < 0 || xx >= W) continue;
      const float v = a.filled[static_cast<std::ptrdiff_t>(yy) * pitch + xx];
      if (!px::is_valid_disparity(v)) continue;
      const std::uint8_t* c = a.rgb + static_cast<std::ptrdiff_t>(yy) * rs + 3 * xx;
      const int dr = c[0] - R, dg = c[1] - G, db = c[2] - B;
      const std::int32_t wt = px::fill_median_weight(a.tables->space, a.tables->colour, t, dr, dg, db);
      if (wt == 0) continue;
      bits[k] = px::ordered_bits(v);
      wts[k] = wt;
      total += wt;
      lo = bits[k] < lo ? bits[k] : lo;
      hi = bits[k] > hi ? bits[k] : hi;
    }
    total = static_cast<std::int32_t>(__reduce_add_sync(0xFFFFFFFFu, static_cast<unsigned>(total)));
    float out;
    if (total == 0) {
      out = __shfl_sync(0xFFFFFFFFu, f, src);  // no tap carries weight: the filled value
    } else {
      lo = __reduce_min_sync(0xFFFFFFFFu, lo);
      hi = __reduce_max_sync(0xFFFFFFFFu, hi);
      const std::int32_t half = total - total / 2;
      while (lo < hi) {
        const std::uint32_t mid = lo + (hi - lo) / 2;
        std::int32_t sum = 0;
#pragma unroll
        for (int k = 0; k < kTapSlots; ++k) sum += bits[k] <= mid ? wts[k] : 0;  // empty slots weigh 0
        sum = static_cast<std::int32_t>(__reduce_add_sync(0xFFFFFFFFu, static_cast<unsigned>(sum)));
        if (sum >= half) {
          hi = mid;
        } else {
          lo = mid + 1;
        }
      }
      out = px::bits_to_float(static_cast<std::int32_t>(lo));
    }
    if (lane == src) a.dc[i].d = out;
  }
}

Status make_fill_args(PlaneGeometry g, const PixelLabD* level0, ImageView<const std::uint8_t> rgb,
                      const FillMedianTables* tables, float* filled, int* row_has, PixelLabD* dc, FillArgs* a) {
  if (Status s = detail::check_geometry(g, "fill_median"); !s) return s;
  if (!level0) return detail::null_plane("fill_median", "level0");
  if (!tables) return detail::null_plane("fill_median", "tables");
  if (!filled) return detail::null_plane("fill_median", "filled");
  if (!row_has) return detail::null_plane("fill_median", "row_has");
  if (!dc) return detail::null_plane("fill_median", "the refined level");
  if (rgb.data == nullptr || rgb.width != g.width || rgb.height != g.height || rgb.channels != 3)
    return {StatusCode::kInvalidArgument, "fill_median: the image must be " + std::to_string(g.width) + "x" +
                                              std::to_string(g.height) + " RGB (3 channels)"};
  a->g = g;
  a->level0 = level0;
  a->rgb = rgb.data;
  a->rgb_stride = rgb.stride;
  a->tables = tables;
  a->filled = filled;
  a->row_has = row_has;
  a->dc = dc;
  return Status::ok();
}

}  // namespace

Status launch_fill_median(PlaneGeometry g, const PixelLabD* level0, ImageView<const std::uint8_t> rgb,
                          const FillMedianTables* tables, float* filled, int* row_has, PixelLabD* dc,
                          cudaStream_t stream) {
  FillArgs a;
  if (Status s = make_fill_args(g, level0, rgb, tables, filled, row_has, dc, &a); !s) return s;
  fill_rows_kernel<<<g.height, kFillThreads, 0, stream>>>(a);
  DC_CUDA_LAUNCHED("fill_rows_kernel", stream);
  fill_empty_rows_kernel<<<g.height, kFillThreads, 0, stream>>>(a);
  DC_CUDA_LAUNCHED("fill_empty_rows_kernel", stream);
  const dim3 block(detail::kLevelCols, detail::kLevelRows);
  const dim3 grid((g.width + block.x - 1) / block.x, (g.height + block.y - 1) / block.y);
  fill_median_kernel<<<grid, block, 0, stream>>>(a);
  DC_CUDA_LAUNCHED("fill_median_kernel", stream);
  return Status::ok();
}

Status emulation::fill_median(PlaneGeometry g, const PixelLabD* level0, ImageView<const std::uint8_t> rgb,
                              const FillMedianTables* tables, float* filled, int* row_has, PixelLabD* dc) {
  FillArgs a;
  if (Status s = make_fill_args(g, level0, rgb, tables, filled, row_has, dc, &a); !s) return s;
  // fill_rows_kernel, block by block: the threads' bounds, thread 0's scan, the chunks.
  int first[kFillThreads], last[kFillThreads], prev[kFillThreads], next[kFillThreads];
  for (int y = 0; y < g.height; ++y) {
    for (int t = 0; t < kFillThreads; ++t) chunk_bounds(a, y, t, &first[t], &last[t]);
    row_has[y] = scan_chunks(first, last, prev, next) ? 1 : 0;
    for (int t = 0; t < kFillThreads; ++t) fill_chunk(a, y, t, prev[t], next[t]);
  }
  // fill_empty_rows_kernel: sources are rows that had a valid pixel, never copied ones.
  for (int y = 0; y < g.height; ++y) {
    if (row_has[y]) continue;
    const int src = source_row(row_has, g.height, y);
    float* out = filled + static_cast<std::ptrdiff_t>(y) * g.pitch;
    for (int x = 0; x < g.width; ++x) out[x] = src >= 0 ? filled[static_cast<std::ptrdiff_t>(src) * g.pitch + x] : px::kMissing;
  }
  // fill_median_kernel.
  float vals[kFillMedianMaxTaps];
  std::int32_t wts[kFillMedianMaxTaps];
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) dc[static_cast<std::ptrdiff_t>(y) * g.pitch + x].d = refined_at(a, x, y, vals, wts);
  return Status::ok();
}

}  // namespace depthcue::cuda
