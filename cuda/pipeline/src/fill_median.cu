// The refined disparity of Refinement::kFillMedian on the GPU (cpu::fill_median,
// depthcue/fill_median.h), three kernels:
//
//   fill_rows_kernel        one block a row, in tiles of 256 pixels (a pixel a
//                           thread, so a warp reads one contiguous run): a block scan gives
//                           each pixel the last valid pixel at or left of it, a
//                           second from the right the first at or right of it,
//                           and a hole takes the farther of the two inside the
//                           row, the one there is at its ends (background_fill's
//                           rule, fill_value); the row says whether it had one;
//   fill_empty_rows_kernel  a row without a valid pixel copies the nearest row above
//                           that had one, else the nearest below;
//   fill_median_kernel      a warp a row segment of 32 pixels at a time, taken from
//                           a counter until none is left: a valid pixel takes
//                           its value, and the warp computes each hole's weighted
//                           median together (px::fill_median_at's rule, its per-tap
//                           loops over the lanes; integer sums, so the same bits);
//                           written to D_c (the d of c_levels).
//
// The median is found by median_search (below): px::fill_median_at's bisection
// over the values' bits, cut in four instead of two a step and its bounds moved
// onto tap values after each, which takes 3-5 steps where the bisection takes
// 20-23 (1080p, radius 6) and gives the same value (the smallest tap value whose
// taps at or below it carry half of the weight is one number, however it is
// searched for).
//
// host_emulation.h runs the same rules on the CPU: the row fill as one loop each
// way with fill_value (not the kernel's tiles and block scans, which only the GPU
// parity tests check, at widths around one and two tiles among them), the empty
// rows' body, and for the median the same gathering and median_search over the
// whole window as one lane (the GPU parity tests compare the kernels with
// cpu::fill_median bit for bit).
#include "depthcue/cuda/cuda_check.h"
#include "depthcue/cuda/host_emulation.h"
#include "depthcue/cuda/stages.h"
#include "depthcue/fill_median.h"
#include "depthcue/pixel_formulas.h"
#include "level_map.cuh"  // DC_UNROLL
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
  int radius = 0;  // tables->radius, known to the host (the tables may be in device memory)
  float* filled = nullptr;  // g.pitch floats a row
  int* row_has = nullptr;   // g.height flags, then the median kernel's work counter
  PixelLabD* dc = nullptr;  // c_levels: its d receives D_c
};

// A side without a valid pixel in the row.
constexpr float kNoValue = px::kNoFillValue;

// A pixel's filled value from its own disparity d and the nearest valid ones to
// its left and right (kNoValue: none): d where valid, else background_fill's rule.
DC_HD float fill_value(float d, float left, float right) {
  return px::is_valid_disparity(d) ? d : px::background_fill_hole(left, right);
}

// The nearest row with a valid pixel above y, else below; -1 if none.
DC_HD int source_row(const int* row_has, int height, int y) {
  for (int r = y - 1; r >= 0; --r)
    if (row_has[r]) return r;
  for (int r = y + 1; r < height; ++r)
    if (row_has[r]) return r;
  return -1;
}

// A slot without a tap: above every tap value (a finite non-negative float's bits
// are at most 0x7F7FFFFF; a -0.0 tap, 0x80000000, sorts above them in the CPU's
// order and the GPU's alike, and still below this), of weight 0.
constexpr std::uint32_t kEmptySlot = 0xFFFFFFFFu;

