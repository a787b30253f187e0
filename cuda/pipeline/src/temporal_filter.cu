// The temporal disparity filter on the GPU: the twin of
// depthcue::TemporalDisparityFilter (sdk/core/src/temporal_filter.cpp), with the
// per-pixel arithmetic of temporal_filter_formulas.h (explicitly rounded on the
// device, so the bits are the CPU's).
//
// One thread per pixel, 32x8 blocks. A thread reads its 3x3 neighbourhood of the
// current and of the previous left image, its D_t and its state, and writes F_t
// (output and state) and its hold count. A device-to-device copy then moves the
// current image into the previous one: a thread cannot write it itself, its
// neighbours still read it. Bytes per pixel (RGB; the 3x3 taps hit L1):
// 3 + 3 + 4 + 4 + 1 read, 4 + 4 + 1 written, 6 for the copy: about 30, 62 MB at 1080p.
#include <cuda_runtime.h>

#include <cstring>
#include <string>

#include "depthcue/cuda/cuda_check.h"
#include "depthcue/cuda/gpu_temporal_filter.h"
#include "depthcue/temporal_filter_formulas.h"

namespace depthcue::cuda {
namespace {

constexpr int kCols = 32;
constexpr int kRows = 8;

struct FilterArgs {
  const std::uint8_t* left;
  std::ptrdiff_t left_stride;  // bytes
  const float* disp;
  std::ptrdiff_t disp_stride;  // elements
  float* out;
  std::ptrdiff_t out_stride;   // elements
  TemporalFilterState s;
  temporal::PixelParams pp;
  float tau_image;
};

template <typename T>
__host__ __device__ __forceinline__ T load(const T* p) {
#if defined(__CUDA_ARCH__)
  return __ldg(p);
#else
  return *p;
#endif
}

// The per-pixel body, shared by the kernel and the host emulation.
template <int kChannels>
__host__ __device__ __forceinline__ void filter_pixel_at(const FilterArgs& a, int x, int y) {
  constexpr int r = temporal::kMotionRadius;
  const int w = a.s.width, h = a.s.height;
  const int x0 = x - r < 0 ? 0 : x - r, x1 = x + r >= w ? w - 1 : x + r;
  const int y0 = y - r < 0 ? 0 : y - r, y1 = y + r >= h ? h - 1 : y + r;
  std::uint32_t m = 0;
  for (int yy = y0; yy <= y1; ++yy) {
    const std::uint8_t* now = a.left + static_cast<std::ptrdiff_t>(yy) * a.left_stride;
    const std::uint8_t* before = a.s.before + static_cast<std::ptrdiff_t>(yy) * a.s.before_pitch;
    for (int xx = x0; xx <= x1; ++xx) {
      std::uint32_t c;
      if (kChannels == 3) {
        const std::uint8_t n3[3] = {load(now + 3 * xx), load(now + 3 * xx + 1), load(now + 3 * xx + 2)};
        const std::uint8_t b3[3] = {load(before + 3 * xx), load(before + 3 * xx + 1), load(before + 3 * xx + 2)};
        c = temporal::rgb_change2(n3, b3);
      } else {
        c = temporal::grey_change2(load(now + xx), load(before + xx));
      }
      m = c > m ? c : m;
    }
  }
  const float w_image = temporal::image_weight(m, a.tau_image);
  const std::ptrdiff_t ap = static_cast<std::ptrdiff_t>(y) * a.s.age_pitch + x;
  const std::ptrdiff_t fp = static_cast<std::ptrdiff_t>(y) * a.s.f_pitch + x;
  const temporal::PixelState prev{a.s.f[fp], a.s.age[ap]};
  const float d = a.disp[static_cast<std::ptrdiff_t>(y) * a.disp_stride + x];
  const temporal::PixelState next = temporal::filter_pixel(d, prev, w_image, a.pp);
  a.s.f[fp] = next.f;
  a.s.age[ap] = next.age;
  a.out[static_cast<std::ptrdiff_t>(y) * a.out_stride + x] = next.f;
}

template <int kChannels>
__global__ void __launch_bounds__(kCols * kRows) temporal_filter_kernel(const FilterArgs a) {
  const int x = blockIdx.x * kCols + threadIdx.x;
  const int y = blockIdx.y * kRows + threadIdx.y;
  if (x < a.s.width && y < a.s.height) filter_pixel_at<kChannels>(a, x, y);
}

Status bad_view(const char* what, int w, int h, const TemporalFilterState& s, const char* need) {
  return {StatusCode::kInvalidArgument, std::string("temporal filter: ") + what + " is " + std::to_string(w) + "x" +
                                            std::to_string(h) + "; it must be " + std::to_string(s.width) + "x" +
                                            std::to_string(s.height) + " with " + need};
}

Status check_state(const TemporalFilterState& s) {
  if (s.width <= 0 || s.height <= 0 || s.f == nullptr || s.age == nullptr || s.before == nullptr ||
      s.f_pitch < s.width || s.age_pitch < s.width || s.before_pitch < 3 * static_cast<std::ptrdiff_t>(s.width))
    return {StatusCode::kFailedPrecondition,
            "temporal filter: no state (configure() not called, or a state plane is null or too narrow)"};
  return Status::ok();
}

Status make_args(const TemporalFilterState& s, ImageView<const std::uint8_t> left, ImageView<const float> disparity,
                 ImageView<float> out, const TemporalFilterParams& p, FilterArgs* a) {
  if (Status st = check_state(s); !st) return st;
  if (Status st = validate(p); !st) return st;
  if (left.data == nullptr || !left.same_size(s.width, s.height) || (left.channels != 1 && left.channels != 3) ||
      left.stride < static_cast<std::ptrdiff_t>(s.width) * left.channels)
    return bad_view("the left image", left.width, left.height, s, "1 or 3 channels and a stride that holds a row");
  if (disparity.data == nullptr || !disparity.same_size(s.width, s.height) || disparity.channels != 1 ||
      disparity.stride < s.width)
    return bad_view("the disparity", disparity.width, disparity.height, s, "1 channel and a stride >= its width");
  if (out.data == nullptr || !out.same_size(s.width, s.height) || out.channels != 1 || out.stride < s.width)
    return bad_view("the output", out.width, out.height, s, "1 channel and a stride >= its width");
  *a = {left.data, left.stride, disparity.data, disparity.stride, out.data, out.stride, s,
        {p.a_max, p.tau_disparity, p.max_hold_frames, p.confirm_frames}, p.tau_image};
  return Status::ok();
}

dim3 grid_of(const TemporalFilterState& s) {
  return dim3((s.width + kCols - 1) / kCols, (s.height + kRows - 1) / kRows);
}

}  // namespace

Status launch_temporal_filter(const TemporalFilterState& state, ImageView<const std::uint8_t> left,
                              ImageView<const float> disparity, ImageView<float> out,
                              const TemporalFilterParams& params, cudaStream_t stream) {
  FilterArgs a;
  if (Status s = make_args(state, left, disparity, out, params, &a); !s) return s;
  const dim3 block(kCols, kRows);
  if (left.channels == 3)
    temporal_filter_kernel<3><<<grid_of(state), block, 0, stream>>>(a);
  else
    temporal_filter_kernel<1><<<grid_of(state), block, 0, stream>>>(a);
  DC_CUDA_LAUNCHED("temporal_filter_kernel", stream);
  DC_CUDA_TRY(cudaMemcpy2DAsync(state.before, static_cast<std::size_t>(state.before_pitch), left.data,
                                static_cast<std::size_t>(left.stride),
                                static_cast<std::size_t>(state.width) * static_cast<std::size_t>(left.channels),
                                static_cast<std::size_t>(state.height), cudaMemcpyDeviceToDevice, stream));
  return Status::ok();
}

Status launch_temporal_filter_reset(const TemporalFilterState& state, cudaStream_t stream) {
  if (Status s = check_state(state); !s) return s;
  DC_CUDA_TRY(cudaMemset2DAsync(state.f, static_cast<std::size_t>(state.f_pitch) * sizeof(float), 0xFF,
                                static_cast<std::size_t>(state.width) * sizeof(float),
                                static_cast<std::size_t>(state.height), stream));
  return Status::ok();
}

// --- GpuTemporalFilter ---------------------------------------------------------

GpuTemporalFilter::~GpuTemporalFilter() { release(); }

void GpuTemporalFilter::release() {
  if (state_.f) (void)cudaFree(state_.f);
  if (state_.age) (void)cudaFree(state_.age);
  if (state_.before) (void)cudaFree(state_.before);
  state_ = {};
  channels_ = 0;
}

Status GpuTemporalFilter::configure(int width, int height) {
  if (width <= 0 || height <= 0)
    return {StatusCode::kInvalidArgument, "temporal filter: frame size " + std::to_string(width) + "x" +
                                              std::to_string(height) + " must be positive"};
  if (width != state_.width || height != state_.height) {
    if (Status s = allocate(width, height); !s) return s;
  }
  if (Status s = reset(nullptr); !s) return s;
  DC_CUDA_TRY(cudaStreamSynchronize(nullptr));
  return Status::ok();
}

Status GpuTemporalFilter::allocate(int width, int height) {
  release();
  const auto w = static_cast<std::size_t>(width), h = static_cast<std::size_t>(height);
  void *f = nullptr, *age = nullptr, *before = nullptr;
  std::size_t f_pitch = 0, age_pitch = 0, before_pitch = 0;
  cudaError_t e = cudaMallocPitch(&f, &f_pitch, w * sizeof(float), h);
  if (e == cudaSuccess) e = cudaMallocPitch(&age, &age_pitch, w, h);
  if (e == cudaSuccess) e = cudaMallocPitch(&before, &before_pitch, 3 * w, h);
  state_ = {width, height, static_cast<float*>(f), static_cast<std::ptrdiff_t>(f_pitch / sizeof(float)),
            static_cast<std::uint8_t*>(age), static_cast<std::ptrdiff_t>(age_pitch),
            static_cast<std::uint8_t*>(before), static_cast<std::ptrdiff_t>(before_pitch)};
  if (e != cudaSuccess) {
    release();
    return {StatusCode::kInternal, "temporal filter: cannot allocate the state for " + std::to_string(width) + "x" +
                                       std::to_string(height) + ": " + cudaGetErrorName(e) + ": " +
                                       cudaGetErrorString(e)};
  }
  // Neither plane is read before it is written (F is missing after a reset);
  // zeroed so that no uninitialised memory is ever loaded.
  DC_CUDA_TRY(cudaMemset2D(age, age_pitch, 0, w, h));
  DC_CUDA_TRY(cudaMemset2D(before, before_pitch, 0, 3 * w, h));
  return Status::ok();
}

Status GpuTemporalFilter::set_params(const TemporalFilterParams& p) {
  if (Status s = validate(p); !s) return s;
  params_ = p;
  return Status::ok();
}

Status GpuTemporalFilter::run(ImageView<const std::uint8_t> left, ImageView<const float> disparity,
                              ImageView<float> out, cudaStream_t stream) {
  if (left.channels != channels_ && left.data != nullptr && (left.channels == 1 || left.channels == 3) &&
      state_.f != nullptr) {
    if (Status s = launch_temporal_filter_reset(state_, stream); !s) return s;
    channels_ = left.channels;
  }
  return launch_temporal_filter(state_, left, disparity, out, params_, stream);
}

Status GpuTemporalFilter::reset(cudaStream_t stream) { return launch_temporal_filter_reset(state_, stream); }

// --- host emulation ------------------------------------------------------------

Status emulation::temporal_filter(const TemporalFilterState& state, ImageView<const std::uint8_t> left,
                                  ImageView<const float> disparity, ImageView<float> out,
                                  const TemporalFilterParams& params) {
  FilterArgs a;
  if (Status s = make_args(state, left, disparity, out, params, &a); !s) return s;
  const dim3 grid = grid_of(state);
  for (unsigned by = 0; by < grid.y; ++by)
    for (unsigned bx = 0; bx < grid.x; ++bx)
      for (int ty = 0; ty < kRows; ++ty)
        for (int tx = 0; tx < kCols; ++tx) {
          const int x = static_cast<int>(bx) * kCols + tx, y = static_cast<int>(by) * kRows + ty;
          if (x >= state.width || y >= state.height) continue;
          if (left.channels == 3)
            filter_pixel_at<3>(a, x, y);
          else
            filter_pixel_at<1>(a, x, y);
        }
  for (int y = 0; y < state.height; ++y)
    std::memcpy(state.before + static_cast<std::ptrdiff_t>(y) * state.before_pitch,
                left.data + static_cast<std::ptrdiff_t>(y) * left.stride,
                static_cast<std::size_t>(state.width) * static_cast<std::size_t>(left.channels));
  return Status::ok();
}

Status emulation::temporal_filter_reset(const TemporalFilterState& state) {
  if (Status s = check_state(state); !s) return s;
  for (int y = 0; y < state.height; ++y)
    std::memset(state.f + static_cast<std::ptrdiff_t>(y) * state.f_pitch, 0xFF,
                static_cast<std::size_t>(state.width) * sizeof(float));
  return Status::ok();
}

}  // namespace depthcue::cuda
