// Bilinear remap for rectification (one thread per output pixel), the formula of
// sgm::bilinear_sample, shared with the CPU reference remap.
#include "depthcue/stereo/sgm_formulas.h"
#include "stereo_kernels.h"

namespace depthcue::cuda::stereo::detail {
namespace {

namespace sgm = depthcue::stereo::sgm;

template <PixelType T>
__global__ void __launch_bounds__(256)
    remap_kernel(const std::uint8_t* in, std::size_t in_pitch, int in_width, int in_height, const float* map_x,
                 const float* map_y, std::size_t map_pitch, std::uint8_t* out, std::size_t out_pitch, int out_width,
                 int out_height) {
  const int x = blockIdx.x * blockDim.x + threadIdx.x;
  const int y = blockIdx.y * blockDim.y + threadIdx.y;
  if (x >= out_width || y >= out_height) return;
  const float sx = reinterpret_cast<const float*>(reinterpret_cast<const char*>(map_x) + y * map_pitch)[x];
  const float sy = reinterpret_cast<const float*>(reinterpret_cast<const char*>(map_y) + y * map_pitch)[x];
  std::uint8_t* orow = out + static_cast<std::size_t>(y) * out_pitch;
  if constexpr (T == PixelType::kGrey16) {
    auto at = [&](int xx, int yy) -> std::uint32_t {
      return reinterpret_cast<const std::uint16_t*>(in + static_cast<std::size_t>(yy) * in_pitch)[xx];
    };
    reinterpret_cast<std::uint16_t*>(orow)[x] =
        static_cast<std::uint16_t>(sgm::bilinear_sample(at, in_width, in_height, sx, sy, 65535u));
  } else {
    constexpr int ch = T == PixelType::kRgb8 ? 3 : 1;
#pragma unroll
    for (int c = 0; c < ch; ++c) {
      auto at = [&](int xx, int yy) -> std::uint32_t { return in[static_cast<std::size_t>(yy) * in_pitch + xx * ch + c]; };
      orow[x * ch + c] = static_cast<std::uint8_t>(sgm::bilinear_sample(at, in_width, in_height, sx, sy, 255u));
    }
  }
}

}  // namespace

cudaError_t launch_remap(const void* in, std::size_t in_pitch, PixelType type, int in_width, int in_height,
                         const float* map_x, const float* map_y, std::size_t map_pitch, void* out,
                         std::size_t out_pitch, int out_width, int out_height, cudaStream_t stream) {
  const dim3 block(32, 8);
  const dim3 grid((out_width + 31) / 32, (out_height + 7) / 8);
  const auto* i = static_cast<const std::uint8_t*>(in);
  auto* o = static_cast<std::uint8_t*>(out);
  switch (type) {
    case PixelType::kGrey8:
      remap_kernel<PixelType::kGrey8><<<grid, block, 0, stream>>>(i, in_pitch, in_width, in_height, map_x, map_y,
                                                                  map_pitch, o, out_pitch, out_width, out_height);
      break;
    case PixelType::kGrey16:
      remap_kernel<PixelType::kGrey16><<<grid, block, 0, stream>>>(i, in_pitch, in_width, in_height, map_x, map_y,
                                                                   map_pitch, o, out_pitch, out_width, out_height);
      break;
    case PixelType::kRgb8:
      remap_kernel<PixelType::kRgb8><<<grid, block, 0, stream>>>(i, in_pitch, in_width, in_height, map_x, map_y,
                                                                 map_pitch, o, out_pitch, out_width, out_height);
      break;
  }
  return cudaGetLastError();
}

}  // namespace depthcue::cuda::stereo::detail
