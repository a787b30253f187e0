// Census transform of both views (one thread per pixel, a shared-memory tile
// with the window's halo, the image edge replicated) and the left view's 8-bit
// intensity for adaptive P2. The bit order is sgm_formulas.h's. The right census
// also in three shifted copies for the path lines (stereo_kernels.h).
#include "depthcue/stereo/sgm_formulas.h"
#include "stereo_kernels.h"

namespace depthcue::cuda::stereo::detail {
namespace {

namespace sgm = depthcue::stereo::sgm;

constexpr int kTx = 32, kTy = 8;
constexpr int kRx = sgm::kCensusRadiusX, kRy = sgm::kCensusRadiusY;

template <PixelType T>
__device__ __forceinline__ std::uint32_t load_sample(const std::uint8_t* base, std::size_t pitch, int x, int y) {
  const std::uint8_t* row = base + static_cast<std::size_t>(y) * pitch;
  if constexpr (T == PixelType::kGrey8) {
    return row[x];
  } else if constexpr (T == PixelType::kGrey16) {
    return reinterpret_cast<const std::uint16_t*>(row)[x];
  } else {
    return sgm::luma8(row[3 * x], row[3 * x + 1], row[3 * x + 2]);
  }
}

template <PixelType T>
__global__ void __launch_bounds__(kTx* kTy)
    census_kernel(const std::uint8_t* left, std::size_t left_pitch, const std::uint8_t* right,
                  std::size_t right_pitch, int width, int height, int census_type, std::uint64_t* census_left,
                  std::uint64_t* census_right, std::uint8_t* grey_left, int right_copies, std::size_t copy_stride) {
  __shared__ std::uint32_t tile[kTy + 2 * kRy][kTx + 2 * kRx];
  const bool is_left = blockIdx.z == 0;
  const std::uint8_t* src = is_left ? left : right;
  const std::size_t pitch = is_left ? left_pitch : right_pitch;
  const int x0 = blockIdx.x * kTx, y0 = blockIdx.y * kTy;
  for (int i = threadIdx.y * kTx + threadIdx.x; i < (kTy + 2 * kRy) * (kTx + 2 * kRx); i += kTx * kTy) {
    const int ty = i / (kTx + 2 * kRx), tx = i % (kTx + 2 * kRx);
    const int xx = min(max(x0 + tx - kRx, 0), width - 1);
    const int yy = min(max(y0 + ty - kRy, 0), height - 1);
    tile[ty][tx] = load_sample<T>(src, pitch, xx, yy);
  }
  __syncthreads();
  const int x = x0 + threadIdx.x, y = y0 + threadIdx.y;
  if (x >= width || y >= height) return;
  const int cx = threadIdx.x + kRx, cy = threadIdx.y + kRy;
  auto at = [&](int dx, int dy) -> std::uint32_t { return tile[cy + dy][cx + dx]; };
  const std::uint64_t c = census_type == 0 ? sgm::census_9x7(at) : sgm::census_cs_9x7(at);
  const std::size_t i = static_cast<std::size_t>(y) * width + x;
  if (is_left) {
    census_left[i] = c;
    grey_left[i] = static_cast<std::uint8_t>(sgm::intensity8(tile[cy][cx], T == PixelType::kGrey16));
  } else {
    for (int s = 0; s < right_copies; ++s) census_right[s * copy_stride + i + s] = c;
  }
}

}  // namespace

cudaError_t launch_census(const void* left, std::size_t left_pitch, const void* right, std::size_t right_pitch,
                          PixelType type, int width, int height, int census_type, std::uint64_t* census_left,
                          std::uint64_t* census_right, std::uint8_t* grey_left, int right_copies,
                          std::size_t copy_stride, cudaStream_t stream) {
  if (right_copies != 1 && right_copies != 2 && right_copies != 4) return cudaErrorInvalidValue;
  const dim3 block(kTx, kTy);
  const dim3 grid((width + kTx - 1) / kTx, (height + kTy - 1) / kTy, 2);
  const auto* l = static_cast<const std::uint8_t*>(left);
  const auto* r = static_cast<const std::uint8_t*>(right);
  switch (type) {
    case PixelType::kGrey8:
      census_kernel<PixelType::kGrey8><<<grid, block, 0, stream>>>(l, left_pitch, r, right_pitch, width, height,
                                                                   census_type, census_left, census_right, grey_left, right_copies, copy_stride);
      break;
    case PixelType::kGrey16:
      census_kernel<PixelType::kGrey16><<<grid, block, 0, stream>>>(l, left_pitch, r, right_pitch, width, height,
                                                                    census_type, census_left, census_right, grey_left, right_copies, copy_stride);
      break;
    case PixelType::kRgb8:
      census_kernel<PixelType::kRgb8><<<grid, block, 0, stream>>>(l, left_pitch, r, right_pitch, width, height,
                                                                  census_type, census_left, census_right, grey_left, right_copies, copy_stride);
      break;
  }
  return cudaGetLastError();
}

}  // namespace depthcue::cuda::stereo::detail
