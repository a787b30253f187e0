// The CUDA backend behind DepthCuePipeline: host frames in and out (see
// depthcue/cuda/cuda_pipeline.h), registered as the `cuda` backend of make_pipeline.
#include "depthcue/cuda/cuda_pipeline.h"

#include <cuda_runtime_api.h>

#include <string>

#include "depthcue/backends.h"
#include "depthcue/cuda/cuda_check.h"
#include "depthcue/cuda/gpu_depth_cue.h"

namespace depthcue::cuda {
namespace {

class CudaPipeline final : public DepthCuePipeline {
 public:
  explicit CudaPipeline(std::unique_ptr<GpuDepthCue> gpu) : gpu_(std::move(gpu)) {}
  ~CudaPipeline() override {
    // Destruction cannot report errors; these fail only on a broken context.
    if (stream_) (void)cudaStreamSynchronize(stream_);
    free_buffers();
    for (auto& ev : ev_)
      if (ev) (void)cudaEventDestroy(ev);
    if (stream_) (void)cudaStreamDestroy(stream_);
  }

  Status init() {
    DC_CUDA_TRY(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
    for (auto& ev : ev_) DC_CUDA_TRY(cudaEventCreate(&ev));
    return Status::ok();
  }

  const char* name() const override { return "cuda"; }


 protected:
  Status allocate(int width, int height) override {
    if (width == width_ && height == height_) return Status::ok();
    DC_CUDA_TRY(cudaStreamSynchronize(stream_));
    free_buffers();
    if (Status s = gpu_->configure(width, height); !s) return s;
    rgb_pitch_ = (static_cast<std::size_t>(width) * 3 + 127) / 128 * 128;
    disp_pitch_ = static_cast<std::size_t>(frame_pitch(width));
    const std::size_t rgb_bytes = rgb_pitch_ * static_cast<std::size_t>(height);
    const std::size_t disp_bytes = disp_pitch_ * sizeof(float) * static_cast<std::size_t>(height);
    for (auto* p : {&in_rgb_, &out_rgb_}) {
      if (cudaMalloc(p, rgb_bytes) != cudaSuccess) return oom(width, height);
    }
    for (auto* p : {&in_disp_, &out_disp_}) {
      if (cudaMalloc(p, disp_bytes) != cudaSuccess) return oom(width, height);
    }
    width_ = width;
    height_ = height;
    return Status::ok();
  }

  Status run(const FrameInput& in, const Params& params, const FrameOutput& out, FrameTimings* timings) override {
    const int w = in.rgb.width, h = in.rgb.height;
    if (w != width_ || h != height_) {
      if (Status s = configure(w, h); !s) return s;
    }
    const auto rgb_row = static_cast<std::size_t>(w) * 3;
    const auto disp_row = static_cast<std::size_t>(w) * sizeof(float);
    DC_CUDA_TRY(cudaEventRecord(ev_[0], stream_));
    DC_CUDA_TRY(cudaMemcpy2DAsync(in_rgb_, rgb_pitch_, in.rgb.data, static_cast<std::size_t>(in.rgb.stride),
                                  rgb_row, h, cudaMemcpyHostToDevice, stream_));
    DC_CUDA_TRY(cudaMemcpy2DAsync(in_disp_, disp_pitch_ * sizeof(float), in.disparity.data,
                                  static_cast<std::size_t>(in.disparity.stride) * sizeof(float), disp_row, h,
                                  cudaMemcpyHostToDevice, stream_));
    DC_CUDA_TRY(cudaEventRecord(ev_[1], stream_));
    const FrameInput din{{static_cast<const std::uint8_t*>(in_rgb_), w, h, 3, static_cast<std::ptrdiff_t>(rgb_pitch_)},
                         {static_cast<const float*>(in_disp_), w, h, 1, static_cast<std::ptrdiff_t>(disp_pitch_)}};
    const bool want_disp = !out.refined_disparity.empty();
    FrameOutput dout;
    dout.rgb = {static_cast<std::uint8_t*>(out_rgb_), w, h, 3, static_cast<std::ptrdiff_t>(rgb_pitch_)};
    if (want_disp)
      dout.refined_disparity = {static_cast<float*>(out_disp_), w, h, 1, static_cast<std::ptrdiff_t>(disp_pitch_)};
    if (Status s = gpu_->run(din, params, dout, stream_); !s) return s;
    DC_CUDA_TRY(cudaEventRecord(ev_[2], stream_));
    DC_CUDA_TRY(cudaMemcpy2DAsync(out.rgb.data, static_cast<std::size_t>(out.rgb.stride), out_rgb_, rgb_pitch_,
                                  rgb_row, h, cudaMemcpyDeviceToHost, stream_));
    if (want_disp)
      DC_CUDA_TRY(cudaMemcpy2DAsync(out.refined_disparity.data,
                                    static_cast<std::size_t>(out.refined_disparity.stride) * sizeof(float),
                                    out_disp_, disp_pitch_ * sizeof(float), disp_row, h,
                                    cudaMemcpyDeviceToHost, stream_));
    DC_CUDA_TRY(cudaEventRecord(ev_[3], stream_));
    // The interface returns with the outputs written: the one wait per frame.
    DC_CUDA_TRY(cudaStreamSynchronize(stream_));
    if (timings) {
      float up = 0, down = 0;
      DC_CUDA_TRY(cudaEventElapsedTime(&up, ev_[0], ev_[1]));
      DC_CUDA_TRY(cudaEventElapsedTime(&down, ev_[2], ev_[3]));
      StageTimes st;
      if (Status s = gpu_->stage_times(&st); !s) return s;
      timings->add("upload", up);
      timings->add("to_lab", st.to_lab_ms);
      timings->add("decompose", st.decompose_ms);
      timings->add("unweighted_disparity", st.unweighted_disparity_ms);
      timings->add("recompose", st.recompose_ms);
      timings->add("download", down);
    }
    return Status::ok();
  }

 private:
  Status oom(int w, int h) {
    (void)cudaGetLastError();
    free_buffers();
    return {StatusCode::kInternal, "cannot allocate device frame buffers for " + std::to_string(w) + "x" +
                                       std::to_string(h)};
  }
  void free_buffers() {
    for (void** p : {&in_rgb_, &in_disp_, &out_rgb_, &out_disp_}) {
      if (*p) (void)cudaFree(*p);
      *p = nullptr;
    }
    width_ = height_ = 0;
  }

  std::unique_ptr<GpuDepthCue> gpu_;
  cudaStream_t stream_ = nullptr;
  cudaEvent_t ev_[4] = {};
  void* in_rgb_ = nullptr;
  void* in_disp_ = nullptr;
  void* out_rgb_ = nullptr;
  void* out_disp_ = nullptr;
  std::size_t rgb_pitch_ = 0;   // bytes
  std::size_t disp_pitch_ = 0;  // elements
  int width_ = 0, height_ = 0;
};

}  // namespace

std::unique_ptr<DepthCuePipeline> make_cuda_pipeline(Status* why) {
  Status local;
  Status* w = why ? why : &local;
  auto gpu = GpuDepthCue::create(w);
  if (!gpu) return nullptr;
  auto p = std::make_unique<CudaPipeline>(std::move(gpu));
  if (Status s = p->init(); !s) {
    *w = {StatusCode::kUnavailable, "CUDA backend: " + s.message()};
    return nullptr;
  }
  *w = Status::ok();
  return p;
}

}  // namespace depthcue::cuda

// Kept in every program that links depthcue_cuda_pipeline by
// `-Wl,--undefined=depthcue_pipeline_cuda_backend` (CMake), as cuda/stereo keeps
// its matcher's registration.
extern "C" {
extern const bool depthcue_pipeline_cuda_backend;
const bool depthcue_pipeline_cuda_backend =
    depthcue::register_pipeline_backend(depthcue::Backend::kCuda, &depthcue::cuda::make_cuda_pipeline);
}
