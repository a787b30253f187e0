// depthcue: the scalar reference of our SGM, stage by stage (backend `reference`).
//
// The specification of docs/STEREO.md as plain loops over whole images and
// volumes, so that tests can hold the CUDA implementation to every integer stage
// (census, costs, path aggregation, winner-takes-all) exactly, on any size. The
// per-pixel formulas come from sgm_formulas.h. Rows (or, for the vertical and
// diagonal paths, the pixels of a row) run in parallel with OpenMP; results do not
// depend on the thread count. It is slow: use it on small images.
//
// Thread-safety: reentrant (no shared state).
#pragma once

#include <cstdint>
#include <vector>

#include "depthcue/image.h"
#include "depthcue/status.h"
#include "depthcue/stereo/sgm_params.h"
#include "depthcue/stereo/stereo_image.h"

namespace depthcue::stereo::ref {

/// A width x height x n volume, index ((y * width) + x) * n + k.
template <typename T>
struct Volume {
  int width = 0, height = 0, n = 0;
  std::vector<T> v;
  void resize(int w, int h, int count) {
    width = w;
    height = h;
    n = count;
    v.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * static_cast<std::size_t>(count), T{});
  }
  T* at(int x, int y) { return v.data() + (static_cast<std::size_t>(y) * width + x) * n; }
  const T* at(int x, int y) const { return v.data() + (static_cast<std::size_t>(y) * width + x) * n; }
};

using CensusImage = Image<std::uint64_t>;

/// A path direction: the path runs along (dx, dy), so the predecessor of p is
/// p - (dx, dy); where that lies outside the image the path starts: L_r(p) = C(p).
struct PathDir {
  int dx, dy;
};
/// The 8 paths in the GPU's sweep order: the forward sweep (top to bottom, left to
/// right) aggregates the first four, the backward sweep the last four.
inline constexpr PathDir kPaths8[8] = {{1, 0}, {0, 1}, {1, 1}, {-1, 1}, {-1, 0}, {0, -1}, {-1, -1}, {1, -1}};
/// The 4 paths: forward {->, down}, backward {<-, up}.
inline constexpr PathDir kPaths4[4] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};

/// Census of every pixel of a grey image (edge replicated).
void census(const Image<std::uint16_t>& grey, CensusType type, CensusImage* out);

/// C(x, y, k) for k in [0, n): matching_cost() at disparity min_disparity + k.
void cost_volume(const CensusImage& left, const CensusImage& right, int min_disparity, int n, int max_cost,
                 Volume<std::uint8_t>* cost);

/// Sum over the listed paths of L_r (docs/STEREO.md):
///   L_r(p, k) = C(p, k) + min(L_r(q, k), L_r(q, k +- 1) + P1, min_j L_r(q, j) + P2') - min_j L_r(q, j)
/// with q = p - r, P2' = P2 or the adaptive value for |I(p) - I(q)| (`grey_left`,
/// 16-bit samples when `is16`). *sum is resized and zeroed first.
void aggregate(const Volume<std::uint8_t>& cost, const Image<std::uint16_t>& grey_left, bool is16,
               const SgmParams& p, const PathDir* dirs, int ndirs, Volume<std::uint16_t>* sum);

/// Winner-takes-all on the aggregated volume S.
struct WtaResult {
  Image<std::int16_t> best;        ///< k* (smallest on ties); -1 where the uniqueness test rejects
  ImageF disparity;                ///< min_disparity + k* (+ sub-pixel); -1 where rejected
  ImageF confidence;               ///< confidence() of every pixel (also rejected ones)
  Image<std::int16_t> right_best;  ///< right view: argmin_k S(xr + min + k, k); -1 where no such x
};
void winner_takes_all(const Volume<std::uint16_t>& sum, const SgmParams& p, WtaResult* out);

/// The speckle filter: clears `accepted` over every 4-connected region of accepted
/// pixels (neighbours connected when sgm::speckle_connected) of <= window pixels.
void remove_speckles(const ImageF& disparity, int window, int range, Image<std::uint8_t>* accepted);

/// Left-right check, 3x3 median, then the speckle filter: the final map (px, -1 = rejected) and its
/// confidence (0 where rejected).
void finish(const WtaResult& wta, const SgmParams& p, ImageF* disparity, ImageF* confidence);

/// Every intermediate of one run, for tests.
struct Intermediates {
  Image<std::uint16_t> grey_left, grey_right;
  CensusImage census_left, census_right;
  Volume<std::uint8_t> cost;
  Volume<std::uint16_t> forward_sum;  ///< the forward paths only (the GPU's first sweep)
  Volume<std::uint16_t> sum;          ///< all paths
  WtaResult wta;
};

/// The whole chain. `confidence` may be null. `keep` (may be null) receives the
/// intermediates. Errors: kInvalidArgument for bad parameters or images.
Status compute(const StereoImage& left, const StereoImage& right, const SgmParams& p, ImageF* disparity,
               ImageF* confidence, Intermediates* keep = nullptr);

}  // namespace depthcue::stereo::ref
