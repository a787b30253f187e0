// Stage recompose: the whole recomposition (ALGORITHM.md sec. 4) and the Lab ->
// 8-bit sRGB conversion in one kernel, one thread per pixel. The GPU twin of
// cpu::recompose + cpu::lab_to_srgb8 (and the copy of D_c to the caller).
//
// Per pixel: the blur radius from D_c (U_c where U_c is in front of the focus:
// blur-discontinuity removal, px::blur_disparity), eta = max(log2 r, 0); then
// from the coarsest level down O_DOF += beta_i (g_i - g_{i+1}) (eq. 19) and O_LC += gamma_i beta_i (c_i - c_{i+1})
// (eq. 23), the tanh blend (eq. 24-25), the depth unsharp mask rho (D_c - U_c) on L
// (eq. 26), the desaturation of a, b behind the focus (eq. 27), sRGB out.
//
// Details are formed from the stored levels exactly as the CPU reference forms
// them (d_i = c_i - c_{i+1} in float), so no detail plane is ever written. beta_i
// falls with i (saturate(i + 1 - eta)); once it reaches 0 every finer level adds
// 0 and is not read: a defocused pixel reads only its coarse levels.
//
// Bytes per pixel (all effects, every level read): 16 (2N + 1) (16-byte level
// pixels, of which L, a, b and, for c_N, D_c are used) + 4 (U_c) read, 3 (+ 4 with
// the refined disparity) written.
#include <cuda_runtime.h>

#include "depthcue/cuda/cuda_check.h"
#include "depthcue/cuda/host_emulation.h"
#include "depthcue/cuda/stages.h"
#include "depthcue/pixel_formulas.h"
#include "level_map.cuh"
#include "stage_common.h"

