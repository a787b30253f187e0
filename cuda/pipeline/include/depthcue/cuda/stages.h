// depthcue: the CUDA stages of the depth-cue pipeline, one launcher per stage.
//
// Each launcher is the GPU twin of the CPU reference function of the same name in
// depthcue/cpu_reference.h and computes the same function (ALGORITHM.md) with the
// per-pixel arithmetic of depthcue/pixel_formulas.h. GpuDepthCue (gpu_depth_cue.h)
// chains them for a whole frame; tests call them one by one to hold each stage to
// its CPU twin on identical inputs.
//
// Contract of every launcher (CUTLASS style): all pointers are device memory owned
// by the caller; the launcher checks its arguments, enqueues its kernel(s) on
// `stream` and returns; it never allocates, never synchronises, and checks the
// launch (cudaGetLastError). Errors: kInvalidArgument (sizes, null planes, level
// out of range), kFailedPrecondition (upload_srgb_table() not called),
// kInternal (a CUDA error; the message names the call and the CUDA error).
//
// Internal planes ("frame planes") are width x height float32 with a common row
// pitch in elements (PlaneGeometry). Missing disparity is px::kMissing (-1).
//
// Thread-safety: launchers are reentrant; the caller orders work on its streams.
#pragma once

#include <cuda_runtime_api.h>

#include <cstddef>
#include <cstdint>

#include "depthcue/image.h"
#include "depthcue/params.h"
#include "depthcue/status.h"

namespace depthcue::cuda {

/// The geometry every frame plane shares: width x height floats, rows `pitch`
/// elements apart (pitch >= width).
struct PlaneGeometry {
  int width = 0;
  int height = 0;
  std::ptrdiff_t pitch = 0;
};

/// Three device planes L, a, b (CIELAB, float32) of one frame geometry.
struct LabDevice {
  float* L = nullptr;
  float* a = nullptr;
  float* b = nullptr;
  bool empty() const { return L == nullptr || a == nullptr || b == nullptr; }
};
struct ConstLabDevice {
  const float* L = nullptr;
  const float* a = nullptr;
  const float* b = nullptr;
  ConstLabDevice() = default;
  ConstLabDevice(const float* l, const float* a_, const float* b_) : L(l), a(a_), b(b_) {}
  ConstLabDevice(LabDevice d) : L(d.L), a(d.a), b(d.b) {}  // NOLINT: implicit on purpose
  bool empty() const { return L == nullptr || a == nullptr || b == nullptr; }
};

/// Pitch (elements) that GpuDepthCue uses for a frame width: rows start 128-byte
/// aligned.
std::ptrdiff_t frame_pitch(int width);

/// Uploads the 8-bit sRGB -> linear table (the CPU reference's table, computed on
/// the host with px::srgb_to_linear) to the current device. Call once per device
/// before launch_srgb8_to_lab; GpuDepthCue::create does. Synchronous.
Status upload_srgb_table();

/// cpu::srgb8_to_lab + cpu::sanitize_disparity in one pass: 8-bit sRGB (3
/// interleaved channels, device memory, any row stride) -> Lab planes, and the
/// input disparity (device, 1 channel) -> `disparity_out` with px::kMissing for
/// every missing value (< 0, NaN, inf).
Status launch_srgb8_to_lab(ImageView<const std::uint8_t> rgb, ImageView<const float> disparity,
                           PlaneGeometry g, LabDevice lab, float* disparity_out, cudaStream_t stream);

/// One level of the joint pass (cpu::joint_level) and, when `gauss` is not empty,
/// the unweighted image level of the same spacing (cpu::unweighted_level on each
/// of its planes) in the same pass. `disp` must be sanitised. `gauss` may alias
/// `img` (level 0, where both decompositions start from Lab(I)). Outputs must not
/// alias inputs.
Status launch_joint_level(PlaneGeometry g, int level, float sigma_image, float sigma_disparity,
                          float epsilon, ConstLabDevice img, const float* disp, LabDevice img_next,
                          float* disp_next, ConstLabDevice gauss, LabDevice gauss_next,
                          cudaStream_t stream);

/// One level of the masked unweighted disparity decomposition
/// (cpu::unweighted_level_masked). `out` must not alias `in`.
Status launch_unweighted_masked_level(PlaneGeometry g, int level, const float* in, float* out,
                                      cudaStream_t stream);

/// The levels the recomposition reads: c_i (edge-avoiding, i = 0..levels, c_0 =
/// Lab(I), c_levels = B_c), g_i (unweighted, g_0 = c_0, g_levels = G_c), the refined
/// disparity D_c and the coarse unweighted disparity U_c. Details are formed on
/// the fly, d_i = c_i - c_{i+1}, exactly as the CPU reference stores them.
struct RecomposeLevels {
  int levels = 0;
  ConstLabDevice c[kMaxLevels + 1];
  ConstLabDevice g[kMaxLevels + 1];
  const float* D_c = nullptr;
  const float* U_c = nullptr;
};

/// cpu::recompose + cpu::lab_to_srgb8 in one pass, and D_c copied to
/// `refined_out` when that view is not empty. `rgb_out`: 8-bit sRGB, 3 interleaved
/// channels, device memory, any stride. `lab_out` (optional, for tests): also
/// writes the recomposed Lab before the 8-bit conversion. Planes that the effect
/// switches do not need may be null (c_1..c_N with local contrast off, g_1..g_N with
/// DOF off).
Status launch_recompose(PlaneGeometry g, const RecomposeLevels& levels, const Params& p,
                        ImageView<std::uint8_t> rgb_out, ImageView<float> refined_out,
                        LabDevice lab_out, cudaStream_t stream);

}  // namespace depthcue::cuda
