// depthcue: our SGM on the GPU, device to device (target depthcue_cuda_stereo).
//
// The algorithm is docs/STEREO.md's, the same function as the scalar reference
// (depthcue/stereo/sgm_reference.h): census 9x7 or centre-symmetric 9x7, Hamming
// costs, 4 or 8 aggregation paths with P1/P2 (optionally intensity-adaptive),
// winner-takes-all with the uniqueness test, parabola sub-pixel, left-right check,
// speckle filter, 3x3 median, confidence. Integer stages are bit-exact with the
// reference and so are the float outputs (explicitly rounded arithmetic).
//
// The paths are combined as they are aggregated, in three passes: the two
// horizontal paths, every row independent, one warp per row and direction (their
// costs L into two volumes of 1 byte per pixel and disparity, 2 where P2 + the
// census length >= 256); then a forward pass top to bottom over strips of image
// diagonals, one block per strip, the whole strip row at once (down and the two
// downward diagonals need only the row above, and only the strip to their
// left), which writes S_f = -> + down + both downward diagonals
// (16 bits per pixel and disparity); then the mirrored backward pass, which adds
// <-, its three upward paths and S_f and runs winner-takes-all, sub-pixel,
// uniqueness and the right view's argmin right there, or (the default,
// SweepTuning::wta) stores the total S over S_f for a winner-takes-all kernel of its
// own, a thread per pixel. With SweepTuning::passes = kConcurrent the two strip
// passes run at the same time on two streams (neither waits for the other; each
// fills only part of the GPU), the backward one storing S_b = <- + its three
// paths, and the winner-takes-all kernel adds S_f + S_b. In the strip passes each warp owns a few consecutive
// lines, their paths in registers. Memory: 4 bytes per pixel
// and padded disparity (6 with 16-bit H volumes; 2 more with concurrent passes)
// plus a strip hand-over buffer (two with concurrent passes) of about
// 3 * 2 * strips / width bytes per pixel and disparity, never paths x pixels x
// disparities.
//
// The second design, SweepTuning::aggregation = Aggregation::kPathLines (the
// automatic choice on large GPUs, auto_aggregation), aggregates every path on its own instead: one warp per path
// line (a row, a column or a diagonal), all directions in one launch, each path's
// costs into a volume of its own (1 or 2 bytes a value), which the
// winner-takes-all kernel adds; 2 * paths bytes of traffic per pixel and padded
// disparity for many more independent warps (docs/STEREO.md, "The second design").
//
// Host contract (after CUTLASS): can_implement() checks, initialize() allocates
// everything for one frame size and parameter set, run() only launches on the
// given stream: it never allocates and never synchronises. Every CUDA call is
// checked; a failure is a Status naming the call.
//
// Thread-safety: a GpuSgm is thread-bound; run() calls on one object must not
// overlap (they share the workspace); separate objects are independent.
#pragma once

#include <cuda_runtime_api.h>

#include <cstddef>
#include <cstdint>

#include "depthcue/status.h"
#include "depthcue/stereo/sgm_params.h"
#include "depthcue/stereo/stereo_image.h"

