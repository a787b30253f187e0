// Private: the pixel a thread of a level kernel owns (see LevelRows in
// stage_common.h): x from blockIdx.x, the row from the residue-class order.
#pragma once

#include "stage_common.h"

namespace depthcue::cuda::detail {

__device__ __forceinline__ bool level_pixel(int width, int height, int spacing, int per_class,
                                            int* x, int* y) {
  *x = blockIdx.x * kLevelCols + threadIdx.x;
  const int j = blockIdx.y * kLevelRows + threadIdx.y;
  const int cls = j / per_class;
  *y = cls + (j - cls * per_class) * spacing;
  return *x < width && cls < spacing && *y < height;
}

inline dim3 level_grid(int width, const LevelRows& r) {
  return dim3(static_cast<unsigned>((width + kLevelCols - 1) / kLevelCols),
              static_cast<unsigned>((r.slots + kLevelRows - 1) / kLevelRows));
}

}  // namespace depthcue::cuda::detail
