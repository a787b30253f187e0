// depthcue: the CUDA kernels' own per-pixel code, run on the CPU.
//
// Each function takes the arguments of its launcher in stages.h, with host
// memory instead of device memory, checks them the same way, and runs the
// kernel's per-pixel body (the same source, compiled for the host) for every
// thread of the same launch grid, in order. Tests use it on machines without a
// GPU, so the kernels' logic, indexing and thread-to-pixel mapping are held to
// the CPU reference everywhere; only the GPU's arithmetic (FMA contraction, its
// libm) is not emulated. Not a production path: single-threaded and slow.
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
                    LabDevice lab, float* disparity_out);

Status joint_level(PlaneGeometry g, int level, float sigma_image, float sigma_disparity, float epsilon,
                   ConstLabDevice img, const float* disp, LabDevice img_next, float* disp_next,
                   ConstLabDevice gauss, LabDevice gauss_next);

Status unweighted_masked_level(PlaneGeometry g, int level, const float* in, float* out);

Status recompose(PlaneGeometry g, const RecomposeLevels& levels, const Params& p,
                 ImageView<std::uint8_t> rgb_out, ImageView<float> refined_out, LabDevice lab_out);

}  // namespace depthcue::cuda::emulation
