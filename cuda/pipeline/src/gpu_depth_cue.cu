// GpuDepthCue: buffers, the per-frame sequence and its CUDA graph.
// See depthcue/cuda/gpu_depth_cue.h.
#include "depthcue/cuda/gpu_depth_cue.h"

#include <cuda_runtime.h>

#include <cstring>
#include <string>

#include "depthcue/cuda/cuda_check.h"
#include "depthcue/fill_median.h"
#include "depthcue/pixel_formulas.h"
#include "stage_common.h"

#ifndef DEPTHCUE_CUDA_ARCHS
#define DEPTHCUE_CUDA_ARCHS "?"
#endif

namespace depthcue::cuda {

namespace detail {
cudaError_t probe_kernel_image();  // joint_level.cu
}  // namespace detail

// Everything a captured graph bakes in: buffers, sizes and the values the kernels
// take as arguments. Built in zeroed memory and compared bytewise.
struct GpuDepthCue::GraphKey {
  const void* in_rgb;
  const void* in_disp;
  void* out_rgb;
  void* out_disp;
  std::ptrdiff_t in_rgb_stride, in_disp_stride, out_rgb_stride, out_disp_stride;
  int width, height;
  int levels;
  unsigned effects;
  int range_exp;
  float sigma_image, sigma_disparity, epsilon;
  DofModel dof;
  float gamma[kMaxLevels];
  float rho, xi;
  int refinement;
  FillMedianParams fill_median;
};

std::unique_ptr<GpuDepthCue> GpuDepthCue::create(Status* why) {
  *why = Status::ok();
  int count = 0;
  cudaError_t e = cudaGetDeviceCount(&count);
  if (e != cudaSuccess || count == 0) {
    const std::string reason = e != cudaSuccess ? std::string(cudaGetErrorName(e)) + ": " + cudaGetErrorString(e)
                                                : std::string("the driver reports no device");
    (void)cudaGetLastError();  // clear the error so later CUDA calls start clean
    *why = {StatusCode::kUnavailable, "no usable CUDA device (" + reason + ")"};
    return nullptr;
  }
  std::unique_ptr<GpuDepthCue> g(new GpuDepthCue);
  int dev = 0;
  cudaDeviceProp prop{};
  e = cudaGetDevice(&dev);
  if (e == cudaSuccess) e = cudaGetDeviceProperties(&prop, dev);
  if (e != cudaSuccess) {
    (void)cudaGetLastError();
    *why = {StatusCode::kUnavailable,
            std::string("cannot query the CUDA device: ") + cudaGetErrorName(e) + ": " + cudaGetErrorString(e)};
    return nullptr;
  }
  g->device_.ordinal = dev;
  g->device_.name = prop.name;
  g->device_.sm_major = prop.major;
  g->device_.sm_minor = prop.minor;
  g->device_.multiprocessors = prop.multiProcessorCount;
  g->device_.global_memory_bytes = prop.totalGlobalMem;
  g->device_.l2_bytes = prop.l2CacheSize;
  e = detail::probe_kernel_image();
  if (e != cudaSuccess) {
    (void)cudaGetLastError();
    *why = {StatusCode::kUnavailable, "CUDA device " + std::to_string(dev) + " (" + prop.name + ", sm_" +
                                          std::to_string(prop.major) + std::to_string(prop.minor) +
                                          ") cannot run this build's kernels (built for sm " DEPTHCUE_CUDA_ARCHS
                                          "): " + cudaGetErrorName(e)};
    return nullptr;
  }
  auto fail = [&](const Status& s) {
    *why = {StatusCode::kUnavailable, "CUDA device " + std::to_string(dev) + " (" + prop.name +
                                          ") is not usable: " + s.message()};
    return nullptr;
  };
  if (Status s = upload_srgb_table(); !s) return fail(s);
  if (cudaStreamCreateWithFlags(&g->capture_stream_, cudaStreamNonBlocking) != cudaSuccess) {
    (void)cudaGetLastError();
    return fail({StatusCode::kInternal, "cudaStreamCreateWithFlags failed"});
  }
  for (auto& ev : g->events_) {
    if (cudaEventCreate(&ev) != cudaSuccess) {
      (void)cudaGetLastError();
      return fail({StatusCode::kInternal, "cudaEventCreate failed"});
    }
  }
  return g;
}

GpuDepthCue::~GpuDepthCue() {
  release();
  // Destruction cannot report errors; the calls below fail only on a broken context.
  for (auto& ev : events_)
    if (ev) (void)cudaEventDestroy(ev);
  if (capture_stream_) (void)cudaStreamDestroy(capture_stream_);
}

void GpuDepthCue::release() {
  if (graph_exec_) (void)cudaGraphExecDestroy(graph_exec_);
  graph_exec_ = nullptr;
  graph_key_.reset();
  if (arena_) (void)cudaFree(arena_);
  arena_ = nullptr;
  arena_bytes_ = 0;
  std::memset(lab_, 0, sizeof lab_);
  std::memset(gauss_, 0, sizeof gauss_);
  std::memset(udisp_, 0, sizeof udisp_);
  row_has_ = nullptr;
  fill_tables_ = nullptr;
  fill_tables_valid_ = false;
  geom_ = {};
  events_valid_ = false;
}

Status GpuDepthCue::configure(int width, int height) {
  if (width <= 0 || height <= 0)
    return {StatusCode::kInvalidArgument, "configure: frame size " + std::to_string(width) + "x" +
                                              std::to_string(height) + " must be positive"};
  if (arena_ && width == geom_.width && height == geom_.height) return Status::ok();
  // The previous frame's graph may still be running on some stream.
  DC_CUDA_TRY(cudaDeviceSynchronize());
  release();
  const std::ptrdiff_t pitch = frame_pitch(width);
  const std::size_t pixels = static_cast<std::size_t>(pitch) * static_cast<std::size_t>(height);
  constexpr int kLevelPlanes = (kMaxLevels + 1) + kMaxLevels;  // c_0..c_8, g_1..g_8
  // The planes, then the fill-median's row flags and weight tables.
  const std::size_t planes = pixels * (kLevelPlanes * sizeof(PixelLabD) + 2 * sizeof(float));
  // A flag a row and the fill median's work counter (launch_fill_median's scratch).
  const std::size_t rows_bytes = ((static_cast<std::size_t>(height) + 1) * sizeof(int) + 255) / 256 * 256;
  const std::size_t bytes = planes + rows_bytes + sizeof(FillMedianTables);
  const cudaError_t e = cudaMalloc(&arena_, bytes);
  if (e != cudaSuccess) {
    (void)cudaGetLastError();
    arena_ = nullptr;
    return {StatusCode::kInternal, "configure: cannot allocate " + std::to_string(bytes >> 20) +
                                       " MiB of device memory for " + std::to_string(width) + "x" +
                                       std::to_string(height) + " frames: " + cudaGetErrorString(e)};
  }
  arena_bytes_ = bytes;
  auto* p = static_cast<PixelLabD*>(arena_);
  for (auto& lv : lab_) {
    lv = p;
    p += pixels;
  }
  for (int l = 1; l <= kMaxLevels; ++l) {
    gauss_[l] = p;
    p += pixels;
  }
  auto* f = reinterpret_cast<float*>(p);
  for (auto& u : udisp_) {
    u = f;
    f += pixels;
  }
  row_has_ = reinterpret_cast<int*>(static_cast<unsigned char*>(arena_) + planes);
  fill_tables_ = reinterpret_cast<FillMedianTables*>(static_cast<unsigned char*>(arena_) + planes + rows_bytes);
  fill_tables_valid_ = false;
  geom_ = {width, height, pitch};
  return Status::ok();
}

PixelLabD* GpuDepthCue::image_level(int i) const {
  if (i < 0 || i > kMaxLevels) return nullptr;
  return lab_[i];
}

PixelLabD* GpuDepthCue::gauss_level(int i) const {
  if (i == 0) return lab_[0];
  if (i < 0 || i > kMaxLevels) return nullptr;
  return gauss_[i];
}

FloatPlane GpuDepthCue::refined_disparity(int levels) const {
  if (levels < 1 || levels > kMaxLevels || lab_[levels] == nullptr) return {};
  return {&lab_[levels]->d, geom_.pitch * 4, 4};
}

const float* GpuDepthCue::unweighted_disparity_coarse(int levels) const {
  if (levels < 1 || levels > kMaxLevels) return nullptr;
  return udisp_[(levels - 1) & 1];
}

Status GpuDepthCue::enqueue_to_lab(const FrameInput& in, cudaStream_t stream) {
  if (!arena_) return {StatusCode::kFailedPrecondition, "to_lab: configure() was not called"};
  return launch_srgb8_to_lab(in.rgb, in.disparity, geom_, lab_[0], stream);
}

Status GpuDepthCue::enqueue_decompose_level(const Params& p, int i, bool with_unweighted_image,
                                            cudaStream_t stream) {
  if (!arena_) return {StatusCode::kFailedPrecondition, "decompose: configure() was not called"};
  if (i < 0 || i >= kMaxLevels)
    return {StatusCode::kInvalidArgument, "decompose: level = " + std::to_string(i) + " is out of range [0, " +
                                              std::to_string(kMaxLevels - 1) + "]"};
  return launch_joint_level(geom_, i, p.sigma_image, p.sigma_disparity, p.epsilon, lab_[i], lab_[i + 1],
                            with_unweighted_image ? gauss_level(i) : nullptr,
                            with_unweighted_image ? gauss_level(i + 1) : nullptr, stream, range_exp_);
}

Status GpuDepthCue::enqueue_decompose(const Params& p, bool with_unweighted_image, cudaStream_t stream) {
  if (p.levels < 1 || p.levels > kMaxLevels)
    return {StatusCode::kInvalidArgument, "decompose: levels = " + std::to_string(p.levels) +
                                              " is out of range [1, " + std::to_string(kMaxLevels) + "]"};
  for (int i = 0; i < p.levels; ++i)
    if (Status s = enqueue_decompose_level(p, i, with_unweighted_image, stream); !s) return s;
  return Status::ok();
}

Status GpuDepthCue::enqueue_unweighted_disparity(const Params& p, cudaStream_t stream) {
  if (!arena_) return {StatusCode::kFailedPrecondition, "unweighted_disparity: configure() was not called"};
  if (p.levels < 1 || p.levels > kMaxLevels)
    return {StatusCode::kInvalidArgument, "unweighted_disparity: levels out of range"};
  for (int i = 0; i < p.levels; ++i) {
    const FloatPlane u_in = i == 0 ? refined_disparity(p.levels) : FloatPlane{udisp_[(i - 1) & 1], geom_.pitch, 1};
    if (Status s = launch_unweighted_masked_level(geom_, i, u_in, udisp_[i & 1], stream); !s) return s;
  }
  return Status::ok();
}

Status GpuDepthCue::enqueue_recompose(const Params& p, const FrameOutput& out, cudaStream_t stream,
                                      PixelLabD* lab_out) {
  if (!arena_) return {StatusCode::kFailedPrecondition, "recompose: configure() was not called"};
  if (p.levels < 1 || p.levels > kMaxLevels)
    return {StatusCode::kInvalidArgument, "recompose: levels out of range"};
  RecomposeLevels lv;
  lv.levels = p.levels;
  for (int l = 0; l <= p.levels; ++l) {
    lv.c[l] = image_level(l);
    lv.g[l] = gauss_level(l);
  }
  lv.U_c = unweighted_disparity_coarse(p.levels);
  return launch_recompose(geom_, lv, p, out.rgb, out.refined_disparity, lab_out, stream);
}

Status GpuDepthCue::enqueue_frame(const FrameInput& in, const Params& p, const FrameOutput& out,
                                  cudaStream_t stream, bool capturing) {
  auto mark = [&](int k) -> Status {
    if (capturing) {
      DC_CUDA_TRY(cudaEventRecordWithFlags(events_[k], stream, cudaEventRecordExternal));
    } else {
      DC_CUDA_TRY(cudaEventRecord(events_[k], stream));
    }
    return Status::ok();
  };
  const EffectSwitches& e = p.effects;
  // The unweighted image levels are needed by the DOF only.
  const bool gauss = e.dof;
  if (Status s = mark(0); !s) return s;
  if (Status s = enqueue_to_lab(in, stream); !s) return s;
  if (Status s = mark(1); !s) return s;
  if (Status s = enqueue_decompose(p, gauss, stream); !s) return s;
  if (p.refinement == Refinement::kFillMedian) {
    // D_c from the fill median instead of the joint pass (udisp_[0] is free until
    // the unweighted disparity pass writes it).
    if (Status s = launch_fill_median(geom_, lab_[0], in.rgb, fill_tables_, p.fill_median.radius, udisp_[0], row_has_,
                                      lab_[p.levels], stream);
        !s)
      return s;
  }
  if (Status s = mark(2); !s) return s;
  if (Status s = enqueue_unweighted_disparity(p, stream); !s) return s;
  if (Status s = mark(3); !s) return s;
  if (Status s = enqueue_recompose(p, out, stream); !s) return s;
  return mark(4);
}

Status GpuDepthCue::run(const FrameInput& in, const Params& params, const FrameOutput& out,
                        cudaStream_t stream) {
  if (Status s = validate(params); !s) return s;
  if (Status s = check_frame(in, out); !s) return s;
  if (!arena_) return {StatusCode::kFailedPrecondition, "run: configure() was not called"};
  if (!in.rgb.same_size(geom_.width, geom_.height))
    return {StatusCode::kInvalidArgument, "run: frame is " + std::to_string(in.rgb.width) + "x" +
                                              std::to_string(in.rgb.height) + ", configured for " +
                                              std::to_string(geom_.width) + "x" +
                                              std::to_string(geom_.height)};
  events_valid_ = false;
  if (params.refinement == Refinement::kFillMedian)
    if (Status s = upload_fill_median_tables(params, stream); !s) return s;
  if (!use_graph_) {
    if (Status s = enqueue_frame(in, params, out, stream, false); !s) return s;
    events_valid_ = true;
    return Status::ok();
  }

  GraphKey key;
  std::memset(static_cast<void*>(&key), 0, sizeof key);
  key.in_rgb = in.rgb.data;
  key.in_disp = in.disparity.data;
  key.out_rgb = out.rgb.data;
  key.out_disp = out.refined_disparity.empty() ? nullptr : out.refined_disparity.data;
  key.in_rgb_stride = in.rgb.stride;
  key.in_disp_stride = in.disparity.stride;
  key.out_rgb_stride = out.rgb.stride;
  key.out_disp_stride = out.refined_disparity.empty() ? 0 : out.refined_disparity.stride;
  key.width = geom_.width;
  key.height = geom_.height;
  key.levels = params.levels;
  key.range_exp = static_cast<int>(range_exp_);
  key.effects = (params.effects.dof ? 1u : 0u) | (params.effects.local_contrast ? 2u : 0u) |
                (params.effects.depth_usm ? 4u : 0u) | (params.effects.desaturation ? 8u : 0u);
  key.sigma_image = params.sigma_image;
  key.sigma_disparity = params.sigma_disparity;
  key.epsilon = params.epsilon;
  key.dof = make_dof_model(params);
  for (int l = 0; l < kMaxLevels; ++l) key.gamma[l] = params.gamma[l];
  key.rho = params.rho;
  key.xi = params.xi;
  key.refinement = static_cast<int>(params.refinement);
  key.fill_median = params.fill_median;

  if (!graph_exec_ || !graph_key_ || std::memcmp(&key, graph_key_.get(), sizeof key) != 0) {
    // (Re)capture. Nothing runs while capturing; the launches become graph nodes.
    DC_CUDA_TRY(cudaStreamBeginCapture(capture_stream_, cudaStreamCaptureModeThreadLocal));
    const Status st = enqueue_frame(in, params, out, capture_stream_, true);
    cudaGraph_t graph = nullptr;
    const cudaError_t end = cudaStreamEndCapture(capture_stream_, &graph);
    if (!st) {
      if (graph) (void)cudaGraphDestroy(graph);
      (void)cudaGetLastError();
      return st;
    }
    DC_CUDA_TRY(end);
    bool updated = false;
    // The graph's shape (kernel count and functions) depends on the level count,
    // the unweighted pass (DOF on) and the exp; only a same-shape graph can be
    // updated in place (cudaGraphExecUpdate rejects anything else).
    const bool same_shape = graph_key_ && graph_key_->levels == key.levels &&
                            graph_key_->range_exp == key.range_exp && graph_key_->refinement == key.refinement &&
                            ((graph_key_->effects ^ key.effects) & 1u) == 0;
    if (graph_exec_ && !same_shape) {
      (void)cudaGraphExecDestroy(graph_exec_);
      graph_exec_ = nullptr;
    }
    if (graph_exec_) {
      cudaGraphExecUpdateResultInfo info{};
      if (cudaGraphExecUpdate(graph_exec_, graph, &info) == cudaSuccess) {
        updated = true;
      } else {
        (void)cudaGetLastError();  // topology changed (e.g. levels): instantiate anew
        (void)cudaGraphExecDestroy(graph_exec_);
        graph_exec_ = nullptr;
      }
    }
    if (!updated) {
      const cudaError_t ie = cudaGraphInstantiate(&graph_exec_, graph, 0);
      if (ie != cudaSuccess) {
        graph_exec_ = nullptr;
        (void)cudaGraphDestroy(graph);
        return detail::cuda_status(ie, "cudaGraphInstantiate", __FILE__, __LINE__);
      }
    }
    DC_CUDA_TRY(cudaGraphDestroy(graph));
    if (!graph_key_) graph_key_.reset(new GraphKey);
    std::memcpy(static_cast<void*>(graph_key_.get()), &key, sizeof key);
  }
  DC_CUDA_TRY(cudaGraphLaunch(graph_exec_, stream));
  events_valid_ = true;
  return Status::ok();
}

Status GpuDepthCue::upload_fill_median_tables(const Params& p, cudaStream_t stream) {
  const FillMedianParams& f = p.fill_median;
  if (fill_tables_valid_ && f.radius == fill_for_.radius && f.sigma_color == fill_for_.sigma_color &&
      f.sigma_space == fill_for_.sigma_space)
    return Status::ok();
  if (!fill_host_) fill_host_ = std::make_unique<FillMedianTables>();
  make_fill_median_tables(f.radius, f.sigma_color, f.sigma_space, fill_host_.get());
  // Stream-ordered: frames already on the stream read the old tables, later ones
  // the new; a pageable source is staged before the call returns, so the host
  // copy may change again at once.
  DC_CUDA_TRY(cudaMemcpyAsync(fill_tables_, fill_host_.get(), sizeof(FillMedianTables), cudaMemcpyHostToDevice, stream));
  fill_for_ = f;
  fill_tables_valid_ = true;
  return Status::ok();
}

Status GpuDepthCue::enqueue_fill_median(const FrameInput& in, const Params& p, cudaStream_t stream) {
  if (!arena_) return {StatusCode::kFailedPrecondition, "fill_median: configure() was not called"};
  if (p.levels < 1 || p.levels > kMaxLevels)
    return {StatusCode::kInvalidArgument, "fill_median: levels out of range"};
  if (Status s = upload_fill_median_tables(p, stream); !s) return s;
  return launch_fill_median(geom_, lab_[0], in.rgb, fill_tables_, p.fill_median.radius, udisp_[0], row_has_,
                            lab_[p.levels], stream);
}

Status GpuDepthCue::stage_times(StageTimes* out) const {
  if (!events_valid_) return {StatusCode::kFailedPrecondition, "stage_times: no frame has run"};
  float t[4];
  for (int k = 0; k < 4; ++k) DC_CUDA_TRY(cudaEventElapsedTime(&t[k], events_[k], events_[k + 1]));
  out->to_lab_ms = t[0];
  out->decompose_ms = t[1];
  out->unweighted_disparity_ms = t[2];
  out->recompose_ms = t[3];
  DC_CUDA_TRY(cudaEventElapsedTime(&out->total_ms, events_[0], events_[4]));
  return Status::ok();
}

}  // namespace depthcue::cuda