namespace depthcue::cuda {
namespace {

constexpr unsigned kDof = 1u, kLc = 2u, kUsm = 4u, kDesat = 8u;
constexpr int kRecCols = 64;
constexpr int kRecRows = 4;

struct RecomposeArgs {
  RecomposeLevels lv;
  const PixelLabD* cN;  // lv.c[lv.levels] (indexed on the host: see below)
  int width, height;
  std::ptrdiff_t pitch;
  unsigned effects;
  DofModel dof;
  float gamma[kMaxLevels];
  float rho, xi;
  std::uint8_t* rgb;
  std::ptrdiff_t rgb_stride;
  float* refined;
  std::ptrdiff_t refined_stride;
  PixelLabD* lab;  // optional
};

struct Lab3 {
  float L, a, b;
};

__host__ __device__ __forceinline__ Lab3 load3(const PixelLabD* p, std::ptrdiff_t i) {
  const PixelLabD v = detail::load4(p + i);
  return {v.L, v.a, v.b};
}

// The per-pixel body, shared by the kernel and the host emulation.
__host__ __device__ __forceinline__ void recompose_pixel(const RecomposeArgs& a, int x, int y) {
  const std::ptrdiff_t i = static_cast<std::ptrdiff_t>(y) * a.pitch + x;
  const DofModel& m = a.dof;
  const unsigned e = a.effects;
  const int n = a.lv.levels;

  const PixelLabD cn = detail::load4(a.cN + i);  // B_c and D_c
  const float d = cn.d;
  const float uc = DC_LDG(a.lv.U_c + i);
  const bool valid = d >= 0.0f;
  // Blur-discontinuity removal: U_c where it lies at or in front of the focus.
  const float r = valid ? px::blur_radius(px::blur_disparity(d, uc, m), m) : 0.0f;  // missing: in focus
  const float eta = px::defocus_level(r);

  Lab3 o;
  const bool dof = (e & kDof) != 0, lc = (e & kLc) != 0;
  if (dof || lc) {
    Lab3 sd{0.0f, 0.0f, 0.0f}, sc{0.0f, 0.0f, 0.0f};  // O_DOF, O_LC
    Lab3 pg{0.0f, 0.0f, 0.0f}, pc{0.0f, 0.0f, 0.0f};  // g_{l+1}, c_{l+1}
    // Unrolled over every possible level so that the level tables are indexed by
    // constants (a run-time index into the kernel's parameters would copy them to
    // local memory).
DC_UNROLL
    for (int l = kMaxLevels - 1; l >= 0; --l) {
      if (l >= n) continue;
      if (l == n - 1) {
        if (dof) sd = pg = load3(a.lv.g[l + 1], i);
        if (lc) sc = pc = {cn.L, cn.a, cn.b};
      }
      const float beta = px::level_beta(l, eta);
      if (beta == 0.0f) break;  // and 0 for every finer level: they add nothing
      if (dof) {
        const Lab3 cg = load3(a.lv.g[l], i);
        sd.L += beta * (cg.L - pg.L);  // eq. 19, G_d^l = g_l - g_{l+1}
        sd.a += beta * (cg.a - pg.a);
        sd.b += beta * (cg.b - pg.b);
        pg = cg;
      }
      if (lc) {
        const Lab3 cc = load3(a.lv.c[l], i);
        const float gb = a.gamma[l] * beta;  // eq. 23 (erratum: gain and beta inside the sum)
        sc.L += gb * (cc.L - pc.L);
        sc.a += gb * (cc.a - pc.a);
        sc.b += gb * (cc.b - pc.b);
        pc = cc;
      }
    }
    if (dof && lc) {
      const float th = px::contrast_blend_theta(px::level_beta(0, eta));  // eq. 24-25
      o = {th * sc.L + (1.0f - th) * sd.L, th * sc.a + (1.0f - th) * sd.a,
           th * sc.b + (1.0f - th) * sd.b};
    } else {
      o = dof ? sd : sc;
    }
  } else {
    o = load3(a.lv.c[0], i);
  }
  if ((e & kUsm) && valid && uc >= 0.0f) o.L += a.rho * (d - uc);  // eq. 26: rho sum U_d
  if ((e & kDesat) && valid && !px::in_front_of_focus(d, m)) {   // eq. 27, Z > z0
    const float f = px::desaturation_factor(eta, a.xi);
    o.a *= f;
    o.b *= f;
  }
  if (a.lab != nullptr) detail::store4(a.lab + i, {o.L, o.a, o.b, d});
  std::uint8_t* px_out = a.rgb + static_cast<std::ptrdiff_t>(y) * a.rgb_stride + 3 * x;
  std::uint8_t r8, g8, b8;
  px::lab_to_srgb8({o.L, o.a, o.b}, r8, g8, b8);
  px_out[0] = r8;
  px_out[1] = g8;
  px_out[2] = b8;
  if (a.refined != nullptr) a.refined[static_cast<std::ptrdiff_t>(y) * a.refined_stride + x] = d;
}

__global__ void __launch_bounds__(kRecCols * kRecRows) recompose_kernel(const RecomposeArgs a) {
  const int x = blockIdx.x * kRecCols + threadIdx.x;
  const int y = blockIdx.y * kRecRows + threadIdx.y;
  if (x < a.width && y < a.height) recompose_pixel(a, x, y);
}

Status make_recompose_args(PlaneGeometry g, const RecomposeLevels& levels, const Params& p,
                           ImageView<std::uint8_t> rgb_out, ImageView<float> refined_out, PixelLabD* lab_out,
                           RecomposeArgs* out) {
  constexpr const char* kStage = "recompose";
  if (Status s = detail::check_geometry(g, kStage); !s) return s;
  const int n = levels.levels;
  if (n < 1 || n > kMaxLevels)
    return {StatusCode::kInvalidArgument, "recompose: levels = " + std::to_string(n) +
                                              " is out of range [1, " + std::to_string(kMaxLevels) +
                                              "]"};
  if (levels.U_c == nullptr) return detail::null_plane(kStage, "U_c");
  const EffectSwitches& ef = p.effects;
  unsigned e = 0;
  if (ef.dof) e |= kDof;
  if (ef.local_contrast) e |= kLc;
  if (ef.depth_usm) e |= kUsm;
  if (ef.desaturation) e |= kDesat;
  if (levels.c[0] == nullptr || levels.c[n] == nullptr) return detail::null_plane(kStage, "c_0 or c_N");
  for (int l = 0; l <= n; ++l) {
    if (ef.local_contrast && levels.c[l] == nullptr)
      return {StatusCode::kInvalidArgument, "recompose: image level c_" + std::to_string(l) + " is null"};
    if (ef.dof && levels.g[l] == nullptr)
      return {StatusCode::kInvalidArgument,
              "recompose: unweighted level g_" + std::to_string(l) + " is null"};
  }
  if (rgb_out.empty() || rgb_out.channels != 3 || !rgb_out.same_size(g.width, g.height) ||
      rgb_out.stride < 3 * static_cast<std::ptrdiff_t>(g.width))
    return {StatusCode::kInvalidArgument, "recompose: output image must be " +
                                              std::to_string(g.width) + "x" +
                                              std::to_string(g.height) + "x3"};
  if (!refined_out.empty() &&
      (refined_out.channels != 1 || !refined_out.same_size(g.width, g.height) ||
       refined_out.stride < g.width))
    return {StatusCode::kInvalidArgument, "recompose: refined disparity output must be " +
                                              std::to_string(g.width) + "x" +
                                              std::to_string(g.height) + "x1"};

  RecomposeArgs& a = *out;
  a = RecomposeArgs{};
  a.lv = levels;
  a.cN = levels.c[n];
  a.width = g.width;
  a.height = g.height;
  a.pitch = g.pitch;
  a.effects = e;
  a.dof = make_dof_model(p);
  for (int l = 0; l < kMaxLevels; ++l) a.gamma[l] = p.gamma[l];
  a.rho = p.rho;
  a.xi = p.xi;
  a.rgb = rgb_out.data;
  a.rgb_stride = rgb_out.stride;
  a.refined = refined_out.empty() ? nullptr : refined_out.data;
  a.refined_stride = refined_out.stride;
  a.lab = lab_out;
  return Status::ok();
}

}  // namespace

Status launch_recompose(PlaneGeometry g, const RecomposeLevels& levels, const Params& p,
                        ImageView<std::uint8_t> rgb_out, ImageView<float> refined_out,
                        PixelLabD* lab_out, cudaStream_t stream) {
  RecomposeArgs a;
  if (Status s = make_recompose_args(g, levels, p, rgb_out, refined_out, lab_out, &a); !s) return s;
  const dim3 block(kRecCols, kRecRows);
  const dim3 grid((g.width + kRecCols - 1) / kRecCols, (g.height + kRecRows - 1) / kRecRows);
  recompose_kernel<<<grid, block, 0, stream>>>(a);
  DC_CUDA_LAUNCHED("recompose_kernel", stream);
  return Status::ok();
}

Status emulation::recompose(PlaneGeometry g, const RecomposeLevels& levels, const Params& p,
                            ImageView<std::uint8_t> rgb_out, ImageView<float> refined_out, PixelLabD* lab_out) {
  RecomposeArgs a;
  if (Status s = make_recompose_args(g, levels, p, rgb_out, refined_out, lab_out, &a); !s) return s;
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) recompose_pixel(a, x, y);
  return Status::ok();
}

}  // namespace depthcue::cuda
