// After winner-takes-all (one thread per pixel): the left-right check into an
// acceptance mask, the 3x3 median of the accepted values, the optional speckle
// filter on them (connected components of the accepted pixels by union-find, then
// their sizes), and the final maps. The same rules, in the same order, as
// ref::finish().
#include "depthcue/stereo/sgm_formulas.h"
#include "stereo_kernels.h"

namespace depthcue::cuda::stereo::detail {
namespace {

namespace sgm = depthcue::stereo::sgm;

__global__ void __launch_bounds__(256) check_kernel(PostArgs a) {
  const int x = blockIdx.x * blockDim.x + threadIdx.x;
  const int y = blockIdx.y * blockDim.y + threadIdx.y;
  if (x >= a.width || y >= a.height) return;
  const std::size_t row = static_cast<std::size_t>(y) * a.width;
  const int k = a.best[row + x];
  bool ok = k >= 0;
  if (ok && a.lr_check) {
    const int xr = x - (a.dmin + k);
    ok = xr >= 0 && xr < a.width && sgm::lr_consistent(k, a.right_best[row + xr], a.lr_max_diff);
  }
  a.accept[row + x] = ok ? 1 : 0;
}

// Union-find with atomicMin (Playne and Hawick 2018): every root is the smallest
// index of its component, so the partition, and every size, is deterministic.
__device__ __forceinline__ int find_root(const int* L, int x) {
  int y = __ldcg(&L[x]);
  while (y != x) {
    x = y;
    y = __ldcg(&L[x]);
  }
  return x;
}
__device__ __forceinline__ void unite(int* L, int a, int b) {
  while (true) {
    a = find_root(L, a);
    b = find_root(L, b);
    if (a == b) return;
    if (a > b) {
      const int t = a;
      a = b;
      b = t;
    }
    const int old = atomicMin(&L[b], a);
    if (old == b) return;
    b = old;
  }
}

__global__ void __launch_bounds__(256) ccl_init(PostArgs a) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= a.width * a.height) return;
  a.labels[i] = a.accept[i] ? i : -1;
  a.sizes[i] = 0;
}
__global__ void __launch_bounds__(256) ccl_merge(PostArgs a) {
  const int x = blockIdx.x * blockDim.x + threadIdx.x;
  const int y = blockIdx.y * blockDim.y + threadIdx.y;
  if (x >= a.width || y >= a.height) return;
  const int i = y * a.width + x;
  if (!a.accept[i]) return;
  const float d = a.med[i], r = static_cast<float>(a.speckle_range);
  if (x > 0 && a.accept[i - 1] && sgm::speckle_connected(d, a.med[i - 1], r)) unite(a.labels, i, i - 1);
  if (y > 0 && a.accept[i - a.width] && sgm::speckle_connected(d, a.med[i - a.width], r))
    unite(a.labels, i, i - a.width);
}
__global__ void __launch_bounds__(256) ccl_count(PostArgs a) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= a.width * a.height || !a.accept[i]) return;
  const int root = find_root(a.labels, i);
  a.labels[i] = root;
  atomicAdd(&a.sizes[root], 1);
}
__global__ void __launch_bounds__(256) ccl_apply(PostArgs a) {
  const int i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= a.width * a.height || !a.accept[i]) return;
  if (a.sizes[a.labels[i]] <= a.speckle_window) a.accept[i] = 0;
}

__global__ void __launch_bounds__(256) median_kernel(PostArgs a) {
  const int x = blockIdx.x * blockDim.x + threadIdx.x;
  const int y = blockIdx.y * blockDim.y + threadIdx.y;
  if (x >= a.width || y >= a.height) return;
  const std::size_t i = static_cast<std::size_t>(y) * a.width + x;
  const bool ok = a.accept[i] != 0;
  float out = ok ? a.raw_disp[i] : depthcue::px::kMissing;
  if (ok && a.median) {
    float v[9];
    int m = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int xx = x + dx, yy = y + dy;
        if (xx < 0 || yy < 0 || xx >= a.width || yy >= a.height) continue;
        const std::size_t j = static_cast<std::size_t>(yy) * a.width + xx;
        if (a.accept[j]) v[m++] = a.raw_disp[j];
      }
    out = sgm::median_of(v, m);
  }
  a.med[i] = out;
}

__global__ void __launch_bounds__(256) output_kernel(PostArgs a) {
  const int x = blockIdx.x * blockDim.x + threadIdx.x;
  const int y = blockIdx.y * blockDim.y + threadIdx.y;
  if (x >= a.width || y >= a.height) return;
  const std::size_t i = static_cast<std::size_t>(y) * a.width + x;
  const bool ok = a.accept[i] != 0;
  reinterpret_cast<float*>(reinterpret_cast<char*>(a.disparity) + static_cast<std::size_t>(y) * a.disparity_pitch)[x] =
      ok ? a.med[i] : depthcue::px::kMissing;
  if (a.confidence)
    reinterpret_cast<float*>(reinterpret_cast<char*>(a.confidence) + static_cast<std::size_t>(y) * a.confidence_pitch)[x] =
        ok ? a.raw_conf[i] : 0.0f;
}

}  // namespace

cudaError_t launch_post(const PostArgs& a, cudaStream_t stream) {
  const dim3 block(32, 8);
  const dim3 grid((a.width + 31) / 32, (a.height + 7) / 8);
  check_kernel<<<grid, block, 0, stream>>>(a);
  median_kernel<<<grid, block, 0, stream>>>(a);
  if (cudaError_t e = cudaGetLastError(); e != cudaSuccess) return e;
  if (a.speckle_window > 0) {
    const int n = a.width * a.height;
    const dim3 lin((n + 255) / 256);
    ccl_init<<<lin, 256, 0, stream>>>(a);
    ccl_merge<<<grid, block, 0, stream>>>(a);
    ccl_count<<<lin, 256, 0, stream>>>(a);
    ccl_apply<<<lin, 256, 0, stream>>>(a);
    if (cudaError_t e = cudaGetLastError(); e != cudaSuccess) return e;
  }
  output_kernel<<<grid, block, 0, stream>>>(a);
  return cudaGetLastError();
}

}  // namespace depthcue::cuda::stereo::detail
