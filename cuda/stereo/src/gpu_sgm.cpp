// GpuSgm: workspace, launch shape and the per-frame launch sequence.
#include "depthcue/cuda/stereo/gpu_sgm.h"

#include <algorithm>

#include "depthcue/cuda/cuda_check.h"
#include "depthcue/cuda/stereo/sm_partition.h"
#include "stereo_kernels.h"

namespace depthcue::cuda::stereo {
namespace {

constexpr std::size_t align_up(std::size_t v, std::size_t a) { return (v + a - 1) / a * a; }

int padded_for(int n) {
  for (int p : {64, 128, 256, 512})
    if (n <= p) return p;
  return 0;
}

// The H volumes hold one byte a value where every path cost fits (L <= census
// length + P2; adaptive P2 never exceeds P2).
bool h_fits_8_bits(const SgmParams& p) { return depthcue::stereo::census_max_cost(p.census) + p.p2 <= 255; }

// What WtaStage::kAuto picks: the separate winner-takes-all was faster than the
// fused one (H100; docs/BENCHMARKS.md, "Line groups and a separate winner-takes-all").
constexpr WtaStage kDefaultWta = WtaStage::kSeparate;
// What PassOrder::kAuto picks with the separate WTA (the only stage that lets the
// passes run side by side): concurrent passes were 1.2-1.6x
// faster than sequential ones in every main row of the benchmark up to 1280x720 at
// 256 and 1920x1080 at 128 padded disparities (width x height x padded <= 2^28), and
// 2-15 % slower at 1920x1080 / 256 (H100; docs/BENCHMARKS.md, "Concurrent passes").
// Inside 16 SMs (an H100's green context, a Jetson Orin's size) the passes in
// sequence were faster (1920x1080 / 128: 22.3 against 24.1 ms with 8 paths, 14.5
// against 14.8 with 4): one pass alone fills so few SMs. Concurrent passes only
// from kConcurrentMinSms (H100; BENCHMARKS.md, "The second design and SM partitions").
constexpr double kConcurrentMaxValues = 268435456.0;  // 2^28 values of S
constexpr int kConcurrentMinSms = 100;

// The line groups' automatic shape (G lines a warp, warps a block), from the sweeps
// of G 4 / 2 and 1-8 warps at every main row (H100; docs/BENCHMARKS.md, "Concurrent
// passes"): 4 paths, G 2 and one warp was the fastest or within
// 1 % of it at every size, both disparity counts and both pass orders; 8 paths,
// concurrent passes at 128 padded disparities: G 4 where there are many lines
// (1920x1080: 2999 lines, 22.7 a multiprocessor, G 4 / 6 warps) and G 2 where there
// are fewer (1280x720, 640x480: G 2 with 8 and 3-6 warps), with as many warps as
// make one block a multiprocessor; passes in sequence at 128, and at 256 either way:
// G 2 with at most 4 warps (within 1 % of the best; 8 warps were up to 30 % slower).
// 64 padded disparities were not swept: G 8, warps as for 128.
void auto_group_shape(int paths, int dpl, int lines, int sms, bool concurrent, int* g, int* warps) {
  const int max_warps = detail::group_max_warps();
  auto fill = [&](int gg) { return std::clamp((lines + gg * sms - 1) / (gg * sms), 1, max_warps); };
  if (dpl <= 2) {
    *g = detail::group_lines_for(dpl);
    *warps = fill(*g);
  } else if (paths == 4) {
    *g = 2;
    *warps = 1;
  } else if (dpl == 4 && concurrent) {
    *g = lines >= 20 * sms ? 4 : 2;
    *warps = fill(*g);
  } else {
    *g = 2;
    *warps = std::min(4, fill(2));
  }
}

// What Aggregation::kAuto picks, as measured (docs/BENCHMARKS.md, "The second
// design and SM partitions"): on a whole H200 (132 SMs) the path lines were faster
// with 8 paths up to 128 disparities (1080p / 128: 4.45 against 5.16 ms; 640x480 /
// 128: 0.78 against 0.99; 720p / 64: 1.32 against 2.90), the strips with 4 paths
// (2.29 against 2.70) and 256 disparities (7.03 against 12.08); inside 16 or 8 SMs
// (a Jetson's count) the strips at every row. Between 16 and 132 SMs nothing was
// measured: the path lines from 100 SMs on.
Aggregation auto_aggregation(const SgmParams& params, int width, int height, int sms) {
  (void)width;
  (void)height;
  return params.paths == 8 && params.num_disparities <= 128 && sms >= 100 ? Aggregation::kPathLines
                                                                          : Aggregation::kStrips;
}

int lines_of(const SgmParams& p, int width, int height) { return p.paths == 8 ? width + height - 1 : width; }

Status device_limits(int* sms, std::size_t* smem_optin) {
  int count = 0;
  const cudaError_t e = cudaGetDeviceCount(&count);
  if (e != cudaSuccess || count == 0) {
    cudaGetLastError();  // clear
    return {StatusCode::kUnavailable, std::string("no usable CUDA device (") +
                                          (e != cudaSuccess ? cudaGetErrorString(e) : "none found") + ")"};
  }
  int dev = 0;
  DC_CUDA_TRY(cudaGetDevice(&dev));
  int v = 0;
  DC_CUDA_TRY(cudaDeviceGetAttribute(&v, cudaDevAttrMultiProcessorCount, dev));
  // Inside an SM partition (a green context) the launch shapes are sized for the
  // partition's multiprocessors, not the device's.
  const int in_context = current_sm_count();
  *sms = in_context > 0 ? std::min(in_context, v) : v;
  DC_CUDA_TRY(cudaDeviceGetAttribute(&v, cudaDevAttrMaxSharedMemoryPerBlockOptin, dev));
  *smem_optin = static_cast<std::size_t>(v);
  return Status::ok();
}

}  // namespace

GpuSgm::GpuSgm() = default;
GpuSgm::~GpuSgm() {
  release();
  if (fork_) cudaEventDestroy(fork_);
  if (join_) cudaEventDestroy(join_);
  if (join2_) cudaEventDestroy(join2_);
  if (side_) cudaStreamDestroy(side_);
  if (side2_) cudaStreamDestroy(side2_);
}

void GpuSgm::release() {
  if (block_) cudaFree(block_);
  block_ = nullptr;
  sum_b_ = nullptr;
  handoff_b_ = nullptr;
  for (auto*& v : pathvol_) v = nullptr;
  width_ = height_ = padded_ = strips_ = 0;
  workspace_bytes_ = 0;
}

Status GpuSgm::can_implement(const SgmParams& params, int width, int height) {
  if (Status s = depthcue::stereo::validate(params); !s) return s;
  if (width < 1 || height < 1 || width > 32768 || height > 32768)
    return {StatusCode::kInvalidArgument, "cuda SGM: image size " + std::to_string(width) + "x" +
                                              std::to_string(height) + " is out of range [1, 32768]"};
  int sms = 0;
  std::size_t optin = 0;
  if (Status s = device_limits(&sms, &optin); !s) return s;
  const int dpl = padded_for(params.num_disparities) / 32;
  const std::size_t need = detail::group_smem_bytes(false, dpl, 1, 2);  // the smallest strip block
  if (need > optin)
    return {StatusCode::kUnavailable, "cuda SGM: " + std::to_string(params.num_disparities) +
                                          " disparities need " + std::to_string(need) +
                                          " bytes of shared memory a block; this device has " +
                                          std::to_string(optin)};
  return Status::ok();
}

Status GpuSgm::initialize(const SgmParams& params, int width, int height, const SweepTuning& want) {
  if (Status s = can_implement(params, width, height); !s) return s;
  int sms = 0;
  std::size_t optin = 0;
  if (Status s = device_limits(&sms, &optin); !s) return s;
  const int padded = padded_for(params.num_disparities);
  const int dpl = padded / 32;
  const bool eight = params.paths == 8;

  // The design, then (strips) the pass order and the launch shape, each as given
  // or as measured (the constants and auto_group_shape above).
  SweepTuning t = want;
  if (t.aggregation != Aggregation::kAuto && t.aggregation != Aggregation::kStrips &&
      t.aggregation != Aggregation::kPathLines)
    return {StatusCode::kInvalidArgument,
            "tuning.aggregation = " + std::to_string(static_cast<int>(t.aggregation)) + " is not an Aggregation"};
  // A strip field given selects the strips; else what was measured to be faster.
  const bool strip_fields = t.wta != WtaStage::kAuto || t.passes != PassOrder::kAuto || t.strip != 0 ||
                            t.strip_warps != 0 || t.lines_per_warp != 0;
  // A path-line field given (and no strip field) selects the path lines.
  const bool line_fields = !t.dpx || t.byte_step;
  if (t.aggregation == Aggregation::kAuto)
    t.aggregation = strip_fields ? Aggregation::kStrips
                    : line_fields ? Aggregation::kPathLines
                                  : auto_aggregation(params, width, height, sms);
  if (t.aggregation == Aggregation::kPathLines) {
    const char* field = (t.wta != WtaStage::kAuto && t.wta != WtaStage::kSeparate) ? "tuning.wta"
                        : t.passes != PassOrder::kAuto              ? "tuning.passes"
                        : t.strip != 0                              ? "tuning.strip"
                        : t.strip_warps != 0                        ? "tuning.strip_warps"
                        : t.lines_per_warp != 0                     ? "tuning.lines_per_warp"
                                                                    : nullptr;
    if (field)
      return {StatusCode::kInvalidArgument,
              std::string(field) + " is a strip-pass setting: tuning.aggregation = kPathLines takes none (leave it at its default)"};
    t.wta = WtaStage::kSeparate;
  }
  const bool lines_design = t.aggregation == Aggregation::kPathLines;
  if (!t.dpx && !lines_design)
    return {StatusCode::kInvalidArgument,
            "tuning.dpx = false is a path-line setting: the strips take only true (set tuning.aggregation = kPathLines)"};
  if (t.byte_step && !lines_design)
    return {StatusCode::kInvalidArgument,
            "tuning.byte_step = true is a path-line setting: the strips take only false (set tuning.aggregation = "
            "kPathLines)"};
  if (t.wta != WtaStage::kAuto && t.wta != WtaStage::kFused && t.wta != WtaStage::kSeparate)
    return {StatusCode::kInvalidArgument,
            "tuning.wta = " + std::to_string(static_cast<int>(t.wta)) + " is not a WtaStage"};
  if (t.passes != PassOrder::kAuto && t.passes != PassOrder::kSequential && t.passes != PassOrder::kConcurrent &&
      t.passes != PassOrder::kConcurrentWithHorizontal)
    return {StatusCode::kInvalidArgument,
            "tuning.passes = " + std::to_string(static_cast<int>(t.passes)) + " is not a PassOrder"};
  if (t.strip != 0 && (t.strip < 2 || t.strip > 64))
    return {StatusCode::kInvalidArgument,
            "tuning.strip = " + std::to_string(t.strip) + " is not 0 or in [2, 64]"};
  // The strips' pass order and launch shape.
  bool concurrent = false;
  const int lines = lines_of(params, width, height);
  if (!lines_design) {
    const int max_warps = detail::group_max_warps();
    if (t.strip_warps < 0 || t.strip_warps > max_warps)
      return {StatusCode::kInvalidArgument, "tuning.strip_warps = " + std::to_string(t.strip_warps) +
                                                " is out of range [0, " + std::to_string(max_warps) + "]"};
    if (t.wta == WtaStage::kAuto) t.wta = kDefaultWta;
    // Concurrent passes: the backward pass must store S_b for the WTA kernel.
    const bool any_concurrent = passes_side_by_side(t.passes);
    const char* pass_name = t.passes == PassOrder::kConcurrent ? "kConcurrent" : "kConcurrentWithHorizontal";
    if (any_concurrent && t.wta != WtaStage::kSeparate)
      return {StatusCode::kInvalidArgument,
              std::string("tuning.passes = ") + pass_name + " needs tuning.wta = kSeparate (or kAuto), not kFused"};
    if (t.passes == PassOrder::kAuto)
      t.passes = t.wta == WtaStage::kSeparate && sms >= kConcurrentMinSms &&
                         static_cast<double>(width) * height * padded <= kConcurrentMaxValues
                     ? PassOrder::kConcurrent
                     : PassOrder::kSequential;
    concurrent = passes_side_by_side(t.passes);
    // G lines a warp and warps a block as measured (auto_group_shape); with only
    // one of them given, G = group_lines_for() and as many warps a block as make
    // one block a multiprocessor.
    const int g0 = detail::group_lines_for(dpl);
    if (t.lines_per_warp != 0 && t.lines_per_warp != g0 && t.lines_per_warp != 2)
      return {StatusCode::kInvalidArgument, "tuning.lines_per_warp = " + std::to_string(t.lines_per_warp) +
                                                " is not 0, 2 or " + std::to_string(g0) + " (for " +
                                                std::to_string(padded) + " padded disparities)"};
    if (t.lines_per_warp == 0 && t.strip == 0 && t.strip_warps == 0)
      auto_group_shape(params.paths, dpl, lines, sms, concurrent, &t.lines_per_warp, &t.strip_warps);
    if (t.lines_per_warp == 0) t.lines_per_warp = g0;
    const int g = t.lines_per_warp;
    // A strip width given alone sets the warps (strip / G).
    if (t.strip_warps == 0 && t.strip != 0 && t.strip % g == 0 && t.strip / g <= max_warps)
      t.strip_warps = t.strip / g;
    if (t.strip_warps == 0) t.strip_warps = std::clamp((lines + g * sms - 1) / (g * sms), 1, max_warps);
    if (t.strip != 0 && t.strip != g * t.strip_warps)
      return {StatusCode::kInvalidArgument,
              "tuning.strip = " + std::to_string(t.strip) + ": strips are " + std::to_string(g) +
                  " lines a warp x " + std::to_string(t.strip_warps) + " warps = " + std::to_string(g * t.strip_warps) +
                  " lines (or 0)"};
    t.strip = g * t.strip_warps;
    if (std::max(detail::group_smem_bytes(true, dpl, t.strip_warps, g),
                 detail::group_smem_bytes(false, dpl, t.strip_warps, g)) > optin)
      return {StatusCode::kUnavailable, "cuda SGM: tuning.strip_warps = " + std::to_string(t.strip_warps) +
                                            ": a strip block of that many warps does not fit this device's "
                                            "shared memory"};
  }
  const int strips = lines_design ? 0 : (lines + t.strip - 1) / t.strip;
  const int entry = detail::sweep_entry_bytes(dpl);
  const int hbytes = h_fits_8_bits(params) ? 1 : 2;

  const bool same = block_ && width == width_ && height == height_ && padded == padded_ &&
                    eight == (params_.paths == 8) && t.strip == tuning_.strip && hbytes == hbytes_ &&
                    concurrent == passes_side_by_side(tuning_.passes) && t.aggregation == tuning_.aggregation;
  if (!same) {
    release();
    const std::size_t px = static_cast<std::size_t>(width) * height;
    std::size_t off = 0;
    auto take = [&](std::size_t bytes) {
      const std::size_t o = off;
      off = align_up(off + bytes, 256);
      return o;
    };
    // The path lines read the right census from four shifted copies (aligned loads).
    const std::size_t o_cl = take(px * 8),
                      o_cr = take(lines_design ? detail::census_copy_stride(px) * 8 * 4 : px * 8),
                      o_grey = take(px);
    const std::size_t vol = px * padded * hbytes;  // one path's volume
    const std::size_t o_sum = take(lines_design ? 0 : px * padded * 2);
    const std::size_t o_sum_b = take(concurrent ? px * padded * 2 : 0);
    const std::size_t o_h0 = take(lines_design ? 0 : vol), o_h1 = take(lines_design ? 0 : vol);
    std::size_t o_vol[8] = {};
    for (int d = 0; d < (lines_design ? params.paths : 0); ++d) o_vol[d] = take(vol);
    const std::size_t hand_bytes = eight && !lines_design ? static_cast<std::size_t>(strips) * height * entry : 0;
    const std::size_t o_hand = take(hand_bytes);
    const std::size_t o_hand_b = take(concurrent ? hand_bytes : 0);
    const std::size_t o_key = take(px * 4);
    const std::size_t o_ctrl = take(2 * sizeof(int));
    const std::size_t o_best = take(px * 2), o_disp = take(px * 4), o_conf = take(px * 4), o_rb = take(px * 2);
    const std::size_t o_acc = take(px), o_lab = take(px * 4), o_size = take(px * 4), o_med = take(px * 4);
    DC_CUDA_TRY(cudaMalloc(&block_, off));
    auto* b = static_cast<unsigned char*>(block_);
    census_l_ = reinterpret_cast<std::uint64_t*>(b + o_cl);
    census_r_ = reinterpret_cast<std::uint64_t*>(b + o_cr);
    grey_ = b + o_grey;
    sum_ = lines_design ? nullptr : reinterpret_cast<std::uint16_t*>(b + o_sum);
    sum_b_ = concurrent ? reinterpret_cast<std::uint16_t*>(b + o_sum_b) : nullptr;
    hpath_[0] = lines_design ? nullptr : b + o_h0;
    hpath_[1] = lines_design ? nullptr : b + o_h1;
    for (int d = 0; d < 8; ++d) pathvol_[d] = lines_design && d < params.paths ? b + o_vol[d] : nullptr;
    handoff_ = b + o_hand;
    handoff_b_ = concurrent ? b + o_hand_b : nullptr;
    right_key_ = reinterpret_cast<std::uint32_t*>(b + o_key);
    control_ = reinterpret_cast<int*>(b + o_ctrl);
    best_ = reinterpret_cast<std::int16_t*>(b + o_best);
    raw_disp_ = reinterpret_cast<float*>(b + o_disp);
    raw_conf_ = reinterpret_cast<float*>(b + o_conf);
    right_best_ = reinterpret_cast<std::int16_t*>(b + o_rb);
    accept_ = b + o_acc;
    labels_ = reinterpret_cast<int*>(b + o_lab);
    sizes_ = reinterpret_cast<int*>(b + o_size);
    med_ = reinterpret_cast<float*>(b + o_med);
    workspace_bytes_ = off;
    // The hand-over buffer's transfer tags must not match anything before the
    // first sweep (tag 0 is never used). Waited for here: a memset of device memory
    // does not wait for the host, and run()'s stream may be non-blocking, so
    // without the wait the zeroing could land after the first sweep's tagged words
    // and leave a strip polling for words that never come (the watchdog's trap).
    if (hand_bytes > 0) DC_CUDA_TRY(cudaMemsetAsync(handoff_, 0, hand_bytes, cudaStreamLegacy));
    if (hand_bytes > 0 && concurrent) DC_CUDA_TRY(cudaMemsetAsync(handoff_b_, 0, hand_bytes, cudaStreamLegacy));
    if (hand_bytes > 0) DC_CUDA_TRY(cudaStreamSynchronize(cudaStreamLegacy));
  }
  if (concurrent) {
    // The backward pass's and the horizontal paths' streams and the forks and
    // joins (kept for the object's life; non-blocking, so the legacy default
    // stream does not serialise them). Each one on its own, so that a failed
    // creation is retried by the next initialize(). They belong to the device
    // current at their creation: a GpuSgm stays on one device.
    if (!side_) DC_CUDA_TRY(cudaStreamCreateWithFlags(&side_, cudaStreamNonBlocking));
    if (!side2_) DC_CUDA_TRY(cudaStreamCreateWithFlags(&side2_, cudaStreamNonBlocking));
    if (!fork_) DC_CUDA_TRY(cudaEventCreateWithFlags(&fork_, cudaEventDisableTiming));
    if (!join_) DC_CUDA_TRY(cudaEventCreateWithFlags(&join_, cudaEventDisableTiming));
    if (!join2_) DC_CUDA_TRY(cudaEventCreateWithFlags(&join2_, cudaEventDisableTiming));
  }
  smem_fwd_ = smem_bwd_ = 0;
  if (!lines_design) {
    smem_fwd_ = detail::group_smem_bytes(true, dpl, t.strip_warps, t.lines_per_warp);
    smem_bwd_ = detail::group_smem_bytes(false, dpl, t.strip_warps, t.lines_per_warp);
    // (Only ever raised: the limit is an attribute of the kernel, shared by every
    // GpuSgm of the process.)
    for (bool h8 : {false, true}) {
      DC_CUDA_TRY(detail::group_strips_set_smem_limit(true, dpl, eight, h8, smem_fwd_));
      DC_CUDA_TRY(detail::group_strips_set_smem_limit(false, dpl, eight, h8, smem_bwd_));
    }
  }
  params_ = params;
  tuning_ = t;
  width_ = width;
  height_ = height;
  padded_ = padded;
  strips_ = strips;
  entry_bytes_ = entry;
  hbytes_ = hbytes;
  return Status::ok();
}

Status GpuSgm::set_params(const SgmParams& params) {
  if (Status s = depthcue::stereo::validate(params); !s) return s;
  if (!block_) return {StatusCode::kFailedPrecondition, "cuda SGM: set_params() before initialize()"};
  if (padded_for(params.num_disparities) != padded_ || params.paths != params_.paths)
    return {StatusCode::kFailedPrecondition,
            "cuda SGM: num_disparities or paths change the workspace: call initialize()"};
  if (hbytes_ == 1 && !h_fits_8_bits(params))
    return {StatusCode::kFailedPrecondition,
            "cuda SGM: p2 = " + std::to_string(params.p2) +
                " makes path costs exceed 8 bits (initialized for 8-bit horizontal paths): call initialize()"};
  params_ = params;
  return Status::ok();
}

Status GpuSgm::run(const DeviceImage& left, const DeviceImage& right, float* disparity, std::size_t disparity_pitch,
                   float* confidence, std::size_t confidence_pitch, cudaStream_t stream) {
  if (!block_) return {StatusCode::kFailedPrecondition, "cuda SGM: run() before initialize()"};
  for (const DeviceImage* im : {&left, &right}) {
    if (!im->data || im->width != width_ || im->height != height_)
      return {StatusCode::kInvalidArgument, "cuda SGM: an input is " + std::to_string(im->width) + "x" +
                                                std::to_string(im->height) + ", initialized for " +
                                                std::to_string(width_) + "x" + std::to_string(height_)};
    if (im->pitch_bytes < static_cast<std::size_t>(width_) * depthcue::stereo::bytes_per_pixel(im->type))
      return {StatusCode::kInvalidArgument, "cuda SGM: pitch_bytes smaller than a row"};
  }
  if (left.type != right.type)
    return {StatusCode::kInvalidArgument, "cuda SGM: the views differ in pixel type"};
  if (!disparity || disparity_pitch < static_cast<std::size_t>(width_) * sizeof(float) ||
      (confidence && confidence_pitch < static_cast<std::size_t>(width_) * sizeof(float)))
    return {StatusCode::kInvalidArgument, "cuda SGM: missing output or output pitch smaller than a row"};

  const int dpl = padded_ / 32;
  const bool eight = params_.paths == 8;
  auto mark = [&](int i) -> cudaError_t {
    return stage_events_ ? cudaEventRecord(stage_events_[i], stream) : cudaSuccess;
  };
  DC_CUDA_TRY(mark(0));
  DC_CUDA_TRY(cudaMemsetAsync(control_, 0, 2 * sizeof(int), stream));
  const bool lines = tuning_.aggregation == Aggregation::kPathLines;
  const std::size_t copy_stride = detail::census_copy_stride(static_cast<std::size_t>(width_) * height_);
  DC_CUDA_TRY_LAUNCH(detail::launch_census(left.data, left.pitch_bytes, right.data, right.pitch_bytes, left.type,
                                           width_, height_, static_cast<int>(params_.census), census_l_, census_r_,
                                           grey_, lines ? (dpl >= 4 ? 4 : 2) : 1, copy_stride, stream),
                     stream);
  DC_CUDA_TRY(mark(1));
  const bool h8 = hbytes_ == 1 || h_fits_8_bits(params_);
  // The winner-takes-all kernel's arguments both designs share; each adds what it sums.
  auto wta_args = [&] {
    detail::WtaArgs w;
    w.width = width_;
    w.height = height_;
    w.dmin = params_.min_disparity;
    w.ndisp = params_.num_disparities;
    w.uniqueness = params_.uniqueness_ratio;
    w.subpixel = params_.subpixel ? 1 : 0;
    w.best = best_;
    w.raw_disp = raw_disp_;
    w.raw_conf = raw_conf_;
    w.right_key = right_key_;
    return w;
  };
  if (tuning_.aggregation == Aggregation::kPathLines) {
    // Every path into its own volume, one launch; the WTA kernel adds them.
    detail::LineArgs la;
    la.width = width_;
    la.height = height_;
    la.dmin = params_.min_disparity;
    la.ndisp = params_.num_disparities;
    la.max_cost = depthcue::stereo::census_max_cost(params_.census);
    la.p1 = params_.p1;
    la.p2 = params_.p2;
    la.adaptive = params_.adaptive_p2 ? 1 : 0;
    la.adaptive_scale = params_.adaptive_p2_scale;
    la.dpx = tuning_.dpx ? 1 : 0;
    la.u8 = tuning_.byte_step ? 1 : 0;
    la.census_left = census_l_;
    la.census_right = census_r_;
    la.census_copy_stride = copy_stride;
    la.grey = grey_;
    detail::path_line_layout(params_.paths, width_, height_, &la);
    for (int d = 0; d < params_.paths; ++d) la.volume[d] = pathvol_[d];
    DC_CUDA_TRY_LAUNCH(detail::launch_path_lines(dpl, h8, la, stream), stream);
    DC_CUDA_TRY(mark(2));
    DC_CUDA_TRY(mark(3));
    DC_CUDA_TRY(cudaMemsetAsync(right_key_, 0xFF, static_cast<std::size_t>(width_) * height_ * 4, stream));
    detail::WtaArgs w = wta_args();
    for (int d = 0; d < params_.paths; ++d) w.paths[d] = pathvol_[d];
    w.npaths = params_.paths;
    w.hbytes = h8 ? 1 : 2;
    path_bytes_ = w.hbytes;
    w.dump = sum_dump_;
    DC_CUDA_TRY_LAUNCH(detail::launch_wta(padded_, w, stream), stream);
  } else {
    detail::SweepArgs a;
    a.width = width_;
    a.height = height_;
    a.dmin = params_.min_disparity;
    a.ndisp = params_.num_disparities;
    a.max_cost = depthcue::stereo::census_max_cost(params_.census);
    a.p1 = params_.p1;
    a.p2 = params_.p2;
    a.adaptive = params_.adaptive_p2 ? 1 : 0;
    a.adaptive_scale = params_.adaptive_p2_scale;
    a.uniqueness = params_.uniqueness_ratio;
    a.subpixel = params_.subpixel ? 1 : 0;
    a.strip = tuning_.strip;
    a.strips = strips_;
    a.strip_warps = tuning_.strip_warps;
    a.group_lines = tuning_.lines_per_warp;
    a.entry_bytes = entry_bytes_;
    a.census_left = census_l_;
    a.census_right = census_r_;
    a.grey = grey_;
    a.hpath[0] = hpath_[0];
    a.hpath[1] = hpath_[1];
    a.sum = sum_;
    a.handoff = handoff_;
    a.best = best_;
    a.raw_disp = raw_disp_;
    a.raw_conf = raw_conf_;
    a.right_key = right_key_;
    a.control = control_;
    const bool with_h = tuning_.passes == PassOrder::kConcurrentWithHorizontal;
    const bool concurrent = passes_side_by_side(tuning_.passes);
    const bool separate = tuning_.wta == WtaStage::kSeparate;
    const std::size_t px = static_cast<std::size_t>(width_) * height_;
    // Once work is forked onto a side stream, the caller's stream must wait for it
    // on every return, errors included: otherwise the next run() on that stream
    // would overwrite the census, tickets and volumes a still-running side kernel
    // uses. The normal path joins below and disarms this.
    struct JoinOnExit {
      cudaStream_t stream = nullptr;
      cudaStream_t side[2] = {nullptr, nullptr};
      cudaEvent_t join[2] = {nullptr, nullptr};
      ~JoinOnExit() {
        for (int i = 0; i < 2; ++i)
          if (side[i] && cudaEventRecord(join[i], side[i]) == cudaSuccess) cudaStreamWaitEvent(stream, join[i], 0);
      }
    } joiner;
    joiner.stream = stream;
    if (with_h) {
      // The horizontal paths on a stream of their own beside the strips, which then
      // leave them out (the WTA adds both volumes). Launched before the strips: after
      // them was slower in the median at 1080p (docs/BENCHMARKS.md).
      DC_CUDA_TRY(cudaEventRecord(fork_, stream));
      DC_CUDA_TRY(cudaStreamWaitEvent(side2_, fork_, 0));
      joiner.side[1] = side2_;
      joiner.join[1] = join2_;
      DC_CUDA_TRY_LAUNCH(detail::launch_horizontal(dpl, h8, a, side2_), side2_);
      a.add_h = 0;
    } else {
      DC_CUDA_TRY_LAUNCH(detail::launch_horizontal(dpl, h8, a, stream), stream);
    }
    DC_CUDA_TRY(mark(2));
    a.tag_base = static_cast<int>((sweep_epoch_++ * 37u) & 0x7Fu);
    if (concurrent) {
      // Fork: the backward pass on the side stream, after the horizontal paths (or
      // beside them), with its own ticket, tags and hand-over buffer, storing S_b
      // (the WTA adds S_f); join before the WTA.
      DC_CUDA_TRY(cudaEventRecord(fork_, stream));
      DC_CUDA_TRY(cudaStreamWaitEvent(side_, fork_, 0));
      joiner.side[0] = side_;
      joiner.join[0] = join_;
      detail::SweepArgs bw = a;
      bw.control = control_ + 1;
      bw.tag_base = static_cast<int>((sweep_epoch_++ * 37u) & 0x7Fu);
      bw.handoff = handoff_b_;
      bw.sum = nullptr;
      bw.total = sum_b_;
      DC_CUDA_TRY_LAUNCH(detail::launch_group_strips(false, dpl, eight, h8, bw, smem_bwd_, side_), side_);
      DC_CUDA_TRY_LAUNCH(detail::launch_group_strips(true, dpl, eight, h8, a, smem_fwd_, stream), stream);
      DC_CUDA_TRY(mark(3));
      DC_CUDA_TRY(cudaMemsetAsync(right_key_, 0xFF, px * 4, stream));
      DC_CUDA_TRY(cudaEventRecord(join_, side_));
      DC_CUDA_TRY(cudaStreamWaitEvent(stream, join_, 0));
      joiner.side[0] = nullptr;
      if (with_h) {
        DC_CUDA_TRY(cudaEventRecord(join2_, side2_));
        DC_CUDA_TRY(cudaStreamWaitEvent(stream, join2_, 0));
        joiner.side[1] = nullptr;
      }
    } else {
      DC_CUDA_TRY_LAUNCH(detail::launch_group_strips(true, dpl, eight, h8, a, smem_fwd_, stream), stream);
      DC_CUDA_TRY(mark(3));
      DC_CUDA_TRY(cudaMemsetAsync(right_key_, 0xFF, px * 4, stream));
      a.control = control_ + 1;
      a.tag_base = static_cast<int>((sweep_epoch_++ * 37u) & 0x7Fu);
      a.sum_dump = sum_dump_;
      // Separate WTA: the backward pass stores S (into the tests' dump, else over S_f,
      // each pixel's S_f being read before its S is written, by the same thread).
      a.total = separate ? (sum_dump_ ? sum_dump_ : sum_) : nullptr;
      DC_CUDA_TRY_LAUNCH(detail::launch_group_strips(false, dpl, eight, h8, a, smem_bwd_, stream), stream);
    }
    if (separate) {
      detail::WtaArgs w = wta_args();
      w.total = concurrent ? sum_ : a.total;
      w.total2 = concurrent ? sum_b_ : nullptr;
      w.dump = concurrent ? sum_dump_ : nullptr;
      if (with_h) {
        w.hpath[0] = hpath_[0];
        w.hpath[1] = hpath_[1];
        w.hbytes = h8 ? 1 : 2;
      }
      DC_CUDA_TRY_LAUNCH(detail::launch_wta(padded_, w, stream), stream);
    }
  }
  const std::size_t px = static_cast<std::size_t>(width_) * height_;
  DC_CUDA_TRY_LAUNCH(detail::launch_right_best(right_key_, right_best_, static_cast<int>(px), stream), stream);
  DC_CUDA_TRY(mark(4));
  detail::PostArgs p;
  p.width = width_;
  p.height = height_;
  p.dmin = params_.min_disparity;
  p.lr_check = params_.lr_check ? 1 : 0;
  p.lr_max_diff = params_.lr_max_diff;
  p.median = params_.median ? 1 : 0;
  p.speckle_window = params_.speckle_window;
  p.speckle_range = params_.speckle_range;
  p.accept = accept_;
  p.labels = labels_;
  p.sizes = sizes_;
  p.med = med_;
  p.best = best_;
  p.raw_disp = raw_disp_;
  p.raw_conf = raw_conf_;
  p.right_best = right_best_;
  p.disparity = disparity;
  p.disparity_pitch = disparity_pitch;
  p.confidence = confidence;
  p.confidence_pitch = confidence_pitch;
  DC_CUDA_TRY_LAUNCH(detail::launch_post(p, stream), stream);
  DC_CUDA_TRY(mark(5));
  return Status::ok();
}

GpuSgm::Intermediates GpuSgm::intermediates() const {
  Intermediates i;
  i.census_left = census_l_;
  i.census_right = census_r_;
  i.forward_sum = sum_;
  i.backward_sum = sum_b_;
  i.best = best_;
  i.raw_disparity = raw_disp_;
  i.raw_confidence = raw_conf_;
  i.right_best = right_best_;
  for (int d = 0; d < 8; ++d) i.path_costs[d] = pathvol_[d];
  i.path_bytes = pathvol_[0] ? path_bytes_ : 0;
  return i;
}

Status compute_cost_volume(const std::uint64_t* census_left, const std::uint64_t* census_right, int width,
                           int height, int min_disparity, int n, int max_cost, std::uint8_t* cost,
                           cudaStream_t stream) {
  DC_CUDA_TRY_LAUNCH(detail::launch_cost_volume(census_left, census_right, width, height, min_disparity, n, max_cost,
                                                cost, stream),
                     stream);
  return Status::ok();
}

Status remap_bilinear(const DeviceImage& in, const float* map_x, const float* map_y, std::size_t map_pitch,
                      void* out, std::size_t out_pitch, int out_width, int out_height, cudaStream_t stream) {
  if (!in.data || in.width < 1 || in.height < 1 || !map_x || !map_y || !out || out_width < 1 || out_height < 1)
    return {StatusCode::kInvalidArgument, "cuda remap: empty input, maps or output"};
  DC_CUDA_TRY_LAUNCH(detail::launch_remap(in.data, in.pitch_bytes, in.type, in.width, in.height, map_x, map_y,
                                          map_pitch, out, out_pitch, out_width, out_height, stream),
                     stream);
  return Status::ok();
}

}  // namespace depthcue::cuda::stereo