namespace depthcue::cuda::stereo {

using depthcue::stereo::PixelType;
using depthcue::stereo::SgmParams;

/// A device image: `pitch_bytes` from row to row.
struct DeviceImage {
  const void* data = nullptr;
  std::size_t pitch_bytes = 0;
  int width = 0, height = 0;
  PixelType type = PixelType::kGrey8;
};

/// How the paths are aggregated (docs/STEREO.md, "Our SGM on the GPU").
enum class Aggregation {
  kAuto,       ///< the faster one as measured (docs/BENCHMARKS.md)
  kStrips,     ///< the paths combined as they are aggregated: the horizontal paths, then the forward
               ///< and backward strip passes (the WtaStage and PassOrder below)
  kPathLines,  ///< every path on its own, one warp per path line, all directions in one launch, a
               ///< volume per path (1 or 2 bytes a value); the WTA kernel adds the volumes
};

/// Where winner-takes-all runs (docs/STEREO.md).
enum class WtaStage {
  kAuto,      ///< the faster one as measured (docs/BENCHMARKS.md)
  kFused,     ///< in the backward pass, per pixel as its total S is known
  kSeparate,  ///< the backward pass stores S (over S_f); a kernel of its own chooses, a thread per pixel
};

/// Whether the forward and backward strip passes run one after the other or side
/// by side (docs/STEREO.md).
enum class PassOrder {
  kAuto,        ///< the faster one as measured (docs/BENCHMARKS.md)
  kSequential,  ///< forward, then backward adding S_f (one S volume)
  kConcurrent,  ///< forward and backward at once on two streams, each storing its own direction's
                ///< sum; the WTA kernel adds them (line groups with the separate WTA only; a second
                ///< S volume and hand-over buffer)
  kConcurrentWithHorizontal,  ///< kConcurrent with the horizontal paths on a third stream beside the
                              ///< strips, which leave -> and <- out; the WTA kernel adds both H volumes
};

/// True for the orders that run the strip passes side by side.
constexpr bool passes_side_by_side(PassOrder o) {
  return o == PassOrder::kConcurrent || o == PassOrder::kConcurrentWithHorizontal;
}

/// Launch shape of the strip passes. 0 = automatic.
struct SweepTuning {
  /// kPathLines takes none of the fields below (they must keep their defaults).
  Aggregation aggregation = Aggregation::kAuto;
  WtaStage wta = WtaStage::kAuto;
  PassOrder passes = PassOrder::kAuto;
  /// X: image lines (diagonals for 8 paths, columns for 4) a strip block: always
  /// lines_per_warp x strip_warps; 0 or that value.
  int strip = 0;
  int strip_warps = 0;  ///< warps a strip block, [1, 8]
  /// G, the lines a warp owns: 0 = 8, 4, 2, 2 for 64, 128, 256, 512 padded
  /// disparities, or 2 (more warps, fewer lines each).
  int lines_per_warp = 0;
  /// Path lines: the path step with Hopper's DPX instructions (`__viaddmin_u16x2`,
  /// `__vimin3_u16x2`; emulated by the compiler before sm_90). false: the same step
  /// from plain packed 16-bit minima, to measure both on one card; the maps are the
  /// same. The strips take only true.
  bool dpx = true;
  /// Path lines: the path step on four 8-bit costs a word (`__vminu4`, saturating
  /// byte adds) wherever it is exact, i.e. every path cost fits a byte (census
  /// length + P2 <= 255) and a lane holds four disparities or more (128 padded or
  /// more); elsewhere, and with false, the 16-bit step (with or without DPX). The
  /// maps are the same. The strips take only false.
  bool byte_step = false;
};

class GpuSgm {
 public:
  GpuSgm();
  ~GpuSgm();
  GpuSgm(const GpuSgm&) = delete;
  GpuSgm& operator=(const GpuSgm&) = delete;

  /// kInvalidArgument for bad parameters or sizes, kUnavailable without a CUDA device.
  static Status can_implement(const SgmParams& params, int width, int height);

  /// Allocates the workspace for frames of width x height with `params` on the
  /// current device (again only when the size, the padded disparity count or the
  /// tuning changes). Per-frame settings (P1, P2, uniqueness, ...) may change
  /// between run() calls through set_params() without a reallocation.
  Status initialize(const SgmParams& params, int width, int height, const SweepTuning& tuning = {});
  /// Changes the parameters; kFailedPrecondition if they need a reallocation
  /// (num_disparities padded differently, paths, or P2 + the census length
  /// reaching 256 when it was below at initialize()).
  Status set_params(const SgmParams& params);

  /// One frame on `stream`: left/right device images of the initialized size and
  /// one pixel type; `disparity` (float px, -1 rejected) and, if not null,
  /// `confidence` (float [0, 1], 0 rejected) with their pitches in bytes.
  Status run(const DeviceImage& left, const DeviceImage& right, float* disparity, std::size_t disparity_pitch,
             float* confidence, std::size_t confidence_pitch, cudaStream_t stream);

  int width() const { return width_; }
  int height() const { return height_; }
  /// Disparities rounded up to the SIMD width: 64, 128, 256 or 512.
  int padded_disparities() const { return padded_; }
  std::size_t workspace_bytes() const { return workspace_bytes_; }
  /// The launch shape in use (after the automatic choices).
  SweepTuning tuning() const { return tuning_; }