// The weighted median of one hole from its taps, spread over the lanes of a warp
// (N slots a lane) or held by one thread (N the whole window): the smallest
// ordered value t with S(t) = (the weights of the taps <= t) >= half, in bits.
// `lo` and `hi` are the least and greatest tap value, S(hi) = total >= half.
// Each step tests three thresholds at once (their sums are independent, so a
// warp's three reductions overlap) and keeps the quarter of [lo, hi] that holds
// t; then the bound that moved goes onto the nearest tap value inside, since t
// is a tap value (S only steps there), which ends the search as soon as one
// value is left. Empty slots (kEmptySlot, weight 0) lie above every bound.
// Warp gives the sums, minima and maxima over the lanes (the identity for one
// thread).
template <int N, class Warp>
DC_HD std::uint32_t median_search(const std::uint32_t* bits, const std::int32_t* wts, std::int32_t half,
                                  std::uint32_t lo, std::uint32_t hi, const Warp& warp) {
  while (lo < hi) {
    const std::uint32_t m2 = lo + (hi - lo) / 2;  // lo <= m1 <= m2 <= m3 < hi
    const std::uint32_t m1 = lo + (m2 - lo) / 2, m3 = m2 + (hi - m2) / 2;
    std::int32_t s1 = 0, s2 = 0, s3 = 0;
    DC_UNROLL
    for (int k = 0; k < N; ++k) {
      s1 += bits[k] <= m1 ? wts[k] : 0;
      s2 += bits[k] <= m2 ? wts[k] : 0;
      s3 += bits[k] <= m3 ? wts[k] : 0;
    }
    s1 = warp.sum(s1);
    s2 = warp.sum(s2);
    s3 = warp.sum(s3);
    // Which bounds moved: lo stays a tap value while only hi moves, and so on.
    bool new_lo = true, new_hi = true;
    if (s1 >= half) {
      hi = m1;
      new_lo = false;
    } else if (s2 >= half) {
      lo = m1 + 1;
      hi = m2;
    } else if (s3 >= half) {
      lo = m2 + 1;
      hi = m3;
    } else {
      lo = m3 + 1;
      new_hi = false;
    }
    if (lo >= hi) break;
    if (new_lo) {
      std::uint32_t v = kEmptySlot;
      DC_UNROLL
      for (int k = 0; k < N; ++k) v = bits[k] >= lo && bits[k] < v ? bits[k] : v;
      lo = warp.min(v);
    }
    if (new_hi) {
      std::uint32_t v = 0;
      DC_UNROLL
      for (int k = 0; k < N; ++k) v = bits[k] <= hi && bits[k] > v ? bits[k] : v;
      hi = warp.max(v);
    }
  }
  return lo;
}

// One thread is its own warp: the host emulation's median_search.
struct OneThread {
  DC_HD std::int32_t sum(std::int32_t v) const { return v; }
  DC_HD std::uint32_t min(std::uint32_t v) const { return v; }
  DC_HD std::uint32_t max(std::uint32_t v) const { return v; }
};

// A thread's slots of the window of radius r: slot k is tap first + step * k
// (row-major, (dy + r) * (2r + 1) + (dx + r)), its offset packed as
// (dy + 128) << 16 | (dx + 128) (the same for every hole a thread gathers, so
// computed once); a slot past the window gets kNoTap.
constexpr int kNoTap = -1;
DC_HD int tap_dy(int off) { return (off >> 16) - 128; }
DC_HD int tap_dx(int off) { return (off & 0xFFFF) - 128; }
template <int N>
DC_HD void slot_taps(const FillArgs& a, int first, int step, int* off) {
  const int r = a.radius, side = 2 * r + 1, taps = side * side;
  DC_UNROLL
  for (int k = 0; k < N; ++k) {
    const int t = first + step * k;
    off[k] = t < taps ? (t / side - r + 128) << 16 | (t % side - r + 128) : kNoTap;
  }
}

// Hole (x, y)'s taps in a thread's slots (slot_taps): a slot outside the window
// or the frame, on an invalid filled value or of weight 0 is empty (kEmptySlot,
// weight 0). Adds the weights to *total and widens [*lo, *hi] over the weighted
// values.
template <int N>
DC_HD void gather_taps(const FillArgs& a, int x, int y, int first, int step, const int* off, std::uint32_t* bits,
                       std::int32_t* wts, std::int32_t* total, std::uint32_t* lo, std::uint32_t* hi) {
  const std::ptrdiff_t rs = a.rgb_stride;
  const std::uint8_t* c0 = a.rgb + static_cast<std::ptrdiff_t>(y) * rs + 3 * x;
  const int R = c0[0], G = c0[1], B = c0[2];
  DC_UNROLL
  for (int k = 0; k < N; ++k) {
    bits[k] = kEmptySlot;
    wts[k] = 0;
    if (off[k] == kNoTap) continue;
    const int yy = y + tap_dy(off[k]), xx = x + tap_dx(off[k]);
    if (yy < 0 || yy >= a.g.height || xx < 0 || xx >= a.g.width) continue;
    const float v = a.filled[static_cast<std::ptrdiff_t>(yy) * a.g.pitch + xx];
    if (!px::is_valid_disparity(v)) continue;
    const std::uint8_t* c = a.rgb + static_cast<std::ptrdiff_t>(yy) * rs + 3 * xx;
    const std::int32_t wt =
        px::fill_median_weight(a.tables->space, a.tables->colour, first + step * k, c[0] - R, c[1] - G, c[2] - B);
    if (wt == 0) continue;
    bits[k] = px::ordered_bits(v);
    wts[k] = wt;
    *total += wt;
    *lo = bits[k] < *lo ? bits[k] : *lo;
    *hi = bits[k] > *hi ? bits[k] : *hi;
  }
}

