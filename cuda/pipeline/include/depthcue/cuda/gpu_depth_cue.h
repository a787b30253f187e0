// depthcue: the depth-cue pipeline on the GPU, device memory in and out.
//
// GpuDepthCue owns the work buffers of one frame size (every level of the four
// decompositions, sized for kMaxLevels) and runs a frame as one CUDA graph:
//
//   to_lab                 8-bit sRGB -> Lab c_0, disparity sanitised -> D_0 (one
//                          16-byte pixel (L, a, b, D) per level, stages.h)
//   decompose              per level i: joint pass c_i, D_i, g_i -> c_{i+1}, D_{i+1}, g_{i+1}
//                          (edge-avoiding image, gap filling + outline refinement of the
//                          disparity, unweighted image; the image weights are shared)
//   fill_median            Refinement::kFillMedian (the default): D_c from D_0 and the
//                          input image instead (fill_median.cu)
//   unweighted_disparity   per level: masked B-spline of D_c -> U_c
//   recompose              DOF, blur-discontinuity removal, local contrast, blend,
//                          depth unsharp mask, desaturation, Lab -> 8-bit sRGB, D_c out
//
// Contract (CUTLASS style): configure() allocates (synchronous, not per frame);
// run() checks its arguments, enqueues the frame on the caller's stream and
// returns: no allocation, no synchronisation, every CUDA call checked. The graph
// is captured on the first run() and again only when something it bakes in
// changes (buffers, sizes, levels, parameters); a re-capture updates the
// executable graph in place (cudaGraphExecUpdate). Inputs must stay valid and
// unmodified, and outputs untouched, until the stream has passed the frame.
//
// Thread-safety: thread-bound (one thread enqueues at a time; frames on one
// stream at a time). Separate objects may run concurrently.
#pragma once

#include <cuda_runtime_api.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "depthcue/cuda/stages.h"
#include "depthcue/fill_median.h"
#include "depthcue/image.h"
#include "depthcue/params.h"
#include "depthcue/pipeline.h"
#include "depthcue/status.h"

namespace depthcue::cuda {

/// The device a GpuDepthCue runs on.
struct DeviceInfo {
  int ordinal = -1;
  std::string name;        ///< e.g. "NVIDIA H100 80GB HBM3"
  int sm_major = 0, sm_minor = 0;
  int multiprocessors = 0;
  std::size_t global_memory_bytes = 0;
  int l2_bytes = 0;
};

/// Device time of each stage of the last run(), in ms (from CUDA events recorded
/// inside the graph). Valid once the stream has passed the frame.
struct StageTimes {
  float to_lab_ms = 0, decompose_ms = 0, unweighted_disparity_ms = 0, recompose_ms = 0, total_ms = 0;
};

class GpuDepthCue {
 public:
  /// Binds to the current CUDA device. Null and *why = kUnavailable (naming the
  /// reason) when there is no usable device or this build has no kernels for it.
  static std::unique_ptr<GpuDepthCue> create(Status* why);
  ~GpuDepthCue();
  GpuDepthCue(const GpuDepthCue&) = delete;
  GpuDepthCue& operator=(const GpuDepthCue&) = delete;

  const DeviceInfo& device() const { return device_; }

  /// Allocates the buffers for width x height frames (any levels up to kMaxLevels).
  /// Synchronous. Another size reallocates. kInvalidArgument for a size <= 0,
  /// kInternal (naming the size) when the device memory runs out.
  Status configure(int width, int height);
  int width() const { return geom_.width; }
  int height() const { return geom_.height; }
  PlaneGeometry geometry() const { return geom_; }

  /// One frame, device memory in and out (FrameInput/FrameOutput views hold device
  /// pointers here). Checks params (validate()) and sizes first; on error nothing
  /// is enqueued. The frame size must be the configured one.
  Status run(const FrameInput& in, const Params& params, const FrameOutput& out, cudaStream_t stream);

