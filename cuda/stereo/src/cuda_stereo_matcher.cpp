// The `cuda` stereo backend: host images in, host maps out, GpuSgm in between.
#include <cstring>

#include "depthcue/cuda/cuda_check.h"
#include "depthcue/cuda/stereo/gpu_sgm.h"
#include "depthcue/stereo/stereo_matcher.h"

namespace depthcue::cuda::stereo {
namespace {

using depthcue::stereo::MatchTimings;
using depthcue::stereo::StereoImage;
using depthcue::stereo::StereoMatcher;

class CudaMatcher final : public StereoMatcher {
 public:
  explicit CudaMatcher(const SgmParams& p) : params_(p) {}
  ~CudaMatcher() override { free_io(); }
  const char* name() const override { return "cuda"; }
  const SgmParams& params() const override { return params_; }

  Status prepare(int width, int height) override { return prepare(width, height, PixelType::kGrey8); }


 protected:
  Status match(const StereoImage& left, const StereoImage& right, ImageView<float> disparity,
               ImageView<float> confidence, double* device_ms) override {
    if (Status s = prepare(left.width, left.height, left.type); !s) return s;
    const std::size_t row = static_cast<std::size_t>(left.width) * depthcue::stereo::bytes_per_pixel(left.type);
    DC_CUDA_TRY(cudaMemcpy2DAsync(in_[0], in_pitch_, left.data, left.stride_bytes, row, left.height,
                                  cudaMemcpyHostToDevice, stream_));
    DC_CUDA_TRY(cudaMemcpy2DAsync(in_[1], in_pitch_, right.data, right.stride_bytes, row, right.height,
                                  cudaMemcpyHostToDevice, stream_));
    DC_CUDA_TRY(cudaEventRecord(ev_[0], stream_));
    const DeviceImage l{in_[0], in_pitch_, left.width, left.height, left.type};
    const DeviceImage r{in_[1], in_pitch_, right.width, right.height, right.type};
    if (Status s = sgm_.run(l, r, out_[0], out_pitch_, confidence.empty() ? nullptr : out_[1], out_pitch_, stream_);
        !s)
      return s;
    DC_CUDA_TRY(cudaEventRecord(ev_[1], stream_));
    DC_CUDA_TRY(cudaMemcpy2DAsync(disparity.data, disparity.stride * sizeof(float), out_[0], out_pitch_,
                                  left.width * sizeof(float), left.height, cudaMemcpyDeviceToHost, stream_));
    if (!confidence.empty())
      DC_CUDA_TRY(cudaMemcpy2DAsync(confidence.data, confidence.stride * sizeof(float), out_[1], out_pitch_,
                                    left.width * sizeof(float), left.height, cudaMemcpyDeviceToHost, stream_));
    DC_CUDA_TRY(cudaStreamSynchronize(stream_));
    if (device_ms) {
      float ms = 0;
      DC_CUDA_TRY(cudaEventElapsedTime(&ms, ev_[0], ev_[1]));
      *device_ms = ms;
    }
    return Status::ok();
  }

 private:
  Status prepare(int width, int height, PixelType type) {
    if (!stream_) {
      DC_CUDA_TRY(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
      DC_CUDA_TRY(cudaEventCreate(&ev_[0]));
      DC_CUDA_TRY(cudaEventCreate(&ev_[1]));
    }
    if (sgm_.width() != width || sgm_.height() != height) {
      if (Status s = sgm_.initialize(params_, width, height); !s) return s;
    }
    const std::size_t row = static_cast<std::size_t>(width) * depthcue::stereo::bytes_per_pixel(type);
    if (width != io_w_ || height != io_h_ || row > in_row_) {
      free_io();
      DC_CUDA_TRY(cudaMallocPitch(&in_[0], &in_pitch_, static_cast<std::size_t>(width) * 3, height));
      DC_CUDA_TRY(cudaMallocPitch(&in_[1], &in_pitch_, static_cast<std::size_t>(width) * 3, height));
      void* o = nullptr;
      DC_CUDA_TRY(cudaMallocPitch(&o, &out_pitch_, static_cast<std::size_t>(width) * sizeof(float), height));
      out_[0] = static_cast<float*>(o);
      DC_CUDA_TRY(cudaMallocPitch(&o, &out_pitch_, static_cast<std::size_t>(width) * sizeof(float), height));
      out_[1] = static_cast<float*>(o);
      io_w_ = width;
      io_h_ = height;
      in_row_ = static_cast<std::size_t>(width) * 3;
    }
    return Status::ok();
  }
  void free_io() {
    for (void*& p : in_) {
      if (p) cudaFree(p);
      p = nullptr;
    }
    for (float*& p : out_) {
      if (p) cudaFree(p);
      p = nullptr;
    }
    io_w_ = io_h_ = 0;
    in_row_ = 0;
  }

  SgmParams params_;
  GpuSgm sgm_;
  cudaStream_t stream_ = nullptr;
  cudaEvent_t ev_[2] = {nullptr, nullptr};
  void* in_[2] = {nullptr, nullptr};
  float* out_[2] = {nullptr, nullptr};
  std::size_t in_pitch_ = 0, out_pitch_ = 0, in_row_ = 0;
  int io_w_ = 0, io_h_ = 0;
};

std::unique_ptr<StereoMatcher> make_cuda_matcher(const SgmParams& params, Status* status) {
  *status = GpuSgm::can_implement(params, 64, 64);
  if (!status->is_ok()) return nullptr;
  return std::make_unique<CudaMatcher>(params);
}

}  // namespace
}  // namespace depthcue::cuda::stereo

// Kept in every program that links depthcue_cuda_stereo by
// `-Wl,--undefined=depthcue_stereo_cuda_backend` (CMake).
extern "C" {
extern const bool depthcue_stereo_cuda_backend;
const bool depthcue_stereo_cuda_backend =
    depthcue::stereo::register_stereo_backend("cuda", &depthcue::cuda::stereo::make_cuda_matcher);
}