// The host emulation's D_c at (x, y): the whole window in one thread's slots
// (slot_taps<kFillMedianMaxTaps>(a, 0, 1, ...), tap k in slot k).
float refined_at(const FillArgs& a, int x, int y, const int* off, std::uint32_t* bits, std::int32_t* wts) {
  const std::ptrdiff_t i = static_cast<std::ptrdiff_t>(y) * a.g.pitch + x;
  const float f = a.filled[i];
  if (px::is_valid_disparity(a.level0[i].d) || !px::is_valid_disparity(f)) return f;
  std::int32_t total = 0;
  std::uint32_t lo = 0xFFFFFFFFu, hi = 0;
  gather_taps<kFillMedianMaxTaps>(a, x, y, 0, 1, off, bits, wts, &total, &lo, &hi);
  if (total == 0) return f;
  return px::bits_to_float(
      static_cast<std::int32_t>(median_search<kFillMedianMaxTaps>(bits, wts, total - total / 2, lo, hi, OneThread{})));
}

// Block scans of one int a thread, thread order = pixel order: the greatest of
// threads <= t (prefix) or the least of threads >= t (suffix), and the whole
// tile's (*all). `agg` is shared scratch of a value a warp.
constexpr int kFillWarps = kFillThreads / 32;
__device__ int block_prefix_max(int v, int* agg, int* all) {
  const int lane = static_cast<int>(threadIdx.x) & 31, w = static_cast<int>(threadIdx.x) >> 5;
  DC_UNROLL
  for (int o = 1; o < 32; o <<= 1) {
    const int u = __shfl_up_sync(0xFFFFFFFFu, v, o);
    if (lane >= o) v = u > v ? u : v;
  }
  if (lane == 31) agg[w] = v;
  __syncthreads();
  int a = agg[0];
  DC_UNROLL
  for (int i = 0; i < kFillWarps; ++i) {
    if (i < w) v = agg[i] > v ? agg[i] : v;
    a = agg[i] > a ? agg[i] : a;
  }
  __syncthreads();  // agg is written again by the next scan
  *all = a;
  return v;
}
__device__ int block_suffix_min(int v, int* agg, int* all) {
  const int lane = static_cast<int>(threadIdx.x) & 31, w = static_cast<int>(threadIdx.x) >> 5;
  DC_UNROLL
  for (int o = 1; o < 32; o <<= 1) {
    const int u = __shfl_down_sync(0xFFFFFFFFu, v, o);
    if (lane + o < 32) v = u < v ? u : v;
  }
  if (lane == 0) agg[w] = v;
  __syncthreads();
  int a = agg[0];
  DC_UNROLL
  for (int i = 0; i < kFillWarps; ++i) {
    if (i > w) v = agg[i] < v ? agg[i] : v;
    a = agg[i] < a ? agg[i] : a;
  }
  __syncthreads();
  *all = a;
  return v;
}