  /// true (default): run() launches a captured CUDA graph; false: plain launches
  /// on the stream (for comparison in the benchmark).
  void set_graph_enabled(bool on) { use_graph_ = on; }
  /// The exp of the range weights (stages.h; default kHardware). Takes effect at
  /// the next run() (a re-capture).
  void set_range_exp(RangeExp e) { range_exp_ = e; }
  RangeExp range_exp() const { return range_exp_; }
  /// Stage device times of the last run() (call after the stream passed it).
  Status stage_times(StageTimes* out) const;

  // --- Stage by stage (tests, benchmark): plain launches on `stream`, the same
  // buffers as run(). Each checks that configure() was called.
  Status enqueue_to_lab(const FrameInput& in, cudaStream_t stream);
  /// All joint levels for params.levels; with_unweighted_image = false skips the
  /// unweighted image decomposition (the benchmark isolates its cost that way).
  Status enqueue_decompose(const Params& params, bool with_unweighted_image, cudaStream_t stream);
  /// One joint level i (0 <= i < kMaxLevels) on the same buffers: reads c_i, D_i, g_i,
  /// writes c_{i+1}, D_{i+1}, g_{i+1} (the benchmark times the levels one by one).
  Status enqueue_decompose_level(const Params& params, int level, bool with_unweighted_image,
                                 cudaStream_t stream);
  /// Refinement::kFillMedian: D_c (the d of c_levels) from D_0 and the input image,
  /// over what the joint pass left there; uploads the weight tables when the
  /// window changed (stream-ordered). After enqueue_to_lab and enqueue_decompose.
  Status enqueue_fill_median(const FrameInput& in, const Params& params, cudaStream_t stream);
  Status enqueue_unweighted_disparity(const Params& params, cudaStream_t stream);
  Status enqueue_recompose(const Params& params, const FrameOutput& out, cudaStream_t stream,
                           PixelLabD* lab_out = nullptr);

  // --- Device views of the internal planes (valid until the next enqueue).
  PixelLabD* image_level(int i) const;  ///< c_i and D_i, i in [0, kMaxLevels]
  PixelLabD* gauss_level(int i) const;  ///< g_i (g_0 is c_0)
  FloatPlane refined_disparity(int levels) const;              ///< D_c (the d of c_levels)
  const float* unweighted_disparity_coarse(int levels) const;  ///< U_c after `levels` levels

 private:
  GpuDepthCue() = default;
  Status enqueue_frame(const FrameInput& in, const Params& params, const FrameOutput& out,
                       cudaStream_t stream, bool capturing);
  void release();
  Status upload_fill_median_tables(const Params& params, cudaStream_t stream);

  DeviceInfo device_;
  PlaneGeometry geom_;
  void* arena_ = nullptr;              // every frame plane, one allocation
  std::size_t arena_bytes_ = 0;
  PixelLabD* lab_[kMaxLevels + 1] = {};    // c_0..c_N with D_0..D_N
  PixelLabD* gauss_[kMaxLevels + 1] = {};  // g_1..g_N (g_0 = c_0)
  float* udisp_[2] = {};                   // U ping-pong (udisp_[0] also the fill median's fill)
  int* row_has_ = nullptr;                 // fill median: a flag a row and its work counter
  FillMedianTables* fill_tables_ = nullptr;         // fill median: device tables
  std::unique_ptr<FillMedianTables> fill_host_;     // ... and their host copy
  FillMedianParams fill_for_{};                     // the window they are for
  bool fill_tables_valid_ = false;

  bool use_graph_ = true;
  RangeExp range_exp_ = RangeExp::kHardware;
  cudaStream_t capture_stream_ = nullptr;
  cudaGraphExec_t graph_exec_ = nullptr;
  struct GraphKey;                         // what a captured graph bakes in
  std::unique_ptr<GraphKey> graph_key_;
  cudaEvent_t events_[5] = {};
  bool events_valid_ = false;
};

}  // namespace depthcue::cuda
