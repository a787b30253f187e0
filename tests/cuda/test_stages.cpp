// Each CUDA stage held to its CPU twin on bit-identical inputs (the libSGM
// integration-test pattern): to_lab, every joint level, every masked unweighted
// disparity level, and the recomposition for every effect combination. Output
// planes are poisoned with NaN first, so an unwritten pixel fails. Sizes are odd
// and every pitch differs from the width.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "depthcue/cpu_reference.h"
#include "depthcue/cuda/gpu_depth_cue.h"
#include "depthcue/cuda/stages.h"
#include "depthcue/fill_median.h"
#include "depthcue/pixel_formulas.h"
#include "gpu_test_util.h"
#include "tolerances.h"

namespace depthcue::cuda::test {
namespace {

constexpr int kW = 631;
constexpr int kH = 479;

void sync() { DC_CUDA_OK(cudaDeviceSynchronize()); }

// --- to_lab --------------------------------------------------------------------

TEST(CudaToLab, MatchesCpuOnEveryRgbTriple) {
  DC_REQUIRE_GPU();
  // 4096 x 4096 = every 24-bit colour once.
  const int w = 4096, h = 4096;
  ImageU8 rgb(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const unsigned i = static_cast<unsigned>(y) * w + x;
      rgb.at(x, y, 0) = static_cast<std::uint8_t>(i & 0xFF);
      rgb.at(x, y, 1) = static_cast<std::uint8_t>((i >> 8) & 0xFF);
      rgb.at(x, y, 2) = static_cast<std::uint8_t>(i >> 16);
    }
  ImageF disp = layered_disparity(w, h, 3, 0.2f);
  // Device inputs with odd row pitches.
  const std::size_t rgb_pitch = static_cast<std::size_t>(w) * 3 + 7;
  const std::size_t disp_pitch = static_cast<std::size_t>(w) + 5;
  DeviceBuffer<std::uint8_t> d_rgb(rgb_pitch * h);
  DeviceBuffer<float> d_disp(disp_pitch * h);
  DC_CUDA_OK(cudaMemcpy2D(d_rgb.get(), rgb_pitch, rgb.data(), rgb.stride(), w * 3, h, cudaMemcpyHostToDevice));
  DC_CUDA_OK(cudaMemcpy2D(d_disp.get(), disp_pitch * 4, disp.data(), disp.stride() * 4, w * 4, h,
                          cudaMemcpyHostToDevice));
  DeviceLevels out(w, h, 1);
  ASSERT_TRUE(launch_srgb8_to_lab({d_rgb.get(), w, h, 3, static_cast<std::ptrdiff_t>(rgb_pitch)},
                                  {d_disp.get(), w, h, 1, static_cast<std::ptrdiff_t>(disp_pitch)},
                                  out.geometry(), out.level(0), nullptr));
  sync();
  cpu::LabPlanes ref;
  cpu::srgb8_to_lab(rgb.cview(), ref);
  ImageF ref_d;
  cpu::sanitize_disparity(disp.cview(), ref_d);
  ImageF got_d;
  const cpu::LabPlanes got = download_level(out.level(0), out.geometry(), &got_d);
  const PlaneDiff dL = compare_planes(ref.L, got.L, kLabL);
  const PlaneDiff da = compare_planes(ref.a, got.a, kLabAB);
  const PlaneDiff db = compare_planes(ref.b, got.b, kLabAB);
  EXPECT_EQ(dL.over, 0) << "L: " << dL.to_string();
  EXPECT_EQ(da.over, 0) << "a: " << da.to_string();
  EXPECT_EQ(db.over, 0) << "b: " << db.to_string();
  std::printf("[ measured ] to_lab over all 2^24 colours: max |dL| %.3g, |da| %.3g, |db| %.3g\n", dL.max_abs,
              da.max_abs, db.max_abs);
  // The sanitised disparity is a copy or px::kMissing: exact.
  const PlaneDiff dd = compare_planes(ref_d, got_d, 0.0);
  EXPECT_EQ(dd.over, 0) << "disparity: " << dd.to_string();
}

TEST(CudaToLab, RejectsBadArguments) {
  DC_REQUIRE_GPU();
  DeviceLevels out(8, 4, 1);
  DeviceBuffer<std::uint8_t> rgb(8 * 4 * 3);
  DeviceBuffer<float> disp(8 * 4);
  const ImageView<const std::uint8_t> good_rgb{rgb.get(), 8, 4, 3, 24};
  const ImageView<const float> good_disp{disp.get(), 8, 4, 1, 8};
  EXPECT_EQ(launch_srgb8_to_lab({rgb.get(), 8, 4, 1, 24}, good_disp, out.geometry(), out.level(0), nullptr).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(launch_srgb8_to_lab(good_rgb, {disp.get(), 7, 4, 1, 8}, out.geometry(), out.level(0), nullptr).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(launch_srgb8_to_lab(good_rgb, good_disp, out.geometry(), nullptr, nullptr).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(launch_srgb8_to_lab(good_rgb, good_disp, {8, 4, 7}, out.level(0), nullptr).code(),
            StatusCode::kInvalidArgument);
}

// --- joint level -----------------------------------------------------------------

// k' (eq. 15) of every valid centre in double, to find the pixels whose branch
// (k' > epsilon) rounding may tip. Marks them in `ambiguous`.
void mark_ambiguous(const cpu::LabPlanes& img, const ImageF& disp, int level, float sigma_image,
                    float sigma_disparity, float epsilon, std::vector<std::uint8_t>* ambiguous) {
  const int w = img.width(), h = img.height(), s = 1 << level;
  const double inv_si = 1.0 / (double(sigma_image) * (1 << level));
  const double inv_sd = 1.0 / (double(sigma_disparity) * (1 << level));
  ambiguous->assign(static_cast<std::size_t>(w) * h, 0);
#pragma omp parallel for schedule(static)
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const double pd = disp.at(x, y);
      if (!(pd >= 0.0)) continue;
      double kp = 0.0;
      for (int ty = -2; ty <= 2; ++ty)
        for (int tx = -2; tx <= 2; ++tx) {
          const int qx = x + tx * s, qy = y + ty * s;
          if (qx < 0 || qx >= w || qy < 0 || qy >= h) continue;
          const double dq = disp.at(qx, qy);
          if (!(dq >= 0.0)) continue;
          const double dL = img.L.at(x, y) - double(img.L.at(qx, qy));
          const double da = img.a.at(x, y) - double(img.a.at(qx, qy));
          const double db = img.b.at(x, y) - double(img.b.at(qx, qy));
          const double wi = std::exp(-(dL * dL + da * da + db * db) * inv_si);
          const double wd = std::exp(-(pd - dq) * (pd - dq) * inv_sd);
          kp += px::bspline_tap(tx) * px::bspline_tap(ty) * (1.0 - wd) * wi;
        }
      if (std::fabs(kp - epsilon) <= kDecisionMargin) (*ambiguous)[static_cast<std::size_t>(y) * w + x] = 1;
    }
}

struct JointCase {
  const char* name;
  bool noise;      // uniform random colours instead of the block pattern
  float missing;   // share of missing disparities
  float epsilon;
};

class CudaJointLevel : public ::testing::TestWithParam<JointCase> {};

TEST_P(CudaJointLevel, EveryLevelMatchesCpu) {
  DC_REQUIRE_GPU();
  const JointCase jc = GetParam();
  Params p;
  p.epsilon = jc.epsilon;
  const ImageU8 rgb = jc.noise ? noise_rgb(kW, kH, 11) : pattern_rgb(kW, kH, 11);
  // The CPU chain gives every level's input; each GPU level starts from it.
  std::array<cpu::LabPlanes, kMaxLevels + 1> c;
  std::array<cpu::LabPlanes, kMaxLevels + 1> g;
  std::array<ImageF, kMaxLevels + 1> d;
  cpu::srgb8_to_lab(rgb.cview(), c[0]);
  cpu::srgb8_to_lab(rgb.cview(), g[0]);
  cpu::sanitize_disparity(layered_disparity(kW, kH, 5, jc.missing).cview(), d[0]);
  ImageF tmp;
  for (int i = 0; i < kMaxLevels; ++i) {
    cpu::joint_level(c[i], d[i], i, p.sigma_image, p.sigma_disparity, p.epsilon, c[i + 1], d[i + 1]);
    g[i + 1].resize(kW, kH);
    for (int ch = 0; ch < 3; ++ch) cpu::unweighted_level(g[i].plane(ch), i, g[i + 1].plane(ch), tmp);
  }

  DeviceLevels in(kW, kH, 2), out(kW, kH, 2);
  const PlaneGeometry geo = in.geometry();
  for (RangeExp ex : {RangeExp::kHardware, RangeExp::kPolynomial}) {
    const char* exp_name = ex == RangeExp::kHardware ? "hardware exp" : "polynomial exp";
    for (int i = 0; i < kMaxLevels; ++i) {
      SCOPED_TRACE(std::string(exp_name) + ", level " + std::to_string(i));
      upload_level(c[i], &d[i], in.level(0), geo);
      upload_level(g[i], nullptr, in.level(1), geo);
      out.poison();
      ASSERT_TRUE(launch_joint_level(geo, i, p.sigma_image, p.sigma_disparity, p.epsilon, in.level(0), out.level(0),
                                     in.level(1), out.level(1), nullptr, ex));
      sync();
      ImageF gd;
      const cpu::LabPlanes gc = download_level(out.level(0), geo, &gd);
      const cpu::LabPlanes gg = download_level(out.level(1), geo);
      for (int ch = 0; ch < 3; ++ch) {
        const PlaneDiff e = compare_planes(c[i + 1].plane(ch), gc.plane(ch), kLevelLab);
        EXPECT_EQ(e.over, 0) << "image plane " << ch << ": " << e.to_string();
        const PlaneDiff u = compare_planes(g[i + 1].plane(ch), gg.plane(ch), kGaussLab);
        EXPECT_EQ(u.over, 0) << "unweighted plane " << ch << ": " << u.to_string();
      }
      std::vector<std::uint8_t> amb;
      mark_ambiguous(c[i], d[i], i, p.sigma_image, p.sigma_disparity, p.epsilon, &amb);
      const PlaneDiff ed = compare_planes(d[i + 1], gd, kLevelDisparityPx, &amb);
      EXPECT_EQ(ed.over, 0) << "disparity: " << ed.to_string();
      EXPECT_LE(ed.excluded, kMaxAmbiguousShare * kW * kH) << "too many pixels with k' at epsilon";
      double lab_max = 0;
      for (int ch = 0; ch < 3; ++ch) lab_max = std::max(lab_max, compare_planes(c[i + 1].plane(ch), gc.plane(ch), 1.0).max_abs);
      std::printf("[ measured ] %s, %s, level %d: image max |diff| %.3g; disparity %s\n", jc.name, exp_name, i,
                  lab_max, ed.to_string().c_str());
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Inputs, CudaJointLevel,
    ::testing::Values(JointCase{"pattern", false, 0.3f, 0.25f}, JointCase{"noise", true, 0.3f, 0.25f},
                      JointCase{"many_missing", false, 0.85f, 0.25f}, JointCase{"no_refinement", false, 0.1f, 1.0f},
                      JointCase{"eager_refinement", true, 0.1f, 0.02f}),
    [](const ::testing::TestParamInfo<JointCase>& i) { return std::string(i.param.name); });

TEST(CudaJointLevel, WithoutUnweightedGivesTheSameLevel) {
  DC_REQUIRE_GPU();
  Params p;
  cpu::LabPlanes lab;
  cpu::srgb8_to_lab(pattern_rgb(kW, kH, 2).cview(), lab);
  ImageF d;
  cpu::sanitize_disparity(layered_disparity(kW, kH, 2, 0.3f).cview(), d);
  DeviceLevels in(kW, kH, 1), a(kW, kH, 2), b(kW, kH, 1);
  const PlaneGeometry geo = in.geometry();
  upload_level(lab, &d, in.level(0), geo);
  // Level 0 with the unweighted input aliasing the image (as GpuDepthCue runs it).
  ASSERT_TRUE(launch_joint_level(geo, 0, p.sigma_image, p.sigma_disparity, p.epsilon, in.level(0), a.level(0),
                                 in.level(0), a.level(1), nullptr));
  ASSERT_TRUE(launch_joint_level(geo, 0, p.sigma_image, p.sigma_disparity, p.epsilon, in.level(0), b.level(0),
                                 nullptr, nullptr, nullptr));
  sync();
  ImageF da, db;
  const cpu::LabPlanes la = download_level(a.level(0), geo, &da);
  const cpu::LabPlanes lb = download_level(b.level(0), geo, &db);
  for (int ch = 0; ch < 3; ++ch) EXPECT_EQ(compare_planes(la.plane(ch), lb.plane(ch), 0.0).over, 0) << ch;
  EXPECT_EQ(compare_planes(da, db, 0.0).over, 0);
  // And the aliased unweighted output equals the CPU's unweighted level.
  ImageF ref, tmp;
  cpu::unweighted_level(lab.L, 0, ref, tmp);
  const PlaneDiff u = compare_planes(ref, download_level(a.level(1), geo).L, kGaussLab);
  EXPECT_EQ(u.over, 0) << u.to_string();
}

TEST(CudaJointLevel, RejectsBadArguments) {
  DC_REQUIRE_GPU();
  DeviceLevels in(16, 8, 2), out(16, 8, 2);
  const PlaneGeometry geo = in.geometry();
  EXPECT_EQ(launch_joint_level(geo, kMaxLevels, 40, 2, 0.25f, in.level(0), out.level(0), nullptr, nullptr, nullptr)
                .code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(launch_joint_level(geo, 0, 40, 2, 0.25f, nullptr, out.level(0), nullptr, nullptr, nullptr).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(
      launch_joint_level(geo, 0, 40, 2, 0.25f, in.level(0), out.level(0), in.level(1), nullptr, nullptr).code(),
      StatusCode::kInvalidArgument);
  EXPECT_EQ(launch_joint_level(geo, 0, 40, 2, 0.25f, in.level(0), in.level(0), nullptr, nullptr, nullptr).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(launch_joint_level(geo, 0, 0.0f, 2, 0.25f, in.level(0), out.level(0), nullptr, nullptr, nullptr).code(),
            StatusCode::kInvalidArgument);
}

// --- masked unweighted disparity --------------------------------------------------

TEST(CudaUnweightedDisparity, EveryLevelMatchesCpu) {
  DC_REQUIRE_GPU();
  for (float missing : {0.0f, 0.6f, 1.0f}) {
    ImageF d;
    cpu::sanitize_disparity(layered_disparity(kW, kH, 9, missing).cview(), d);
    const PlaneGeometry geo{kW, kH, frame_pitch(kW) + 5};
    DeviceBuffer<float> in(static_cast<std::size_t>(geo.pitch) * kH), out(static_cast<std::size_t>(geo.pitch) * kH);
    ImageF cur = ImageF::copy_of(d.cview());
    for (int i = 0; i < kMaxLevels; ++i) {
      SCOPED_TRACE("missing " + std::to_string(missing) + ", level " + std::to_string(i));
      ImageF ref;
      cpu::unweighted_level_masked(cur, i, ref);
      upload_plane(cur, in.get(), geo);
      out.poison();
      ASSERT_TRUE(launch_unweighted_masked_level(geo, i, {in.get(), geo.pitch, 1}, out.get(), nullptr));
      sync();
      const PlaneDiff e = compare_planes(ref, download_plane(out.get(), geo), kMaskedPx);
      EXPECT_EQ(e.over, 0) << e.to_string();
      cur = std::move(ref);
    }
  }
}

// --- recompose ---------------------------------------------------------------------

// The GPU decomposition of a frame, downloaded into the CPU's Decomposition (details
// formed as the CPU forms them, d_i = c_i - c_{i+1}).
void download_decomposition(const GpuDepthCue& gpu, int n, cpu::LabPlanes* lab0, cpu::Decomposition* dec) {
  const PlaneGeometry geo = gpu.geometry();
  std::array<cpu::LabPlanes, kMaxLevels + 1> c, g;
  for (int l = 0; l <= n; ++l) {
    c[l] = download_level(gpu.image_level(l), geo, l == n ? &dec->D_c : nullptr);
    g[l] = download_level(gpu.gauss_level(l), geo);
  }
  dec->levels = n;
  for (int l = 0; l < n; ++l) {
    dec->B_d[l].resize(geo.width, geo.height);
    dec->G_d[l].resize(geo.width, geo.height);
    for (int ch = 0; ch < 3; ++ch)
      for (int y = 0; y < geo.height; ++y)
        for (int x = 0; x < geo.width; ++x) {
          dec->B_d[l].plane(ch).at(x, y) = c[l].plane(ch).at(x, y) - c[l + 1].plane(ch).at(x, y);
          dec->G_d[l].plane(ch).at(x, y) = g[l].plane(ch).at(x, y) - g[l + 1].plane(ch).at(x, y);
        }
  }
  dec->B_c = std::move(c[n]);
  dec->G_c = std::move(g[n]);
  dec->U_c = download_plane(gpu.unweighted_disparity_coarse(n), geo);
  *lab0 = std::move(c[0]);
}

TEST(CudaRecompose, EveryEffectCombinationAndLevelCountMatchesCpu) {
  DC_REQUIRE_GPU();
  GpuDepthCue& gpu = *shared_gpu();
  ASSERT_TRUE(gpu.configure(kW, kH));
  // Device inputs with pitch != width.
  ImageU8 rgb = padded_copy(pattern_rgb(kW, kH, 21), 5, std::uint8_t{0});
  ImageF disp = padded_copy(layered_disparity(kW, kH, 21, 0.3f), 3, 0.0f);
  DeviceBuffer<std::uint8_t> d_rgb(rgb.stride() * kH), d_out(rgb.stride() * kH);
  DeviceBuffer<float> d_disp(disp.stride() * kH), d_ref(disp.stride() * kH);
  DC_CUDA_OK(cudaMemcpy(d_rgb.get(), rgb.data(), rgb.stride() * kH, cudaMemcpyHostToDevice));
  DC_CUDA_OK(cudaMemcpy(d_disp.get(), disp.data(), disp.stride() * kH * 4, cudaMemcpyHostToDevice));
  const FrameInput in{{d_rgb.get(), kW, kH, 3, rgb.stride()}, {d_disp.get(), kW, kH, 1, disp.stride()}};
  const FrameOutput out{{d_out.get(), kW, kH, 3, rgb.stride()}, {d_ref.get(), kW, kH, 1, disp.stride()}};
  // The recomposed Lab, in the frame geometry (as the GpuDepthCue's levels).
  DeviceBuffer<PixelLabD> lab_out(static_cast<std::size_t>(gpu.geometry().pitch) * kH);

  Params p;
  p.focus_mode = FocusMode::kDisparity;
  p.focus_disparity_px = 30.0f;  // layers 6..60 px: in front, at and behind the focus
  p.aperture_mm = 50.0f;         // blur radii up to ~13 px: eta up to ~3.7
  for (int n : {1, 2, 5, 8}) {
    p.levels = n;
    ASSERT_TRUE(gpu.enqueue_to_lab(in, nullptr));
    ASSERT_TRUE(gpu.enqueue_decompose(p, true, nullptr));
    ASSERT_TRUE(gpu.enqueue_unweighted_disparity(p, nullptr));
    sync();
    cpu::LabPlanes lab0;
    cpu::Decomposition dec;
    download_decomposition(gpu, n, &lab0, &dec);
    for (int mask = 0; mask < 16; ++mask) {
      p.effects = {(mask & 1) != 0, (mask & 2) != 0, (mask & 4) != 0, (mask & 8) != 0};
      SCOPED_TRACE("levels " + std::to_string(n) + ", effects " + std::to_string(mask));
      d_out.poison(0xA5);
      d_ref.poison(0xFF);
      lab_out.poison();
      ASSERT_TRUE(gpu.enqueue_recompose(p, out, nullptr, lab_out.get()));
      sync();
      cpu::LabPlanes ref;
      cpu::recompose(lab0, dec, p, ref);
      const cpu::LabPlanes got = download_level(lab_out.get(), gpu.geometry());
      for (int ch = 0; ch < 3; ++ch) {
        const PlaneDiff e = compare_planes(ref.plane(ch), got.plane(ch), kRecomposeLab);
        EXPECT_EQ(e.over, 0) << "plane " << ch << ": " << e.to_string();
      }
      ImageU8 ref8(kW, kH, 3), got8(kW, kH, 3);
      cpu::lab_to_srgb8(ref, ref8.view());
      DC_CUDA_OK(cudaMemcpy2D(got8.data(), got8.stride(), d_out.get(), rgb.stride(), kW * 3, kH,
                              cudaMemcpyDeviceToHost));
      const ByteDiff bd = compare_bytes(ref8.cview(), got8.cview());
      EXPECT_LE(bd.max_abs, kMaxByteDiff) << bd.to_string();
      EXPECT_LE(bd.off_by_one, kMaxOffByOneShare * kW * kH * 3) << bd.to_string();
      // D_c is copied out exactly; the row padding of the outputs stays untouched.
      ImageF refined(kW, kH);
      DC_CUDA_OK(cudaMemcpy2D(refined.data(), refined.stride() * 4, d_ref.get(), disp.stride() * 4, kW * 4, kH,
                              cudaMemcpyDeviceToHost));
      EXPECT_EQ(compare_planes(dec.D_c, refined, 0.0).over, 0);
      std::vector<std::uint8_t> raw(rgb.stride() * kH);
      DC_CUDA_OK(cudaMemcpy(raw.data(), d_out.get(), raw.size(), cudaMemcpyDeviceToHost));
      long long pad_touched = 0;
      for (int y = 0; y < kH; ++y)
        for (std::ptrdiff_t x = kW * 3; x < rgb.stride(); ++x) pad_touched += raw[y * rgb.stride() + x] != 0xA5;
      EXPECT_EQ(pad_touched, 0) << "bytes written outside the rows";
    }
  }
}


// The fill median's inputs on the device and on the host: the test pattern (rows
// padded by `rgb_pad` / `disp_pad` pixels), 35 % holes, optionally row 7 without a
// valid pixel; and cpu::fill_median's map for a window.
struct FillMedianCase {
  int w, h;
  ImageU8 rgb, host_rgb;
  ImageF disp, sane;
  DeviceBuffer<std::uint8_t> d_rgb;
  DeviceBuffer<float> d_disp;
  FillMedianCase(int rgb_pad, int disp_pad, bool empty_row, int width = kW, int height = kH)
      : w(width),
        h(height),
        rgb(padded_copy(pattern_rgb(w, h, 23), rgb_pad, std::uint8_t{0})),
        host_rgb(w, h, 3),
        disp(padded_copy(layered_disparity(w, h, 23, 0.35f), disp_pad, 0.0f)),
        d_rgb(rgb.stride() * h),
        d_disp(disp.stride() * h) {
    if (empty_row)
      for (int x = 0; x < w; ++x) disp.at(x, 7) = -1.0f;
    upload();
  }
  // Copies disp (and rgb) to the device and sanitises the host's copy again: after
  // a test has changed disp.
  void upload() {
    DC_CUDA_OK(cudaMemcpy(d_rgb.get(), rgb.data(), rgb.stride() * h, cudaMemcpyHostToDevice));
    DC_CUDA_OK(cudaMemcpy(d_disp.get(), disp.data(), disp.stride() * h * 4, cudaMemcpyHostToDevice));
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < 3; ++c) host_rgb.at(x, y, c) = rgb.at(x, y, c);
    // The frame is w wide: the padding columns (0.0, a valid disparity) are not
    // part of it.
    cpu::sanitize_disparity(ImageView<const float>(disp.data(), w, h, 1, disp.stride()), sane);
  }
  FrameInput input() const {
    return {{d_rgb.get(), w, h, 3, rgb.stride()}, {d_disp.get(), w, h, 1, disp.stride()}};
  }
  ImageF reference(const FillMedianParams& f) const {
    FillMedianTables tables;
    make_fill_median_tables(f.radius, f.sigma_color, f.sigma_space, &tables);
    ImageF filled, ref;
    cpu::fill_median(host_rgb.cview(), sane.cview(), tables, &filled, &ref);
    return ref;
  }
};

// The stage alone on the case's inputs (to_lab, then the fill median), for a GPU
// configured to the case's size: the refined map it leaves in the finest level.
ImageF run_fill_median(GpuDepthCue& gpu, const FillMedianCase& c, const Params& p) {
  const FrameInput in = c.input();
  EXPECT_TRUE(gpu.enqueue_to_lab(in, nullptr));
  EXPECT_TRUE(gpu.enqueue_fill_median(in, p, nullptr));
  sync();
  ImageF got;
  (void)download_level(gpu.image_level(p.levels), gpu.geometry(), &got);
  return got;
}

TEST(CudaFillMedian, MatchesCpuExactlyWithAndWithoutRowPaddingAndAnEmptyRow) {
  // The same stage with the inputs' row padding and the row without a valid pixel
  // each on or off, to tell which one the GPU handles unlike the CPU.
  DC_REQUIRE_GPU();
  GpuDepthCue& gpu = *shared_gpu();
  ASSERT_TRUE(gpu.configure(kW, kH));
  for (const int pad : {0, 3})
    for (const bool empty_row : {false, true}) {
      SCOPED_TRACE("pad " + std::to_string(pad) + (empty_row ? ", an empty row" : ", no empty row"));
      const FillMedianCase c(pad, pad, empty_row);
      Params p;
      const ImageF got = run_fill_median(gpu, c, p);
      const auto diff = compare_planes(c.reference(p.fill_median), got, 0.0);
      EXPECT_EQ(diff.over, 0) << "worst at (" << diff.worst_x << ", " << diff.worst_y << ")";
    }
}

TEST(CudaFillMedian, MatchesCpuExactlyAtTheRowFillsTileWidths) {
  // The row fill works in tiles of 256 pixels a block, carrying the nearest valid
  // pixel from tile to tile: widths below, at and just past one and two tiles, and
  // rows whose only valid pixel is the first or the last (the carry across every
  // tile, either way), against cpu::fill_median bit for bit.
  DC_REQUIRE_GPU();
  GpuDepthCue& gpu = *shared_gpu();
  for (const int w : {200, 256, 257, 512, 513}) {
    SCOPED_TRACE("width " + std::to_string(w));
    const int h = 40;
    FillMedianCase c(0, 2, true, w, h);
    for (int x = 0; x < w; ++x) {
      c.disp.at(x, 3) = x == 0 ? 12.5f : -1.0f;
      c.disp.at(x, 5) = x == w - 1 ? 30.25f : -1.0f;
      c.disp.at(x, 9) = x == 0 || x == w - 1 ? 8.0f + static_cast<float>(x % 7) : -1.0f;
    }
    c.upload();
    ASSERT_TRUE(gpu.configure(w, h));
    Params p;
    const ImageF got = run_fill_median(gpu, c, p);
    const ImageF ref = c.reference(p.fill_median);
    const auto diff = compare_planes(ref, got, 0.0);
    EXPECT_EQ(diff.over, 0) << "worst at (" << diff.worst_x << ", " << diff.worst_y << "): cpu "
                            << (diff.worst_x >= 0 ? ref.at(diff.worst_x, diff.worst_y) : 0.0f) << ", gpu "
                            << (diff.worst_x >= 0 ? got.at(diff.worst_x, diff.worst_y) : 0.0f);
  }
}

TEST(CudaFillMedian, MatchesCpuExactlyAfterTheJointPass) {
  // The stage as GpuDepthCue runs it (after to_lab and the joint pass, over the
  // joint pass's D_c), for two windows (the second re-uploads the tables), against
  // cpu::fill_median bit for bit; the L, a, b of c_levels stay the joint pass's.
  DC_REQUIRE_GPU();
  GpuDepthCue& gpu = *shared_gpu();
  ASSERT_TRUE(gpu.configure(kW, kH));
  const FillMedianCase c(5, 3, true);
  const FrameInput in = c.input();
  // Every kernel the stage launches (radius 1-2: 1 slot a lane, 3: 2, 4: 3, 5: 4,
  // 6: 6; 7 and 8: the 10-slot kernel).
  for (const FillMedianParams f :
       {FillMedianParams{}, FillMedianParams{3, 20.0f, 2.0f}, FillMedianParams{1, 8.0f, 6.0f},
        FillMedianParams{4, 8.0f, 6.0f}, FillMedianParams{5, 12.0f, 3.0f}, FillMedianParams{7, 8.0f, 6.0f},
        FillMedianParams{8, 30.0f, 4.0f}}) {
    SCOPED_TRACE("radius " + std::to_string(f.radius));
    Params p;
    p.fill_median = f;
    ASSERT_TRUE(gpu.enqueue_to_lab(in, nullptr));
    ASSERT_TRUE(gpu.enqueue_decompose(p, false, nullptr));
    sync();
    const cpu::LabPlanes before = download_level(gpu.image_level(p.levels), gpu.geometry());
    ASSERT_TRUE(gpu.enqueue_fill_median(in, p, nullptr));
    sync();
    ImageF got;
    const cpu::LabPlanes after = download_level(gpu.image_level(p.levels), gpu.geometry(), &got);
    const ImageF ref = c.reference(f);
    const auto diff = compare_planes(ref, got, 0.0);
    // Where they differ: the hole pixels against the valid ones, and the columns.
    long holes = 0, valid = 0, xmin = kW, xmax = -1;
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x)
        if (!(ref.at(x, y) == got.at(x, y))) {
          (c.sane.at(x, y) >= 0 ? valid : holes) += 1;
          xmin = std::min<long>(xmin, x);
          xmax = std::max<long>(xmax, x);
        }
    EXPECT_EQ(diff.over, 0) << "worst at (" << diff.worst_x << ", " << diff.worst_y << "): cpu "
                            << (diff.worst_x >= 0 ? ref.at(diff.worst_x, diff.worst_y) : 0.0f) << ", gpu "
                            << (diff.worst_x >= 0 ? got.at(diff.worst_x, diff.worst_y) : 0.0f) << "; " << holes
                            << " holes and " << valid << " valid pixels differ, columns " << xmin << ".." << xmax;
    for (int ch = 0; ch < 3; ++ch) EXPECT_EQ(compare_planes(before.plane(ch), after.plane(ch), 0.0).over, 0);
  }
}

}  // namespace
}  // namespace depthcue::cuda::test