  /// Device pointers to the intermediates of the last run (tests). Images are
  /// dense (row length = width); volumes are width * height * padded_disparities().
  struct Intermediates {
    const std::uint64_t* census_left = nullptr;
    const std::uint64_t* census_right = nullptr;
    /// S_f of the forward sweep (sequential passes with WtaStage::kSeparate and no sum dump:
    /// overwritten by S)
    const std::uint16_t* forward_sum = nullptr;
    /// Concurrent passes: S_b of the backward sweep (<- and the three upward paths; with
    /// PassOrder::kConcurrentWithHorizontal without <-, and S_f without ->); else null
    const std::uint16_t* backward_sum = nullptr;
    const std::int16_t* best = nullptr;          ///< k*, -1 where uniqueness rejects
    const float* raw_disparity = nullptr;        ///< before the LR check and median
    const float* raw_confidence = nullptr;
    const std::int16_t* right_best = nullptr;    ///< the right view's argmin, -1 none
    /// Path lines: path d's costs L (direction d of sgm_reference.h's kPaths8 / kPaths4),
    /// path_bytes a value (as the last run wrote them); else null
    const unsigned char* path_costs[8] = {};
    int path_bytes = 0;
  };
  Intermediates intermediates() const;
  /// Tests: also write the total aggregated volume S to `dump` (device memory of
  /// width * height * padded_disparities() uint16) in later runs; null stops it.
  void set_sum_dump(std::uint16_t* dump) { sum_dump_ = dump; }
  /// Benchmarks: record events[0..5] on the stream before the census, the
  /// horizontal paths, the forward pass, the backward pass, the post pass and
  /// after it (null: none). With concurrent passes events[3] follows the forward
  /// pass (the backward one running beside it), so [3, 4] is what is left of the
  /// backward pass, the join and the winner-takes-all; with kConcurrentWithHorizontal
  /// [1, 2] holds only the horizontal kernel's launch (it runs on a stream of its own).
  void set_stage_events(cudaEvent_t* events) { stage_events_ = events; }

 private:
  void release();
  SgmParams params_{};
  SweepTuning tuning_{};
  int width_ = 0, height_ = 0, padded_ = 0, strips_ = 0, entry_bytes_ = 0, hbytes_ = 1;
  std::size_t smem_fwd_ = 0, smem_bwd_ = 0, workspace_bytes_ = 0;
  void* block_ = nullptr;  // one cudaMalloc for everything
  std::uint64_t* census_l_ = nullptr;
  std::uint64_t* census_r_ = nullptr;
  std::uint8_t* grey_ = nullptr;
  std::uint16_t* sum_ = nullptr;
  std::uint16_t* sum_b_ = nullptr;      // concurrent passes: S_b
  std::uint8_t* handoff_b_ = nullptr;   // concurrent passes: the backward pass's hand-over buffer
  cudaStream_t side_ = nullptr;         // concurrent passes: the backward pass's stream
  cudaStream_t side2_ = nullptr;        // kConcurrentWithHorizontal: the horizontal paths' stream
  cudaEvent_t fork_ = nullptr, join_ = nullptr, join2_ = nullptr;
  unsigned char* hpath_[2] = {nullptr, nullptr};
  unsigned char* pathvol_[8] = {};  // path lines: a volume per path
  int path_bytes_ = 1;              // path lines: the bytes a value of the last run
  std::uint32_t* right_key_ = nullptr;
  std::uint8_t* handoff_ = nullptr;
  int* control_ = nullptr;
  std::int16_t* best_ = nullptr;
  float* raw_disp_ = nullptr;
  float* raw_conf_ = nullptr;
  std::int16_t* right_best_ = nullptr;
  std::uint8_t* accept_ = nullptr;
  int* labels_ = nullptr;
  int* sizes_ = nullptr;
  float* med_ = nullptr;
  std::uint16_t* sum_dump_ = nullptr;
  cudaEvent_t* stage_events_ = nullptr;
  unsigned sweep_epoch_ = 0;  // one per sweep launch: the transfer tags' epoch
};

/// Tests: the cost volume C[(y * width + x) * n + k] from two census images, with
/// the kernels' cost function.
Status compute_cost_volume(const std::uint64_t* census_left, const std::uint64_t* census_right, int width,
                           int height, int min_disparity, int n, int max_cost, std::uint8_t* cost,
                           cudaStream_t stream);

/// Bilinear remap (sgm::bilinear_sample, the reference's formula and bits) of
/// `in` through float maps (map pitch in bytes) into `out` (same pixel type,
/// out_width x out_height, pitch in bytes).
Status remap_bilinear(const DeviceImage& in, const float* map_x, const float* map_y, std::size_t map_pitch,
                      void* out, std::size_t out_pitch, int out_width, int out_height, cudaStream_t stream);

}  // namespace depthcue::cuda::stereo
