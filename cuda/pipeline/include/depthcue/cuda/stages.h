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
// Frame planes: width x height pixels with a common row pitch in elements
// (PlaneGeometry). The levels of the joint pass are interleaved, one 16-byte
// PixelLabD per pixel (L, a, b of the image level and D of the disparity level),
// so a tap is one aligned 16-byte load; the unweighted image levels use the same
// type with d unused. Missing disparity is px::kMissing (-1).
//
// Thread-safety: launchers are reentrant; the caller orders work on its streams.
#pragma once

#include <cuda_runtime_api.h>

#include <cstddef>
#include <cstdint>

#include "depthcue/image.h"
#include "depthcue/params.h"
#include "depthcue/status.h"

namespace depthcue {
struct FillMedianTables;  // depthcue/fill_median.h
}

namespace depthcue::cuda {

/// The geometry every frame plane shares: width x height elements, rows `pitch`
/// elements apart (pitch >= width).
struct PlaneGeometry {
  int width = 0;
  int height = 0;
  std::ptrdiff_t pitch = 0;
};

/// One pixel of a joint level: CIELAB (float32) and the disparity in px (-1 =
/// missing). For the unweighted image levels d is unused (written as 0).
struct alignas(16) PixelLabD {
  float L, a, b, d;
};

/// How the range weights' exp(-x) is evaluated (docs/CUDA.md, "Range weights").
enum class RangeExp {
  kHardware,    ///< ex2.approx (MUFU): 2 instructions, <= ~1e-6 relative for the weights that matter
  kPolynomial,  ///< px::exp_neg, the CPU reference's own polynomial: ~20 instructions
};

/// Pitch (elements) that GpuDepthCue uses for a frame width: rows start 512-byte
/// aligned for PixelLabD planes, 128-byte aligned for float planes.
std::ptrdiff_t frame_pitch(int width);

/// Uploads the 8-bit sRGB -> linear table (the CPU reference's table, computed on
/// the host with px::srgb_to_linear) to the current device. Call once per device
/// before launch_srgb8_to_lab; GpuDepthCue::create does. Synchronous.
Status upload_srgb_table();

/// cpu::srgb8_to_lab + cpu::sanitize_disparity in one pass: 8-bit sRGB (3
/// interleaved channels, device memory, any row stride) and the input disparity
/// (1 channel, any stride) -> level 0 (L, a, b, D_0 with px::kMissing for every
/// missing value: < 0, NaN, inf).
Status launch_srgb8_to_lab(ImageView<const std::uint8_t> rgb, ImageView<const float> disparity,
                           PlaneGeometry g, PixelLabD* level0, cudaStream_t stream);

/// One level of the joint pass (cpu::joint_level: c_i, D_i -> c_{i+1}, D_{i+1}) and,
/// when `gauss` is not null, the unweighted image level of the same spacing
/// (cpu::unweighted_level on L, a, b: g_i -> g_{i+1}) in the same pass. `gauss` may
/// equal `img` (level 0, where both decompositions start from Lab(I)); outputs must
/// not alias inputs. `disp` of `img` must be sanitised.
Status launch_joint_level(PlaneGeometry g, int level, float sigma_image, float sigma_disparity,
                          float epsilon, const PixelLabD* img, PixelLabD* img_next,
                          const PixelLabD* gauss, PixelLabD* gauss_next, cudaStream_t stream,
                          RangeExp exp = RangeExp::kHardware);

/// A float plane: element (x, y) at data[y * pitch + x * step], step 1 or 4 (4 reads the d
/// of a PixelLabD plane).
struct FloatPlane {
  const float* data = nullptr;
  std::ptrdiff_t pitch = 0;  ///< floats
  int step = 1;
};

/// One level of the masked unweighted disparity decomposition
/// (cpu::unweighted_level_masked): `in` -> `out` (a float plane of pitch g.pitch).
/// `out` must not alias `in`.
Status launch_unweighted_masked_level(PlaneGeometry g, int level, FloatPlane in, float* out,
                                      cudaStream_t stream);

/// The levels the recomposition reads: c_i (i = 0..levels, c_0 = Lab(I), c_levels =
/// B_c, whose d is D_c) and g_i (g_0 = c_0, g_levels = G_c), and the coarse
/// unweighted disparity U_c (a float plane of pitch g.pitch). Details are formed on
/// the fly, d_i = c_i - c_{i+1}, exactly as the CPU reference stores them.
struct RecomposeLevels {
  int levels = 0;
  const PixelLabD* c[kMaxLevels + 1] = {};
  const PixelLabD* g[kMaxLevels + 1] = {};
  const float* U_c = nullptr;
};

/// cpu::recompose + cpu::lab_to_srgb8 in one pass, and D_c copied to
/// `refined_out` when that view is not empty. `rgb_out`: 8-bit sRGB, 3 interleaved
/// channels, device memory, any stride. `lab_out` (optional, for tests): the
/// recomposed Lab before the 8-bit conversion (d = D_c). Levels the effect switches
/// do not need may be null (c_1..c_{N-1} with local contrast off, g_1..g_N with
/// DOF off; c_0 and c_N are always read).
Status launch_recompose(PlaneGeometry g, const RecomposeLevels& levels, const Params& p,
                        ImageView<std::uint8_t> rgb_out, ImageView<float> refined_out,
                        PixelLabD* lab_out, cudaStream_t stream);

/// Refinement::kFillMedian (cpu::fill_median): the background fill of D_0 (the d
/// of level0, sanitised) into `filled` (g's pitch, floats) with `row_has` (one int
/// a row and one more, g.height + 1) as scratch, then the colour-weighted median over the holes guided by the
/// 8-bit input image `rgb`, with `tables` (device memory, make_fill_median_tables'
/// values), into the d of `dc` (c_levels, whose L, a, b it leaves alone).
/// `radius` is the tables' radius ([1, kFillMedianMaxRadius]), which the host
/// needs to choose the kernel and cannot read from device memory.
Status launch_fill_median(PlaneGeometry g, const PixelLabD* level0, ImageView<const std::uint8_t> rgb,
                          const FillMedianTables* tables, int radius, float* filled, int* row_has, PixelLabD* dc,
                          cudaStream_t stream);

}  // namespace depthcue::cuda
