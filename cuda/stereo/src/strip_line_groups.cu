// The strip passes, each warp owning G consecutive lines of its strip
// (strip_common.cuh explains the passes and the hand-over between strips).
#include "strip_common.cuh"

namespace depthcue::cuda::stereo::detail {
namespace {

// ---- The strip passes: line groups ----------------------------------------------
// The forward pass walks each strip top to bottom, the backward pass bottom to top
// (strip_common.cuh). Each warp owns G consecutive lines of its block's strip: a
// row's G pixels are updated by the warp, their three path vectors kept in
// registers from row to row (a line's V comes from the line before, D1 from two
// before, D2 from itself), so nothing but the two lines a warp's right neighbour
// needs goes through shared memory (one entry a warp and row, double-buffered, one
// __syncthreads a row); between blocks, the last two lines of each row go to the
// next strip through the global hand-over buffer (tagged words). A row is
// branch-free phases over the G lines, so that their G x 3 independent path steps
// interleave. Its inputs (the left census of the G pixels, the G + DPL - 1 right
// census words a lane's disparities reach, the H path costs raw, backward S_f) are
// loaded into registers one row ahead, after the hand-over loads: loads issued
// later are answered later, and the hand-over is what the row waits for first
// (docs/BENCHMARKS.md, "Line groups and a separate winner-takes-all"). G = 2 trades
// instructions for warps.
__host__ __device__ constexpr int group_lines(int dpl) { return dpl <= 2 ? 8 : (dpl == 4 ? 4 : 2); }

struct GroupLayout {
  std::size_t xbuf, p2tab, ticket, win, total;
  int win_entries;
};
__host__ __device__ inline GroupLayout group_layout(bool forward, int dpl, int warps, int g) {
  GroupLayout l{};
  const int dp = 32 * dpl;
  const std::size_t entry = static_cast<std::size_t>(entry_bytes(dpl));
  l.xbuf = 0;  // [row parity][warp]: an entry as in the global hand-over buffer
  l.p2tab = 2 * static_cast<std::size_t>(warps) * entry;
  l.ticket = l.p2tab + 256 * 2;
  l.win = l.ticket + 16;
  l.win_entries = g * warps + dp;
  l.total = l.win + (forward ? 0 : static_cast<std::size_t>(2 * l.win_entries) * 4);
  return l;
}

template <int DPL, bool EIGHT, bool FWD, bool H8, int G>
__global__ void __launch_bounds__(kGroupThreads, 1) group_kernel(SweepArgs a) {
  constexpr int DP = 32 * DPL, VB = DP * 2, NP = DPL / 2, HB = H8 ? 1 : 2;
  constexpr int R = G + DPL - 1;  // right census words a lane's disparities reach in a row
  constexpr int EB = entry_bytes(DPL);
  static_assert(G >= 2, "a warp must own the two lines its right neighbour reads");
  extern __shared__ __align__(16) unsigned char smem[];
  const int W = a.width, H = a.height, NW = static_cast<int>(blockDim.x >> 5), X = G * NW;
  const GroupLayout lay = group_layout(FWD, DPL, NW, G);
  std::uint16_t* p2tab = reinterpret_cast<std::uint16_t*>(smem + lay.p2tab);
  int* ticket = reinterpret_cast<int*>(smem + lay.ticket);
  std::uint32_t* win = reinterpret_cast<std::uint32_t*>(smem + lay.win);
  const int WN = lay.win_entries;

  const int warp = threadIdx.x >> 5, lane = threadIdx.x & 31;
  const int b = begin_strip<FWD>(a, ticket, p2tab, win, 2 * WN);
  const int s0 = b * X;
  int v0, v1;
  strip_rows<EIGHT>(s0, X, W, H, &v0, &v1);
  const int g0 = s0 + warp * G;  // the warp's first line
  const bool publish = EIGHT && warp == NW - 1 && b + 1 < a.strips;
  const bool from_global = EIGHT && warp == 0 && b > 0;
  const std::uint32_t pat = tag_pattern(a.tag_base);
  const int D = a.ndisp, dmin = a.dmin, k0 = lane * DPL;
  const Vec<DPL> mask = pad_mask<DPL>(k0, D);
  const std::uint32_t p1x2 = static_cast<std::uint32_t>(a.p1) * 0x10001u;
  const int step = FWD ? 1 : -1;
  const unsigned char* hp = a.hpath[FWD ? 0 : 1];
  const std::size_t GEB = static_cast<std::size_t>(a.entry_bytes);
  const bool adaptive = a.adaptive != 0;
  // Backward: add S_f, unless the passes run concurrently (a.sum null: the
  // backward pass stores its own direction's sum S_b and wta.cu adds the two).
  const bool add_sf = !FWD && a.sum != nullptr;
  // Add the direction's H path (not when the horizontal paths run beside the
  // strips: wta.cu adds them).
  const bool add_h = a.add_h != 0;

  // The u of the warp's line i in row vr (valid: 0 <= u < W).
  auto u_of = [&](int i, int vr) { return EIGHT ? g0 + i - vr : g0 + i; };
  struct Inputs {
    std::uint64_t cl[G];
    std::uint64_t cr[R];  // forward: xr = x(line 0) - dmin - k0 - (DPL - 1) + r; backward: x(line 0) - dmin - k0 - r
    HRaw<DPL, H8> h[G];  // unpacked when used
    Vec<DPL> sf[G];  // backward only
  };
  // Row vr's inputs; pixels outside the image read a clamped (valid) address and
  // are never used.
  auto load_inputs = [&](int vr, Inputs& in) {
    const int y = FWD ? vr : H - 1 - vr;
    const std::size_t row = static_cast<std::size_t>(y) * W;
#pragma unroll
    for (int i = 0; i < G; ++i) {
      const int uc = min(max(u_of(i, vr), 0), W - 1);
      const std::size_t pix = row + static_cast<std::size_t>(FWD ? uc : W - 1 - uc);
      in.cl[i] = a.census_left[pix];
      if (add_h) load_h_raw<DPL, H8>(hp + (pix * DP + k0) * HB, in.h[i]);
      if constexpr (!FWD) {
        if (add_sf) load_vec<DPL>(a.sum + pix * DP + k0, in.sf[i]);
      }
    }
    const int x0 = FWD ? u_of(0, vr) : W - 1 - u_of(0, vr);
#pragma unroll
    for (int r = 0; r < R; ++r) {
      const int xr = FWD ? x0 - dmin - k0 - (DPL - 1) + r : x0 - dmin - k0 - r;
      in.cr[r] = a.census_right[row + static_cast<std::size_t>(min(max(xr, 0), W - 1))];
    }
  };

  // The path vectors of the row above, line by line, and their minima.
  Vec<DPL> sV[G], sD1[G], sD2[G];
  std::uint32_t mV[G], mD1[G], mD2[G];
#pragma unroll
  for (int i = 0; i < G; ++i) {
#pragma unroll
    for (int q = 0; q < NP; ++q) sV[i].w[q] = sD1[i].w[q] = sD2[i].w[q] = 0u;
    mV[i] = mD1[i] = mD2[i] = 0u;
  }
  Inputs nxt;
  if (v0 <= v1) load_inputs(v0, nxt);

  const bool fused = !FWD && a.total == nullptr;  // backward: winner-takes-all here
  for (int v = v0; v <= v1; ++v) {
    const bool has_pred = v > 0;
    const int y = FWD ? v : H - 1 - v;
    const int u0 = u_of(0, v);
    // The lines left of the warp in the row above: D1 of line g0 - 2 (xA), V and
    // D1 of line g0 - 1 (xV, xB). From the warp to the left through shared
    // memory, or, for warp 0, from the strip to the left through the hand-over
    // buffer: loaded now, checked when lines 1 and 0 need them.
    Vec<DPL> xA{}, xV{}, xB{};
    std::uint32_t xmA = 0, xmV = 0, xmB = 0;
    const unsigned char* gin = a.handoff + (static_cast<std::size_t>(b) * H + (v - 1)) * GEB;
    const bool needA = EIGHT && has_pred && u0 >= 1 && u0 < W;  // line 0 valid, u > 0
    const bool needV = EIGHT && has_pred && u0 >= 0 && u0 < W;  // line 0 valid
    const bool needB = EIGHT && has_pred && u0 >= 0 && u0 + 1 < W;  // line 1 valid, u > 0
    Vec<DPL> eA{}, eV{}, eB{};
    std::uint32_t emA = 0, emV = 0, emB = 0;
    if (from_global && (needA || needV || needB)) {
      ld_vol_raw<DPL>(gin + k0 * 2, eA);
      ld_vol_raw<DPL>(gin + VB + k0 * 2, eV);
      ld_vol_raw<DPL>(gin + 2 * VB + k0 * 2, eB);
      emA = ld_vol_g32(gin + 3 * VB);
      emV = ld_vol_g32(gin + 3 * VB + 4);
      emB = ld_vol_g32(gin + 3 * VB + 8);
    }
    // The next row's inputs after the hand-over loads, which are needed first.
    const Inputs in = nxt;
    if (v + 1 <= v1) load_inputs(v + 1, nxt);
    if (fused && v > v0) flush_window<EIGHT>(a, win + ((v - 1) & 1) * WN, v - 1, s0, X, DP);
    auto fetch_left = [&]() {
      if constexpr (EIGHT) {
        if (!has_pred) return;
        if (warp > 0) {
          const unsigned char* e = smem + lay.xbuf + (static_cast<std::size_t>((v - 1) & 1) * NW + (warp - 1)) * EB;
          load_vec<DPL>(e + k0 * 2, xA);
          load_vec<DPL>(e + VB + k0 * 2, xV);
          load_vec<DPL>(e + 2 * VB + k0 * 2, xB);
          const uint4 m = *reinterpret_cast<const uint4*>(e + 3 * VB);
          xmA = m.x;
          xmV = m.y;
          xmB = m.z;
        } else if (from_global) {
          if (needA && !take_early<DPL>(eA, emA, pat, xA, &xmA)) poll_vec<DPL>(gin, gin + 3 * VB, k0, pat, xA, &xmA);
          if (needV && !take_early<DPL>(eV, emV, pat, xV, &xmV))
            poll_vec<DPL>(gin + VB, gin + 3 * VB + 4, k0, pat, xV, &xmV);
          if (needB && !take_early<DPL>(eB, emB, pat, xB, &xmB))
            poll_vec<DPL>(gin + 2 * VB, gin + 3 * VB + 8, k0, pat, xB, &xmB);
        }
      }
    };

    // The row in phases over all G lines, without branches, so that the lines'
    // independent chains interleave: costs (and P2), the path steps from the old
    // vectors into new ones, the outputs (stores predicated on the line being
    // inside the image), then the new vectors replace the old. A line outside the
    // image computes on clamped data and is never read as a predecessor.
    bool ok[G];
    int xs[G];
    std::size_t pixs[G];
    Vec<DPL> C[G];
    std::uint32_t p2v[G], p2d1[G], p2d2[G];
#pragma unroll
    for (int i = 0; i < G; ++i) {
      const int u = u0 + i;
      ok[i] = static_cast<unsigned>(u) < static_cast<unsigned>(W);
      const int uc = min(max(u, 0), W - 1);
      const int x = FWD ? uc : W - 1 - uc;
      xs[i] = x;
      pixs[i] = static_cast<std::size_t>(y) * W + x;
#pragma unroll
      for (int q = 0; q < NP; ++q) {
        std::uint32_t c2[2];
#pragma unroll
        for (int h = 0; h < 2; ++h) {
          const int j = 2 * q + h;
          const int xr = x - dmin - (k0 + j);
          const int r = FWD ? i - j + DPL - 1 : i + j;
          const bool inside = static_cast<unsigned>(xr) < static_cast<unsigned>(W);
          c2[h] = static_cast<std::uint32_t>(sgm::matching_cost(in.cl[i], in.cr[r], inside, a.max_cost));
        }
        C[i].w[q] = c2[0] | (c2[1] << 16);
      }
      p2v[i] = p2d1[i] = p2d2[i] = static_cast<std::uint32_t>(a.p2);
    }
    if (adaptive && has_pred) {
      const std::size_t prow = static_cast<std::size_t>(y - step) * W;
#pragma unroll
      for (int i = 0; i < G; ++i) {
        const int x = xs[i];
        const int ip = a.grey[pixs[i]];
        auto tab = [&](int g) { return static_cast<std::uint32_t>(p2tab[ip > g ? ip - g : g - ip]); };
        p2v[i] = tab(a.grey[prow + x]);
        if constexpr (EIGHT) {
          p2d1[i] = tab(a.grey[prow + min(max(x - step, 0), W - 1)]);
          p2d2[i] = tab(a.grey[prow + min(max(x + step, 0), W - 1)]);
        }
      }
    }
    fetch_left();
    Vec<DPL> nV[G], nD1[G], nD2[G];
    std::uint32_t nmV[G], nmD1[G], nmD2[G];
#pragma unroll
    for (int i = 0; i < G; ++i) {
      const int u = u0 + i;
      if constexpr (EIGHT) {
        const int iv = i >= 1 ? i - 1 : 0, id1 = i >= 2 ? i - 2 : 0;  // in range when used
        const Vec<DPL>& Pv = i >= 1 ? sV[iv] : xV;
        const std::uint32_t pmv = i >= 1 ? mV[iv] : xmV;
        const Vec<DPL>& Pd1 = i >= 2 ? sD1[id1] : (i == 1 ? xB : xA);
        const std::uint32_t pmd1 = i >= 2 ? mD1[id1] : (i == 1 ? xmB : xmA);
        path_step<DPL>(Pv, pmv, has_pred, C[i], p1x2, p2v[i], mask, lane, nV[i], &nmV[i]);
        path_step<DPL>(Pd1, pmd1, has_pred && u > 0, C[i], p1x2, p2d1[i], mask, lane, nD1[i], &nmD1[i]);
        path_step<DPL>(sD2[i], mD2[i], has_pred && u + 1 < W, C[i], p1x2, p2d2[i], mask, lane, nD2[i], &nmD2[i]);
      } else {
        path_step<DPL>(sV[i], mV[i], has_pred, C[i], p1x2, p2v[i], mask, lane, nV[i], &nmV[i]);
      }
    }
    // The two last lines for the warp to the right, or for the next strip, as soon
    // as they are known (the next strip waits for them).
    if constexpr (EIGHT) {
      if (warp < NW - 1) {
        unsigned char* e = smem + lay.xbuf + (static_cast<std::size_t>(v & 1) * NW + warp) * EB;
        store_vec<DPL>(e + k0 * 2, nD1[G - 2]);
        store_vec<DPL>(e + VB + k0 * 2, nV[G - 1]);
        store_vec<DPL>(e + 2 * VB + k0 * 2, nD1[G - 1]);
        if (lane == 0) *reinterpret_cast<uint4*>(e + 3 * VB) = make_uint4(nmD1[G - 2], nmV[G - 1], nmD1[G - 1], 0u);
      } else if (publish && v + 1 < H) {
        unsigned char* g = a.handoff + (static_cast<std::size_t>(b + 1) * H + v) * GEB;
        if (static_cast<unsigned>(u0 + G - 2) < static_cast<unsigned>(W)) {
          st_vol_vec_global<DPL>(g + k0 * 2, nD1[G - 2], pat);
          if (lane == 0) st_vol_g32(g + 3 * VB, nmD1[G - 2] | pat);
        }
        if (static_cast<unsigned>(u0 + G - 1) < static_cast<unsigned>(W)) {
          st_vol_vec_global<DPL>(g + VB + k0 * 2, nV[G - 1], pat);
          st_vol_vec_global<DPL>(g + 2 * VB + k0 * 2, nD1[G - 1], pat);
          if (lane == 0) {
            st_vol_g32(g + 3 * VB + 4, nmV[G - 1] | pat);
            st_vol_g32(g + 3 * VB + 8, nmD1[G - 1] | pat);
          }
        }
      }
    }
#pragma unroll
    for (int i = 0; i < G; ++i) {
      // The sum of this direction's paths (each half <= 5 * 4095: no carry).
      Vec<DPL> T;
      if (add_h) {
        unpack_h<DPL, H8>(in.h[i], T);
      } else {
#pragma unroll
        for (int q = 0; q < NP; ++q) T.w[q] = 0u;
      }
#pragma unroll
      for (int q = 0; q < NP; ++q) {
        T.w[q] += nV[i].w[q];
        if constexpr (EIGHT) T.w[q] += nD1[i].w[q] + nD2[i].w[q];
        if constexpr (!FWD) {
          if (add_sf) T.w[q] += in.sf[i].w[q];
        }
      }
      if constexpr (FWD) {
        if (ok[i]) store_vec<DPL>(a.sum + pixs[i] * DP + k0, T);
      } else {
        if (a.total) {
          if (ok[i]) store_vec<DPL>(a.total + pixs[i] * DP + k0, T);
        } else {
          if (ok[i] && a.sum_dump) store_vec<DPL>(a.sum_dump + pixs[i] * DP + k0, T);
          const Wta r = wta_of<DPL>(a, T, k0);
          if (ok[i] && lane == 0) {
            a.raw_conf[pixs[i]] = r.conf;
            a.best[pixs[i]] = r.best;
            a.raw_disp[pixs[i]] = r.disp;
          }
          right_keys<DPL>(a, T, k0, xs[i], ok[i], win + (v & 1) * WN, (X - 1 - (warp * G + i)) + (DP - 1));
        }
      }
    }
#pragma unroll
    for (int i = 0; i < G; ++i) {
      sV[i] = nV[i];
      mV[i] = nmV[i];
      if constexpr (EIGHT) {
        sD1[i] = nD1[i];
        mD1[i] = nmD1[i];
        sD2[i] = nD2[i];
        mD2[i] = nmD2[i];
      }
    }
    __syncthreads();
  }
  if (fused && v1 >= v0) flush_window<EIGHT>(a, win + (v1 & 1) * WN, v1, s0, X, DP);
}

// The line-group kernels are built for G = group_lines(DPL) and G = 2.
template <int DPL, bool EIGHT, bool FWD, bool H8>
cudaError_t launch_g(const SweepArgs& a, std::size_t smem, cudaStream_t stream) {
  constexpr int G0 = group_lines(DPL);
  if (a.group_lines == G0) {
    group_kernel<DPL, EIGHT, FWD, H8, G0><<<a.strips, a.strip_warps * 32, smem, stream>>>(a);
  } else if (a.group_lines == 2) {
    group_kernel<DPL, EIGHT, FWD, H8, 2><<<a.strips, a.strip_warps * 32, smem, stream>>>(a);
  } else {
    return cudaErrorInvalidValue;
  }
  return cudaGetLastError();
}
template <int DPL, bool EIGHT, bool FWD, bool H8>
cudaError_t set_limit_g(std::size_t smem) {
  constexpr int G0 = group_lines(DPL);
  cudaError_t e = raise_limit(group_kernel<DPL, EIGHT, FWD, H8, G0>, smem);
  if (e == cudaSuccess && G0 != 2) e = raise_limit(group_kernel<DPL, EIGHT, FWD, H8, 2>, smem);
  return e;
}

}  // namespace

int sweep_entry_bytes(int dpl) { return entry_bytes(dpl); }

int group_lines_for(int dpl) { return group_lines(dpl); }

int group_max_warps() { return kGroupThreads / 32; }

std::size_t group_smem_bytes(bool forward, int dpl, int warps, int g) {
  return group_layout(forward, dpl, warps, g).total;
}

cudaError_t group_strips_set_smem_limit(bool forward, int dpl, bool eight, bool h8, std::size_t bytes) {
#define DC_CALL(D) DC_STRIP(D, set_limit_g, bytes)
  DC_DPL_CASES(DC_CALL)
#undef DC_CALL
}

cudaError_t launch_group_strips(bool forward, int dpl, bool eight, bool h8, const SweepArgs& a, std::size_t smem,
                                cudaStream_t stream) {
#define DC_CALL(D) DC_STRIP(D, launch_g, a, smem, stream)
  DC_DPL_CASES(DC_CALL)
#undef DC_CALL
}

}  // namespace depthcue::cuda::stereo::detail

#undef DC_STRIP
#undef DC_DPL_CASES
