// The strip passes with one warp per pixel of a strip row (SweepKernel::kPixelWarps;
// strip_common.cuh explains the passes and the hand-over between strips).
#include "strip_common.cuh"

namespace depthcue::cuda::stereo::detail {
namespace {

// ---- 2./3. The strips ------------------------------------------------------------
// Shared memory of a strip block (host and device compute it alike): two row
// buffers of X + 2 slots (slot q holds line s = s0 + q - 2: V, D1, D2 and their
// minima; slots 0 and 1, the left strip's lines, come through the global buffer
// instead), the P2 table, the ticket, (backward) two right-view windows, and the
// prefetch buffers: what a strip row reads from global memory that does not
// depend on the row above (the H path costs, S_f, the census of both views),
// fetched with cp.async two rows ahead (three buffers), so the row's critical
// path has no global load in it.
struct StripLayout {
  std::size_t slot, buf, p2tab, ticket, win, pf, pf_sf, pf_cl, pf_cr, pf_bytes, total;
  int win_entries;
};
__host__ __device__ inline StripLayout strip_layout(bool forward, int dpl, int strip, int hbytes) {
  StripLayout l{};
  const int dp = 32 * dpl;
  auto a16 = [](std::size_t v) { return (v + 15) / 16 * 16; };
  l.slot = static_cast<std::size_t>(entry_bytes(dpl));
  l.buf = static_cast<std::size_t>(strip + 2) * l.slot;
  l.p2tab = 2 * l.buf;
  l.ticket = l.p2tab + 256 * 2;
  l.win = l.ticket + 16;
  l.win_entries = strip + dp;
  l.pf = a16(l.win + (forward ? 0 : static_cast<std::size_t>(2 * l.win_entries) * 4));
  l.pf_sf = static_cast<std::size_t>(strip) * dp * hbytes;
  l.pf_cl = l.pf_sf + (forward ? 0 : static_cast<std::size_t>(strip) * dp * 2);
  l.pf_cr = a16(l.pf_cl + static_cast<std::size_t>(strip) * 8);
  l.pf_bytes = a16(l.pf_cr + static_cast<std::size_t>(strip + dp) * 8);
  l.total = l.pf + kPrefetchRows * l.pf_bytes;
  return l;
}

template <int DPL, bool EIGHT, bool FWD, bool H8>
__global__ void __launch_bounds__(kStripThreads) strip_kernel(SweepArgs a) {
  constexpr int DP = 32 * DPL, VB = DP * 2, NP = DPL / 2, HB = H8 ? 1 : 2;
  extern __shared__ __align__(16) unsigned char smem[];
  const int X = a.strip, W = a.width, H = a.height, NW = static_cast<int>(blockDim.x >> 5);
  const StripLayout lay = strip_layout(FWD, DPL, X, HB);
  const int SB = static_cast<int>(lay.slot);
  std::uint16_t* p2tab = reinterpret_cast<std::uint16_t*>(smem + lay.p2tab);
  int* ticket = reinterpret_cast<int*>(smem + lay.ticket);
  std::uint32_t* win = reinterpret_cast<std::uint32_t*>(smem + lay.win);
  const int WN = lay.win_entries;

  const int warp = threadIdx.x >> 5, lane = threadIdx.x & 31;
  const int b = begin_strip<FWD>(a, ticket, p2tab, win, 2 * WN);
  const int s0 = b * X;
  int v0, v1;
  strip_rows<EIGHT>(s0, X, W, H, &v0, &v1);
  const bool publish = EIGHT && b + 1 < a.strips;
  const std::uint32_t pat = tag_pattern(a.tag_base);
  const int D = a.ndisp, dmin = a.dmin, k0 = lane * DPL;
  const Vec<DPL> mask = pad_mask<DPL>(k0, D);
  const std::uint32_t p1x2 = static_cast<std::uint32_t>(a.p1) * 0x10001u;
  const int step = FWD ? 1 : -1;
  const unsigned char* hp = a.hpath[FWD ? 0 : 1];
  const std::size_t EB = static_cast<std::size_t>(a.entry_bytes);

  // Backward: row vr's right-view window to the global keys, and reset it.
  auto flush = [&](int vr) { flush_window<EIGHT>(a, win + (vr & 1) * WN, vr, s0, X, DP); };


  // The strip row's pixel j in row vr: its x (j ascending is x ascending forward,
  // descending backward), the valid j (0 <= u < W), and the first right-census
  // index any of its disparities reaches.
  auto x_of = [&](int j, int vr) {
    const int u = EIGHT ? s0 + j - vr : s0 + j;
    return FWD ? u : W - 1 - u;
  };
  auto cr_base = [&](int vr) { return x_of(FWD ? 0 : X - 1, vr) - dmin - (DP - 1); };
  const bool prefetch = a.prefetch != 0;
  // Issues row vr's loads as one cp.async group (an empty group past the last row,
  // so that "all but the newest group complete" always means row v+1 is in).
  auto issue = [&](int vr) {
    if (vr > v1) {
      __pipeline_commit();
      return;
    }
    unsigned char* p = smem + lay.pf + static_cast<std::size_t>(vr % kPrefetchRows) * lay.pf_bytes;
    const int off = EIGHT ? vr - s0 : -s0;  // u = j - off
    const int jlo = max(0, off), jhi = min(X - 1, W - 1 + off);
    const int y = FWD ? vr : H - 1 - vr;
    const std::size_t row = static_cast<std::size_t>(y) * W;
    constexpr int HC = DP * HB / 16, SC = DP * 2 / 16;
    const int n = jhi - jlo + 1;
    for (int i = threadIdx.x; i < n * HC; i += blockDim.x) {
      const int j = jlo + i / HC, c = i % HC;
      __pipeline_memcpy_async(p + static_cast<std::size_t>(j) * DP * HB + 16 * c,
                              hp + (row + x_of(j, vr)) * DP * HB + 16 * c, 16);
    }
    if constexpr (!FWD) {
      for (int i = threadIdx.x; i < n * SC; i += blockDim.x) {
        const int j = jlo + i / SC, c = i % SC;
        __pipeline_memcpy_async(p + lay.pf_sf + static_cast<std::size_t>(j) * DP * 2 + 16 * c,
                                reinterpret_cast<const unsigned char*>(a.sum + (row + x_of(j, vr)) * DP) + 16 * c, 16);
      }
    }
    for (int i = threadIdx.x; i < n; i += blockDim.x)
      __pipeline_memcpy_async(p + lay.pf_cl + static_cast<std::size_t>(jlo + i) * 8,
                              a.census_left + row + x_of(jlo + i, vr), 8);
    const int cb = cr_base(vr);
    const int rlo = max(cb, 0), rhi = min(cb + X + DP - 2, W - 1);
    for (int xr = rlo + static_cast<int>(threadIdx.x); xr <= rhi; xr += blockDim.x)
      __pipeline_memcpy_async(p + lay.pf_cr + static_cast<std::size_t>(xr - cb) * 8, a.census_right + row + xr, 8);
    __pipeline_commit();
  };
  if (prefetch) {
    issue(v0);
    issue(v0 + 1);
    __pipeline_wait_prior(1);
    __syncthreads();
  }
  // The hand-over entry of the next row, loaded early by the warps of lines 0 and
  // 1 (right after their pixel, so the load's round trip overlaps the rest of the
  // row); checked for its tags when used, polled again if it was not complete.
  Vec<DPL> eV{}, eD0{}, eD1{};
  std::uint32_t emV = 0, emD0 = 0, emD1 = 0;
  int early0 = -1, early1 = -1;  // the row each early load was for

  for (int v = v0; v <= v1; ++v) {
    if (prefetch) issue(v + 2);
    const unsigned char* pfr = smem + lay.pf + static_cast<std::size_t>(v % kPrefetchRows) * lay.pf_bytes;
    const int cb = cr_base(v);
    const unsigned char* prev = smem + static_cast<std::size_t>((v - 1) & 1) * lay.buf;
    unsigned char* cur = smem + static_cast<std::size_t>(v & 1) * lay.buf;
    if constexpr (!FWD) {
      if (v > v0) flush(v - 1);
    }
    const bool has_pred = v > 0;
    const int y = FWD ? v : H - 1 - v;
    for (int j = warp; j < X; j += NW) {
      const int s = s0 + j;
      const int u = EIGHT ? s - v : s;
      if (u < 0 || u >= W) continue;  // warp-uniform
      const int x = FWD ? u : W - 1 - u;
      const std::size_t pix = static_cast<std::size_t>(y) * W + x;
      // What does not depend on the row above first.
      Vec<DPL> Hv, Sf{}, C;
      if (prefetch) {
        load_h<DPL, H8>(pfr + (j * DP + k0) * HB, Hv);
        if constexpr (!FWD) load_vec<DPL>(pfr + lay.pf_sf + (j * DP + k0) * 2, Sf);
        const std::uint64_t cl = *reinterpret_cast<const std::uint64_t*>(pfr + lay.pf_cl + j * 8);
        const std::uint64_t* crs = reinterpret_cast<const std::uint64_t*>(pfr + lay.pf_cr);
#pragma unroll
        for (int i = 0; i < NP; ++i) {
          std::uint32_t c2[2];
#pragma unroll
          for (int h = 0; h < 2; ++h) {
            const int xr = x - dmin - (k0 + 2 * i + h);
            const bool inside = static_cast<unsigned>(xr) < static_cast<unsigned>(W);
            c2[h] = static_cast<std::uint32_t>(sgm::matching_cost(cl, inside ? crs[xr - cb] : 0ull, inside, a.max_cost));
          }
          C.w[i] = c2[0] | (c2[1] << 16);
        }
      } else {
        load_h<DPL, H8>(hp + (pix * DP + k0) * HB, Hv);
        if constexpr (!FWD) load_vec<DPL>(a.sum + pix * DP + k0, Sf);
        C = pixel_costs<DPL>(a, x, y, k0);
      }
      std::uint32_t p2v = a.p2, p2d1 = a.p2, p2d2 = a.p2;
      if (a.adaptive && has_pred) {
        const int ip = a.grey[pix];
        auto tab = [&](int q) { return static_cast<std::uint32_t>(p2tab[ip > q ? ip - q : q - ip]); };
        const std::size_t prow = static_cast<std::size_t>(y - step) * W;
        p2v = tab(a.grey[prow + x]);
        if (u > 0) p2d1 = tab(a.grey[prow + static_cast<std::size_t>(x - step)]);
        if (u + 1 < W) p2d2 = tab(a.grey[prow + static_cast<std::size_t>(x + step)]);
      }
      // The row above: own slots from shared memory, the left strip's lines from
      // the global buffer (entry (b, v-1): D1 of line s0-2, V and D1 of s0-1).
      Vec<DPL> Pv{}, Pd1{}, Pd2{};
      std::uint32_t pmv = 0, pmd1 = 0, pmd2 = 0;
      const bool vd1 = EIGHT && has_pred && u > 0, vd2 = EIGHT && has_pred && u + 1 < W;
      if (has_pred) {
        const unsigned char* gin = a.handoff + (static_cast<std::size_t>(b) * H + (v - 1)) * EB;
        const int qv = EIGHT ? j + 1 : j + 2;
        if (qv >= 2) {
          load_vec<DPL>(prev + qv * SB + k0 * 2, Pv);
          pmv = *reinterpret_cast<const std::uint32_t*>(prev + qv * SB + 3 * VB);
        } else if (!(early0 == v && take_early<DPL>(eV, emV, pat, Pv, &pmv))) {
          poll_vec<DPL>(gin + VB, gin + 3 * VB + 4, k0, pat, Pv, &pmv);
        }
        if constexpr (EIGHT) {
          if (vd1) {
            if (j >= 2) {
              load_vec<DPL>(prev + j * SB + VB + k0 * 2, Pd1);
              pmd1 = *reinterpret_cast<const std::uint32_t*>(prev + j * SB + 3 * VB + 4);
            } else if (j == 0) {
              if (!(early0 == v && take_early<DPL>(eD0, emD0, pat, Pd1, &pmd1)))
                poll_vec<DPL>(gin, gin + 3 * VB, k0, pat, Pd1, &pmd1);
            } else {
              if (!(early1 == v && take_early<DPL>(eD1, emD1, pat, Pd1, &pmd1)))
                poll_vec<DPL>(gin + 2 * VB, gin + 3 * VB + 8, k0, pat, Pd1, &pmd1);
            }
          }
          if (vd2) {
            load_vec<DPL>(prev + (j + 2) * SB + 2 * VB + k0 * 2, Pd2);
            pmd2 = *reinterpret_cast<const std::uint32_t*>(prev + (j + 2) * SB + 3 * VB + 8);
          }
        }
      }
      Vec<DPL> Lv, Ld1{}, Ld2{};
      std::uint32_t mv, md1 = 0, md2 = 0;
      path_step<DPL>(Pv, pmv, has_pred, C, p1x2, p2v, mask, lane, Lv, &mv);
      if constexpr (EIGHT) {
        path_step<DPL>(Pd1, pmd1, vd1, C, p1x2, p2d1, mask, lane, Ld1, &md1);
        path_step<DPL>(Pd2, pmd2, vd2, C, p1x2, p2d2, mask, lane, Ld2, &md2);
      }
      // This row's slot, for the row below.
      unsigned char* e = cur + (j + 2) * SB;
      store_vec<DPL>(e + k0 * 2, Lv);
      if constexpr (EIGHT) {
        store_vec<DPL>(e + VB + k0 * 2, Ld1);
        store_vec<DPL>(e + 2 * VB + k0 * 2, Ld2);
      }
      if (lane == 0) *reinterpret_cast<uint4*>(e + 3 * VB) = make_uint4(mv, md1, md2, 0u);
      // Lines 0 and 1: load the next row's entry now (see above).
      if (EIGHT && b > 0 && j < 2 && v + 1 <= v1) {
        const unsigned char* gn = a.handoff + (static_cast<std::size_t>(b) * H + v) * EB;
        if (j == 0) {
          ld_vol_raw<DPL>(gn + VB + k0 * 2, eV);
          emV = ld_vol_g32(gn + 3 * VB + 4);
          ld_vol_raw<DPL>(gn + k0 * 2, eD0);
          emD0 = ld_vol_g32(gn + 3 * VB);
          early0 = v + 1;
        } else {
          ld_vol_raw<DPL>(gn + 2 * VB + k0 * 2, eD1);
          emD1 = ld_vol_g32(gn + 3 * VB + 8);
          early1 = v + 1;
        }
      }
      // The last two lines, for the next strip (tagged words, no fence).
      if (publish && v + 1 < H && j >= X - 2) {
        unsigned char* g = a.handoff + (static_cast<std::size_t>(b + 1) * H + v) * EB;
        if (j == X - 2) {
          st_vol_vec_global<DPL>(g + k0 * 2, Ld1, pat);
          if (lane == 0) st_vol_g32(g + 3 * VB, md1 | pat);
        } else {
          st_vol_vec_global<DPL>(g + VB + k0 * 2, Lv, pat);
          st_vol_vec_global<DPL>(g + 2 * VB + k0 * 2, Ld1, pat);
          if (lane == 0) {
            st_vol_g32(g + 3 * VB + 4, mv | pat);
            st_vol_g32(g + 3 * VB + 8, md1 | pat);
          }
        }
      }
      // The sum of this direction's four paths (each half <= 4 * 4095: no carry).
      Vec<DPL> T;
#pragma unroll
      for (int i = 0; i < NP; ++i) T.w[i] = Sf.w[i] + Hv.w[i] + Lv.w[i] + Ld1.w[i] + Ld2.w[i];
      if constexpr (FWD) {
        store_vec<DPL>(a.sum + pix * DP + k0, T);
      } else {
        if (a.total) {
          store_vec<DPL>(a.total + pix * DP + k0, T);
        } else {
          if (a.sum_dump) store_vec<DPL>(a.sum_dump + pix * DP + k0, T);
          std::uint32_t* wrow = win + (v & 1) * WN;
          finish_pixel<DPL>(a, T, k0, lane, pix, x, wrow, (X - 1 - j) + (DP - 1));  // x - x_lo + DP - 1
        }
      }
    }
    if (prefetch) __pipeline_wait_prior(1);
    __syncthreads();
  }
  if constexpr (!FWD) {
    if (v1 >= v0) flush(v1);
  }
}


template <int DPL, bool EIGHT, bool FWD, bool H8>
cudaError_t launch_s(const SweepArgs& a, std::size_t smem, cudaStream_t stream) {
  strip_kernel<DPL, EIGHT, FWD, H8><<<a.strips, a.strip_warps * 32, smem, stream>>>(a);
  return cudaGetLastError();
}
template <int DPL, bool EIGHT, bool FWD, bool H8>
cudaError_t set_limit(std::size_t smem) {
  return raise_limit(strip_kernel<DPL, EIGHT, FWD, H8>, smem);
}

}  // namespace

std::size_t strip_smem_bytes(bool forward, int dpl, int strip) {
  return strip_layout(forward, dpl, strip, 2).total;  // the 16-bit H variant needs the most
}

int strip_max_warps() { return kStripThreads / 32; }

cudaError_t pixel_strips_set_smem_limit(bool forward, int dpl, bool eight, bool h8, std::size_t bytes) {
#define DC_CALL(D) DC_STRIP(D, set_limit, bytes)
  DC_DPL_CASES(DC_CALL)
#undef DC_CALL
}

cudaError_t launch_pixel_strips(bool forward, int dpl, bool eight, bool h8, const SweepArgs& a, std::size_t smem,
                                cudaStream_t stream) {
#define DC_CALL(D) DC_STRIP(D, launch_s, a, smem, stream)
  DC_DPL_CASES(DC_CALL)
#undef DC_CALL
}

}  // namespace depthcue::cuda::stereo::detail

#undef DC_STRIP
#undef DC_DPL_CASES
