// Private: what the aggregation kernels share (the strip kernels and
// horizontal paths, lines.cu's path lines): a lane's vector of DPL path costs as
// packed 16-bit pairs, its loads and stores (8-bit path volumes included), and
// one path step with Hopper's DPX instructions (emulated on earlier GPUs).
#pragma once

#include <cstdint>

namespace depthcue::cuda::stereo::detail {
namespace {

constexpr unsigned kFull = 0xFFFFFFFFu;
// Padded disparity lanes and the missing neighbours at the range's ends: larger
// than any path cost (<= 62 + 4000) and only 12 bits, so a transferred word keeps
// its tag bits free; eight of them still fit 16 bits.
constexpr std::uint32_t kPad2 = 0x0FFF0FFFu;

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

// The lane's DPL path costs of one H path, stored as bytes (each value < 256 when
// the 8-bit volume is chosen) or as the 16-bit pairs themselves.
template <int DPL, bool H8>
__device__ __forceinline__ void store_h(void* p, const Vec<DPL>& v) {
  if constexpr (!H8) {
    store_vec<DPL>(p, v);
  } else if constexpr (DPL == 2) {
    *static_cast<std::uint16_t*>(p) = static_cast<std::uint16_t>(__byte_perm(v.w[0], 0u, 0x0020));
  } else {
    std::uint32_t b[DPL / 4];
#pragma unroll
    for (int i = 0; i < DPL / 4; ++i) b[i] = __byte_perm(v.w[2 * i], v.w[2 * i + 1], 0x6420);
    if constexpr (DPL == 4) {
      *static_cast<std::uint32_t*>(p) = b[0];
    } else if constexpr (DPL == 8) {
      *static_cast<uint2*>(p) = make_uint2(b[0], b[1]);
    } else {
      *static_cast<uint4*>(p) = make_uint4(b[0], b[1], b[2], b[3]);
    }
  }
}
// One path step for the lane's DPL disparities (docs/STEREO.md):
//   L(k) = C(k) + min(P(k), P(k-1) + P1, P(k+1) + P1, m + P2) - m
// where P is the predecessor's vector and m its minimum; with no predecessor
// (valid == false) P = 0 and m = 0, which gives L = C. Indices >= n are set to
// kPad. Returns the warp-wide minimum of the new vector in *out_min.
// DPX = false: the same step from plain packed 16-bit minimum and addition
// (__vminu2, 32-bit add; no carry crosses a half, every value < 2^16), the
// formulation without Hopper's instructions, so that both can be measured on one
// card; the result is the same.
template <int DPL, bool DPX = true>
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
    std::uint32_t t;
    if constexpr (DPX)
      t = __vimin3_u16x2(P[i], __viaddmin_u16x2(qm, p1x2, mp2), qp + p1x2);
    else
      t = __vminu2(__vminu2(P[i], __vminu2(qm + p1x2, mp2)), qp + p1x2);
    // t >= m in each half and the result < 2^16: plain 32-bit arithmetic is exact.
    std::uint32_t L = t + cost.w[i] - m2;
    L = (L & ~mask.w[i]) | (kPad2 & mask.w[i]);
    out.w[i] = L;
    mn = __vminu2(mn, L);
  }
  const std::uint32_t lo = mn & 0xFFFFu, hi = mn >> 16;
  *out_min = __reduce_min_sync(kFull, lo < hi ? lo : hi);
}

// The same step on four 8-bit costs a word (DPL >= 4; word i holds disparities
// k0 + 4i .. k0 + 4i + 3, byte j the j-th): exact wherever every path cost fits a
// byte, i.e. census length + P2 <= 255 (h_fits_8_bits). Then P(k) <= 255 and
// m + P2 <= 255 (m, the predecessor's minimum, is at most the census length), so
// a neighbour's P(k +- 1) + P1 that saturates at 255 is never below the minimum
// of the other two terms, and the minimum t is what 16 bits give; t >= m in every
// byte and t - m + C <= P2 + census length, so neither the subtraction nor the
// addition crosses a byte. Padded disparities and the missing neighbours are 0xFF.
// Half the words of the 16-bit step, and no DPX instruction (Hopper has none for
// bytes).
template <int DPL>
struct Vec8 {
  std::uint32_t w[DPL / 4];
};

template <int DPL>
__device__ __forceinline__ void path_step_u8(const Vec8<DPL>& prev, std::uint32_t prev_min, bool valid,
                                             const Vec8<DPL>& cost, std::uint32_t p1x4, std::uint32_t p2,
                                             const Vec8<DPL>& mask, int lane, Vec8<DPL>& out,
                                             std::uint32_t* out_min) {
  static_assert(DPL >= 4 && DPL % 4 == 0, "four disparities a word");
  constexpr int NW = DPL / 4;
  std::uint32_t P[NW];
#pragma unroll
  for (int i = 0; i < NW; ++i) P[i] = valid ? prev.w[i] : 0u;
  const std::uint32_t m = valid ? prev_min : 0u;
  std::uint32_t left = __shfl_up_sync(kFull, P[NW - 1], 1);
  std::uint32_t right = __shfl_down_sync(kFull, P[0], 1);
  if (lane == 0) left = 0xFFFFFFFFu;
  if (lane == 31) right = 0xFFFFFFFFu;
  const std::uint32_t mp2 = (m + p2) * 0x01010101u;
  const std::uint32_t m4 = m * 0x01010101u;
  std::uint32_t mn = 0xFFFFFFFFu;
#pragma unroll
  for (int i = 0; i < NW; ++i) {
    const std::uint32_t lo = i == 0 ? left : P[i - 1];
    const std::uint32_t hi = i == NW - 1 ? right : P[i + 1];
    const std::uint32_t qm = __byte_perm(lo, P[i], 0x6543);  // P(k - 1) for the word's four k
    const std::uint32_t qp = __byte_perm(P[i], hi, 0x4321);  // P(k + 1)
    const std::uint32_t t =
        __vminu4(__vminu4(P[i], mp2), __vminu4(__vaddus4(qm, p1x4), __vaddus4(qp, p1x4)));
    std::uint32_t L = t - m4 + cost.w[i];
    L |= mask.w[i];
    out.w[i] = L;
    mn = __vminu4(mn, L);
  }
  mn = __vminu4(mn, mn >> 16);
  mn = __vminu4(mn, mn >> 8);
  *out_min = __reduce_min_sync(kFull, mn & 0xFFu);
}

template <int DPL>
__device__ __forceinline__ Vec8<DPL> pad_mask8(int k0, int D) {
  Vec8<DPL> mask;
#pragma unroll
  for (int i = 0; i < DPL / 4; ++i) {
    std::uint32_t v = 0;
#pragma unroll
    for (int j = 0; j < 4; ++j) v |= (k0 + 4 * i + j >= D ? 0xFFu : 0u) << (8 * j);
    mask.w[i] = v;
  }
  return mask;
}

template <int DPL>
__device__ __forceinline__ Vec<DPL> pad_mask(int k0, int D) {
  Vec<DPL> mask;
#pragma unroll
  for (int i = 0; i < DPL / 2; ++i)
    mask.w[i] = (k0 + 2 * i >= D ? 0xFFFFu : 0u) | (k0 + 2 * i + 1 >= D ? 0xFFFF0000u : 0u);
  return mask;
}

}  // namespace
}  // namespace depthcue::cuda::stereo::detail
