// The cost volume (tests only: the sweeps compute costs on the fly with the same
// function, sgm::matching_cost).
#include "depthcue/stereo/sgm_formulas.h"
#include "stereo_kernels.h"

namespace depthcue::cuda::stereo::detail {
namespace {

namespace sgm = depthcue::stereo::sgm;

__global__ void cost_kernel(const std::uint64_t* cl, const std::uint64_t* cr, int width, int height, int dmin, int n,
                            int max_cost, std::uint8_t* cost) {
  const int x = blockIdx.x * blockDim.x + threadIdx.x;
  const int y = blockIdx.y;
  if (x >= width || y >= height) return;
  const std::size_t i = static_cast<std::size_t>(y) * width + x;
  const std::uint64_t l = cl[i];
  for (int k = 0; k < n; ++k) {
    const int xr = x - (dmin + k);
    const bool inside = xr >= 0 && xr < width;
    cost[i * n + k] = static_cast<std::uint8_t>(
        sgm::matching_cost(l, inside ? cr[static_cast<std::size_t>(y) * width + xr] : 0, inside, max_cost));
  }
}

}  // namespace

cudaError_t launch_cost_volume(const std::uint64_t* cl, const std::uint64_t* cr, int width, int height, int dmin,
                               int n, int max_cost, std::uint8_t* cost, cudaStream_t stream) {
  const dim3 block(128);
  const dim3 grid((width + 127) / 128, height);
  cost_kernel<<<grid, block, 0, stream>>>(cl, cr, width, height, dmin, n, max_cost, cost);
  return cudaGetLastError();
}

}  // namespace depthcue::cuda::stereo::detail