__global__ void __launch_bounds__(kFillThreads) fill_rows_kernel(FillArgs a) {
  __shared__ int agg[kFillWarps];
  constexpr int kNone = 0x7FFFFFFF;
  const int y = static_cast<int>(blockIdx.x), t = static_cast<int>(threadIdx.x), W = a.g.width;
  const PixelLabD* row = a.level0 + static_cast<std::ptrdiff_t>(y) * a.g.pitch;
  float* out = a.filled + static_cast<std::ptrdiff_t>(y) * a.g.pitch;
  // Left to right: the last valid index at or before x (-1: none); its value
  // goes to out[x] for now.
  int carry = -1;
  for (int x0 = 0; x0 < W; x0 += kFillThreads) {
    const int x = x0 + t;
    int v = x < W && px::is_valid_disparity(row[x].d) ? x : -1;
    int tile;
    v = block_prefix_max(v, agg, &tile);
    v = v > carry ? v : carry;
    if (x < W) out[x] = v >= 0 ? row[v].d : kNoValue;
    carry = tile > carry ? tile : carry;
  }
  if (t == 0) a.row_has[y] = carry >= 0 ? 1 : 0;
  // The median kernel's work counter starts at 0 (it runs after this kernel on the
  // same stream, so a reset here needs no launch of its own).
  if (t == 0 && y == 0) a.row_has[a.g.height] = 0;
  // Right to left, tile by tile (each thread the same pixels as above, so it
  // reads back only what it wrote): the first valid index at or after x.
  carry = kNone;
  for (int x0 = (W - 1) / kFillThreads * kFillThreads; x0 >= 0; x0 -= kFillThreads) {
    const int x = x0 + t;
    const float d = x < W ? row[x].d : px::kMissing;
    int v = x < W && px::is_valid_disparity(d) ? x : kNone;
    int tile;
    v = block_suffix_min(v, agg, &tile);
    v = v < carry ? v : carry;
    if (x < W) out[x] = fill_value(d, out[x], v != kNone ? row[v].d : kNoValue);
    carry = tile < carry ? tile : carry;
  }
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

// The lanes of a warp: sums, minima and maxima by one warp reduction each.
struct FullWarp {
  __device__ std::int32_t sum(std::int32_t v) const {
    return static_cast<std::int32_t>(__reduce_add_sync(0xFFFFFFFFu, static_cast<unsigned>(v)));
  }
  __device__ std::uint32_t min(std::uint32_t v) const { return __reduce_min_sync(0xFFFFFFFFu, v); }
  __device__ std::uint32_t max(std::uint32_t v) const { return __reduce_max_sync(0xFFFFFFFFu, v); }
};

// Slots a lane needs for radius r: lane l takes taps l, l + 32, ...
constexpr int tap_slots(int r) { return ((2 * r + 1) * (2 * r + 1) + 31) / 32; }

// Warps a block of the median kernel (each takes its own segments, so a block's
// warps no longer wait for each other; 4 was the fastest of 1, 2, 4 and 8 when each
// block had a fixed 4 x 32 pixels: docs/BENCHMARKS.md, "The fill median's search,
// its registers and its blocks").
constexpr int kMedianRows = 4;
constexpr int kMedianThreads = 32 * kMedianRows;

// Blocks an SM keeps of the kernel for kSlots: the registers capped so that 40
// warps fit where the slots leave room (48 a thread, no spill up to 6 slots),
// fewer for the largest windows (10 slots: 80 registers).
constexpr int median_min_blocks(int slots) { return (slots <= 6 ? 40 : 24) / kMedianRows; }

// One warp a row segment of 32 pixels (this function: the segment of row y from x0): a valid
// pixel, or a hole without any valid tap value, takes its filled value; then the
// warp computes each hole's weighted median together, the window's taps spread
// over the lanes (their values as ordered bits and their weights in registers,
// kSlots a lane: the kernel is instantiated for each slot count a radius needs),
// the total and every search step's sums by warp reductions. The sums are of
// integers, so the result is px::fill_median_at's bit for bit, and no thread
// holds a window in local memory or idles while a neighbour's hole is computed.
template <int kSlots>
__device__ __forceinline__ void median_segment(const FillArgs& a, int x0, int y, const int* off) {
  const int lane = static_cast<int>(threadIdx.x);
  const int x = x0 + lane;
  const std::ptrdiff_t i = static_cast<std::ptrdiff_t>(y) * a.g.pitch + x;
  const bool inside = x < a.g.width;
  const float f = inside ? a.filled[i] : 0.0f;
  const bool hole = inside && !px::is_valid_disparity(a.level0[i].d) && px::is_valid_disparity(f);
  if (inside && !hole) a.dc[i].d = f;
  unsigned holes = __ballot_sync(0xFFFFFFFFu, hole);
  const FullWarp warp;
  while (holes != 0u) {
    const int src = __ffs(holes) - 1;
    holes &= holes - 1u;
    const int hx = x0 + src;
    std::uint32_t bits[kSlots];
    std::int32_t wts[kSlots];
    std::int32_t total = 0;
    std::uint32_t lo = 0xFFFFFFFFu, hi = 0;
    gather_taps<kSlots>(a, hx, y, lane, 32, off, bits, wts, &total, &lo, &hi);
    total = warp.sum(total);
    float out;
    if (total == 0) {
      out = __shfl_sync(0xFFFFFFFFu, f, src);  // no tap carries weight: the filled value
    } else {
      const std::uint32_t t = median_search<kSlots>(bits, wts, total - total / 2, warp.min(lo), warp.max(hi), warp);
      out = px::bits_to_float(static_cast<std::int32_t>(t));
    }
    if (lane == src) a.dc[i].d = out;
  }
}

// The warps take the row segments in raster order from a counter
// (row_has[height], zeroed by fill_rows_kernel) until none is left, so a warp that
// finishes early takes the next segment instead of waiting for the busiest warp
// of its block (the holes are uneven: stereo shadows come in bands of columns).
template <int kSlots>
__global__ void __launch_bounds__(kMedianThreads, median_min_blocks(kSlots)) fill_median_kernel(FillArgs a) {
  const int lane = static_cast<int>(threadIdx.x);
  const int per_row = (a.g.width + 31) / 32;
  const int segments = per_row * a.g.height;
  int* counter = a.row_has + a.g.height;
  int off[kSlots];
  slot_taps<kSlots>(a, lane, 32, off);
  for (;;) {
    int seg = 0;
    if (lane == 0) seg = atomicAdd(counter, 1);
    seg = __shfl_sync(0xFFFFFFFFu, seg, 0);
    if (seg >= segments) return;  // the whole warp: seg is the same in every lane
    median_segment<kSlots>(a, (seg % per_row) * 32, seg / per_row, off);
  }
}

template <int kSlots>
void launch_median(const FillArgs& a, cudaStream_t stream) {
  // Enough resident warps to fill the device (they loop over the segments); no
  // more blocks than segments need. Any grid is correct; where the queries fail,
  // a block for every 4 segments (each warp then takes about one).
  const long long segments = static_cast<long long>((a.g.width + 31) / 32) * a.g.height;
  const long long wanted = (segments + kMedianRows - 1) / kMedianRows;
  // The blocks an SM holds depend on the kernel and the architecture only: asked
  // once (0 where the query fails), not every frame.
  static const int blocks_per_sm = [] {
    int n = 0;
    if (cudaOccupancyMaxActiveBlocksPerMultiprocessor(&n, fill_median_kernel<kSlots>, kMedianThreads, 0) != cudaSuccess) {
      (void)cudaGetLastError();
      n = 0;
    }
    return n;
  }();
  long long resident = wanted;
  if (blocks_per_sm > 0) {
    int dev = 0, sms = 0;
    if (cudaGetDevice(&dev) == cudaSuccess && cudaDeviceGetAttribute(&sms, cudaDevAttrMultiProcessorCount, dev) == cudaSuccess) {
      if (sms > 0) resident = static_cast<long long>(blocks_per_sm) * sms;
    } else {
      (void)cudaGetLastError();
    }
  }
  const int grid = static_cast<int>(wanted < resident ? wanted : resident);
  fill_median_kernel<kSlots><<<grid > 0 ? grid : 1, dim3(32, kMedianRows), 0, stream>>>(a);
}

Status make_fill_args(PlaneGeometry g, const PixelLabD* level0, ImageView<const std::uint8_t> rgb,
                      const FillMedianTables* tables, int radius, float* filled, int* row_has, PixelLabD* dc,
                      FillArgs* a) {
  if (Status s = detail::check_geometry(g, "fill_median"); !s) return s;
  if (!level0) return detail::null_plane("fill_median", "level0");
  if (!tables) return detail::null_plane("fill_median", "tables");
  if (radius < 1 || radius > kFillMedianMaxRadius)
    return {StatusCode::kInvalidArgument, "fill_median: radius " + std::to_string(radius) + " is outside [1, " +
                                              std::to_string(kFillMedianMaxRadius) + "]"};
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
  a->radius = radius;
  a->filled = filled;
  a->row_has = row_has;
  a->dc = dc;
  return Status::ok();
}

}  // namespace

