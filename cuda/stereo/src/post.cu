// Left-right check, 3x3 median of the accepted disparities, and the final maps
// (one thread per pixel). The same rules as ref::finish().
#include "depthcue/stereo/sgm_formulas.h"
#include "stereo_kernels.h"

namespace depthcue::cuda::stereo::detail {
namespace {

namespace sgm = depthcue::stereo::sgm;

__device__ __forceinline__ bool accepted(const PostArgs& a, int x, int y) {
  const std::size_t row = static_cast<std::size_t>(y) * a.width;
  const int k = a.best[row + x];
  if (k < 0) return false;
  if (!a.lr_check) return true;
  const int xr = x - (a.dmin + k);
  return xr >= 0 && xr < a.width && sgm::lr_consistent(k, a.right_best[row + xr], a.lr_max_diff);
}

__global__ void __launch_bounds__(256) post_kernel(PostArgs a) {
  const int x = blockIdx.x * blockDim.x + threadIdx.x;
  const int y = blockIdx.y * blockDim.y + threadIdx.y;
  if (x >= a.width || y >= a.height) return;
  const std::size_t i = static_cast<std::size_t>(y) * a.width + x;
  const bool ok = accepted(a, x, y);
  float out = ok ? a.raw_disp[i] : depthcue::px::kMissing;
  if (ok && a.median) {
    float v[9];
    int m = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int xx = x + dx, yy = y + dy;
        if (xx < 0 || yy < 0 || xx >= a.width || yy >= a.height || !accepted(a, xx, yy)) continue;
        v[m++] = a.raw_disp[static_cast<std::size_t>(yy) * a.width + xx];
      }
    out = sgm::median_of(v, m);
  }
  reinterpret_cast<float*>(reinterpret_cast<char*>(a.disparity) + static_cast<std::size_t>(y) * a.disparity_pitch)[x] =
      out;
  if (a.confidence)
    reinterpret_cast<float*>(reinterpret_cast<char*>(a.confidence) + static_cast<std::size_t>(y) * a.confidence_pitch)[x] =
        ok ? a.raw_conf[i] : 0.0f;
}

}  // namespace

cudaError_t launch_post(const PostArgs& a, cudaStream_t stream) {
  const dim3 block(32, 8);
  const dim3 grid((a.width + 31) / 32, (a.height + 7) / 8);
  post_kernel<<<grid, block, 0, stream>>>(a);
  return cudaGetLastError();
}

}  // namespace depthcue::cuda::stereo::detail
