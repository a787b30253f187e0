// Private: the launchers of the stereo kernels (one stage per .cu file) and the
// argument blocks they share with gpu_sgm.cpp.
#pragma once

#include <cuda_runtime_api.h>

#include <cstddef>
#include <cstdint>

#include "depthcue/stereo/stereo_image.h"

namespace depthcue::cuda::stereo::detail {

using depthcue::stereo::PixelType;

// census.cu: census of both views (blockIdx.z: 0 left, 1 right) and the left
// view's 8-bit intensity for adaptive P2. Outputs dense (row = width). With
// right_copies = 4 (or 2) the right census is written four (two) times, copy s at
// census_right + s * copy_stride shifted by s values (value i at index i + s), so
// that a run of values starting anywhere lies 32-byte (16-byte) aligned in one of
// the copies (the path lines' 128-bit loads); copy 0 is the plain layout.
// copy_stride: a multiple of 4 values, at least width * height + 3.
cudaError_t launch_census(const void* left, std::size_t left_pitch, const void* right, std::size_t right_pitch,
                          PixelType type, int width, int height, int census_type, std::uint64_t* census_left,
                          std::uint64_t* census_right, std::uint8_t* grey_left, int right_copies,
                          std::size_t copy_stride, cudaStream_t stream);

/// The copy stride of launch_census for frames of `pixels` pixels.
inline std::size_t census_copy_stride(std::size_t pixels) { return (pixels + 3 + 3) / 4 * 4; }

// cost.cu (tests): the cost volume.
cudaError_t launch_cost_volume(const std::uint64_t* cl, const std::uint64_t* cr, int width, int height, int dmin,
                               int n, int max_cost, std::uint8_t* cost, cudaStream_t stream);

// The strip aggregation (strip_common.cuh explains the scheme): horizontal.cu
// (the horizontal paths), then the forward and backward strip passes,
// strip_line_groups.cu.
struct SweepArgs {
  int width = 0, height = 0;
  int dmin = 0, ndisp = 0, max_cost = 0;
  int p1 = 0, p2 = 0;
  int adaptive = 0, adaptive_scale = 16;
  int uniqueness = 0, subpixel = 0;
  int strip = 2, strips = 1, strip_warps = 1;  // lines a strip, strips, warps a strip block
  int group_lines = 0;                          // line groups: lines a warp (G)
  int add_h = 1;                                // line groups: add the H path (0: wta.cu adds both)
  int entry_bytes = 0;                          // of one hand-over entry (strip boundary, row)
  int tag_base = 0;  // the sweep's epoch in the transfer tags: differs from the previous sweep's
  const std::uint64_t* census_left = nullptr;
  const std::uint64_t* census_right = nullptr;
  const std::uint8_t* grey = nullptr;
  unsigned char* hpath[2] = {nullptr, nullptr};  // -> and <- path costs, 1 or 2 bytes a value
  std::uint16_t* sum = nullptr;       // forward: written; backward: read (line groups: null = not added)
  std::uint16_t* sum_dump = nullptr;  // backward, tests: the total
  std::uint16_t* total = nullptr;     // backward: store the total S here (wta.cu chooses), no WTA in the pass
  std::uint8_t* handoff = nullptr;    // strips * height * entry_bytes, zeroed at allocation
  int* control = nullptr;             // [0] the strip ticket (zeroed before the launch)
  std::int16_t* best = nullptr;       // backward outputs
  float* raw_disp = nullptr;
  float* raw_conf = nullptr;
  std::uint32_t* right_key = nullptr;  // backward: min of (S << 16 | k) per right pixel (0xFFFFFFFF before)
};
/// Bytes of one hand-over entry: three path vectors plus their minima.
int sweep_entry_bytes(int dpl);
/// Lines a warp owns in the line-group kernels by default (G), for DPL
/// disparities a lane; the kernels are also built for G = 2.
int group_lines_for(int dpl);
/// The most warps a line-group block may have.
int group_max_warps();
/// Dynamic shared memory of one line-group block of `warps` warps.
std::size_t group_smem_bytes(bool forward, int dpl, int warps, int g);
/// The horizontal paths of every row, both directions, into a.hpath (horizontal.cu).
cudaError_t launch_horizontal(int dpl, bool h8, const SweepArgs& a, cudaStream_t stream);
/// Raises the strip kernels' dynamic shared memory limit to `bytes`.
cudaError_t group_strips_set_smem_limit(bool forward, int dpl, bool eight, bool h8, std::size_t bytes);
/// One pass over the strips (group_kernel), whose strips are a.group_lines *
/// a.strip_warps lines.
cudaError_t launch_group_strips(bool forward, int dpl, bool eight, bool h8, const SweepArgs& a, std::size_t smem,
                                cudaStream_t stream);
/// right_best[i] = key[i] & 0xFFFF, or -1 where no left pixel reached it (wta.cu).
cudaError_t launch_right_best(const std::uint32_t* key, std::int16_t* out, int n, cudaStream_t stream);

// lines.cu: the path-line aggregation (Aggregation::kPathLines), every path in
// a volume of its own, one warp per path line, one launch for all directions.
struct LineArgs {
  int width = 0, height = 0;
  int dmin = 0, ndisp = 0, max_cost = 0;
  int p1 = 0, p2 = 0;
  int adaptive = 0, adaptive_scale = 16;
  int paths = 8;
  int dpx = 1;              // 0: the path step without Hopper's DPX instructions (path_step.cuh)
  int u8 = 1;               // the 8-bit step where h8 and 4+ disparities a lane (path_step_u8); 0: 16-bit
  int slot_dir[8] = {};     // launch order: slot s holds direction slot_dir[s] (path_line_layout)
  int first_line[9] = {};   // the first line of slot s; first_line[paths] = all lines
  const std::uint64_t* census_left = nullptr;
  const std::uint64_t* census_right = nullptr;  // launch_census's four shifted copies
  std::size_t census_copy_stride = 0;
  const std::uint8_t* grey = nullptr;
  unsigned char* volume[8] = {};  // path d's costs L, (y * width + x) * padded + k, 1 or 2 bytes a value
};
/// Fills a's paths, slot_dir and first_line for frames of width x height.
void path_line_layout(int paths, int width, int height, LineArgs* a);
cudaError_t launch_path_lines(int dpl, bool h8, const LineArgs& a, cudaStream_t stream);

// wta.cu: winner-takes-all over a stored total S (width * height * padded 16-bit
// values; or the sum of two such volumes), one thread per pixel; right_key as the
// fused backward pass leaves it.
struct WtaArgs {
  int width = 0, height = 0, dmin = 0, ndisp = 0;
  int uniqueness = 0, subpixel = 0;
  const std::uint16_t* total = nullptr;
  const std::uint16_t* total2 = nullptr;  // concurrent passes: S = total + total2 (S_f + S_b); else null
  std::uint16_t* dump = nullptr;          // tests, concurrent passes: S written here; else null
  // Horizontal paths beside the strips: S also adds both H volumes (hbytes a value); else null.
  const unsigned char* hpath[2] = {nullptr, nullptr};
  int hbytes = 1;
  // Path lines (total == null): S = the sum of these npaths volumes (hbytes a value);
  // S written to dump where it is set.
  const unsigned char* paths[8] = {};
  int npaths = 0;
  std::int16_t* best = nullptr;
  float* raw_disp = nullptr;
  float* raw_conf = nullptr;
  std::uint32_t* right_key = nullptr;  // min of (S << 16 | k) per right pixel (0xFFFFFFFF before)
};
cudaError_t launch_wta(int padded, const WtaArgs& a, cudaStream_t stream);

// post.cu: left-right check, speckle filter, 3x3 median, the final maps.
struct PostArgs {
  int width = 0, height = 0, dmin = 0;
  int lr_check = 0, lr_max_diff = 1, median = 0;
  int speckle_window = 0, speckle_range = 1;
  std::uint8_t* accept = nullptr;  // width * height
  float* med = nullptr;            // width * height: the median-filtered values
  int* labels = nullptr;           // width * height (speckle filter)
  int* sizes = nullptr;            // width * height (speckle filter)
  const std::int16_t* best = nullptr;
  const float* raw_disp = nullptr;
  const float* raw_conf = nullptr;
  const std::int16_t* right_best = nullptr;
  float* disparity = nullptr;
  std::size_t disparity_pitch = 0;
  float* confidence = nullptr;
  std::size_t confidence_pitch = 0;
};
cudaError_t launch_post(const PostArgs& a, cudaStream_t stream);

// remap.cu
cudaError_t launch_remap(const void* in, std::size_t in_pitch, PixelType type, int in_width, int in_height,
                         const float* map_x, const float* map_y, std::size_t map_pitch, void* out,
                         std::size_t out_pitch, int out_width, int out_height, cudaStream_t stream);

}  // namespace depthcue::cuda::stereo::detail