Status launch_fill_median(PlaneGeometry g, const PixelLabD* level0, ImageView<const std::uint8_t> rgb,
                          const FillMedianTables* tables, int radius, float* filled, int* row_has, PixelLabD* dc,
                          cudaStream_t stream) {
  FillArgs a;
  if (Status s = make_fill_args(g, level0, rgb, tables, radius, filled, row_has, dc, &a); !s) return s;
  fill_rows_kernel<<<g.height, kFillThreads, 0, stream>>>(a);
  DC_CUDA_LAUNCHED("fill_rows_kernel", stream);
  fill_empty_rows_kernel<<<g.height, kFillThreads, 0, stream>>>(a);
  DC_CUDA_LAUNCHED("fill_empty_rows_kernel", stream);
  // Slots a lane for each radius make_fill_args lets through, and the kernel each runs.
  static_assert(tap_slots(1) == 1 && tap_slots(2) == 1 && tap_slots(3) == 2 && tap_slots(4) == 3 &&
                    tap_slots(5) == 4 && tap_slots(6) == 6 && tap_slots(7) == 8 && tap_slots(8) == 10 &&
                    kFillMedianMaxRadius == 8,
                "a case below for each radius");
  switch (tap_slots(radius)) {
    case 1: launch_median<1>(a, stream); break;   // radius 1 (9 taps), 2 (25)
    case 2: launch_median<2>(a, stream); break;   // radius 3 (49)
    case 3: launch_median<3>(a, stream); break;   // radius 4 (81)
    case 4: launch_median<4>(a, stream); break;   // radius 5 (121)
    case 6: launch_median<6>(a, stream); break;   // radius 6 (169)
    case 8:                                       // radius 7 (225): the 10-slot kernel, 2 empty
    case 10: launch_median<10>(a, stream); break;  // radius 8 (289)
    default:
      return {StatusCode::kInternal, "fill_median: no kernel for " + std::to_string(tap_slots(radius)) +
                                         " slots a lane (radius " + std::to_string(radius) + ")"};
  }
  DC_CUDA_LAUNCHED("fill_median_kernel", stream);
  return Status::ok();
}

