// depthcue: the CUDA kernels' own per-pixel code, run on the CPU.
//
// Each function takes the arguments of its launcher in stages.h, with host
// memory instead of device memory, checks them the same way, and runs the
// kernel's per-pixel body (the same source, compiled for the host) for every
// thread of the same launch grid, in order. Tests use it on machines without a
// GPU, so the kernels' logic, indexing and thread-to-pixel mapping are held to
// the CPU reference everywhere; only the GPU's arithmetic (FMA contraction, its
// libm, its ex2.approx: RangeExp::kHardware is emulated with exp2f) is not emulated. Not a production path: single-threaded and slow.
//
// Thread-safety: reentrant.
#pragma once

#include <cstdint>

#include "depthcue/cuda/stages.h"
#include "depthcue/image.h"
#include "depthcue/params.h"
#include "depthcue/status.h"

namespace depthcue::cuda::emulation {

Status srgb8_to_lab(ImageView<const std::uint8_t> rgb, ImageView<const float> disparity, PlaneGeometry g,
                    PixelLabD* level0);

Status joint_level(PlaneGeometry g, int level, float sigma_image, float sigma_disparity, float epsilon,
                   const PixelLabD* img, PixelLabD* img_next, const PixelLabD* gauss, PixelLabD* gauss_next,
                   RangeExp exp = RangeExp::kHardware);

Status unweighted_masked_level(PlaneGeometry g, int level, FloatPlane in, float* out);

Status recompose(PlaneGeometry g, const RecomposeLevels& levels, const Params& p,
                 ImageView<std::uint8_t> rgb_out, ImageView<float> refined_out, PixelLabD* lab_out);

// row_has: g.height ints (the GPU's work counter after them is not used here).
Status fill_median(PlaneGeometry g, const PixelLabD* level0, ImageView<const std::uint8_t> rgb,
                   const FillMedianTables* tables, float* filled, int* row_has, PixelLabD* dc);

}  // namespace depthcue::cuda::emulation