Status emulation::fill_median(PlaneGeometry g, const PixelLabD* level0, ImageView<const std::uint8_t> rgb,
                              const FillMedianTables* tables, float* filled, int* row_has, PixelLabD* dc) {
  FillArgs a;
  if (Status s = make_fill_args(g, level0, rgb, tables, tables ? tables->radius : 0, filled, row_has, dc, &a); !s)
    return s;
  // fill_rows_kernel, row by row: the nearest valid value to the left of each
  // pixel, then to the right, and fill_value (the kernel's scans, one loop each).
  for (int y = 0; y < g.height; ++y) {
    const PixelLabD* row = level0 + static_cast<std::ptrdiff_t>(y) * g.pitch;
    float* out = filled + static_cast<std::ptrdiff_t>(y) * g.pitch;
    float left = kNoValue;
    for (int x = 0; x < g.width; ++x) {
      if (px::is_valid_disparity(row[x].d)) left = row[x].d;
      out[x] = left;
    }
    row_has[y] = left != kNoValue ? 1 : 0;
    float right = kNoValue;
    for (int x = g.width - 1; x >= 0; --x) {
      const float d = row[x].d;
      if (px::is_valid_disparity(d)) right = d;
      out[x] = fill_value(d, out[x], right);
    }
  }
  // fill_empty_rows_kernel: sources are rows that had a valid pixel, never copied ones.
  for (int y = 0; y < g.height; ++y) {
    if (row_has[y]) continue;
    const int src = source_row(row_has, g.height, y);
    float* out = filled + static_cast<std::ptrdiff_t>(y) * g.pitch;
    for (int x = 0; x < g.width; ++x) out[x] = src >= 0 ? filled[static_cast<std::ptrdiff_t>(src) * g.pitch + x] : px::kMissing;
  }
  // fill_median_kernel.
  int off[kFillMedianMaxTaps];
  slot_taps<kFillMedianMaxTaps>(a, 0, 1, off);
  std::uint32_t bits[kFillMedianMaxTaps];
  std::int32_t wts[kFillMedianMaxTaps];
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x)
      dc[static_cast<std::ptrdiff_t>(y) * g.pitch + x].d = refined_at(a, x, y, off, bits, wts);
  return Status::ok();
}

}  // namespace depthcue::cuda
