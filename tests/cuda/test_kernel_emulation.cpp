// The CUDA kernels' per-pixel code and thread-to-pixel mapping, run on the CPU
// (depthcue/cuda/host_emulation.h), held to the CPU reference. Needs no GPU: it
// runs in CI, so the kernels' logic is checked on every build; the GPU tests
// (test_stages.cpp) then add the GPU's own arithmetic. Output planes start as
// NaN, so a pixel no thread writes fails.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <vector>

#include "depthcue/cpu_reference.h"
#include "depthcue/cuda/host_emulation.h"
#include "depthcue/fill_median.h"
#include "depthcue/pixel_formulas.h"
#include "gpu_test_util.h"
#include "tolerances.h"

namespace depthcue::cuda::test {
namespace {

constexpr int kW = 263;  // odd sizes; the coarse levels' taps reach past the borders
constexpr int kH = 191;

// Host level planes laid out as the GPU's (pitch != width), NaN-filled.
class HostLevels {
 public:
  HostLevels(int w, int h, int n)
      : g_{w, h, w + 9}, mem_(static_cast<std::size_t>(g_.pitch) * h * n, PixelLabD{NAN, NAN, NAN, NAN}) {}
  PlaneGeometry geometry() const { return g_; }
  PixelLabD* level(int i) { return mem_.data() + static_cast<std::size_t>(g_.pitch) * g_.height * i; }
  void put(const cpu::LabPlanes& lab, const ImageF* d, int i) {
    for (int y = 0; y < g_.height; ++y)
      for (int x = 0; x < g_.width; ++x)
        level(i)[y * g_.pitch + x] = {lab.L.at(x, y), lab.a.at(x, y), lab.b.at(x, y), d ? d->at(x, y) : 0.0f};
  }
  cpu::LabPlanes get(int i, ImageF* d = nullptr) {
    cpu::LabPlanes lab;
    lab.resize(g_.width, g_.height);
    if (d) d->resize(g_.width, g_.height);
    for (int y = 0; y < g_.height; ++y)
      for (int x = 0; x < g_.width; ++x) {
        const PixelLabD& p = level(i)[y * g_.pitch + x];
        lab.L.at(x, y) = p.L;
        lab.a.at(x, y) = p.a;
        lab.b.at(x, y) = p.b;
        if (d) d->at(x, y) = p.d;
      }
    return lab;
  }

 private:
  PlaneGeometry g_;
  std::vector<PixelLabD> mem_;
};

// A float plane laid out as the GPU's.
struct HostPlane {
  PlaneGeometry g;
  std::vector<float> v;
  HostPlane(int w, int h) : g{w, h, w + 5}, v(static_cast<std::size_t>(g.pitch) * h, NAN) {}
  void put(const ImageF& src) {
    for (int y = 0; y < g.height; ++y)
      for (int x = 0; x < g.width; ++x) v[y * g.pitch + x] = src.at(x, y);
  }
  ImageF get() const {
    ImageF out(g.width, g.height);
    for (int y = 0; y < g.height; ++y)
      for (int x = 0; x < g.width; ++x) out.at(x, y) = v[y * g.pitch + x];
    return out;
  }
};

TEST(CudaKernelEmulation, ToLabMatchesCpu) {
  // Every (r, g) pair with b in steps of 5: 256 x 256 x 52 colours.
  const int w = 256 * 4, h = 256 * 13;
  ImageU8 rgb(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int i = y * w + x;
      rgb.at(x, y, 0) = static_cast<std::uint8_t>(i & 0xFF);
      rgb.at(x, y, 1) = static_cast<std::uint8_t>((i >> 8) & 0xFF);
      rgb.at(x, y, 2) = static_cast<std::uint8_t>(std::min(255, 5 * (i >> 16)));
    }
  const ImageF disp = layered_disparity(w, h, 1, 0.3f);
  HostLevels out(w, h, 1);
  ASSERT_TRUE(emulation::srgb8_to_lab(rgb.cview(), disp.cview(), out.geometry(), out.level(0)));
  ImageF got_d;
  const cpu::LabPlanes got = out.get(0, &got_d);
  cpu::LabPlanes ref;
  cpu::srgb8_to_lab(rgb.cview(), ref);
  ImageF ref_d;
  cpu::sanitize_disparity(disp.cview(), ref_d);
  EXPECT_EQ(compare_planes(ref.L, got.L, kLabL).over, 0);
  EXPECT_EQ(compare_planes(ref.a, got.a, kLabAB).over, 0);
  EXPECT_EQ(compare_planes(ref.b, got.b, kLabAB).over, 0);
  EXPECT_EQ(compare_planes(ref_d, got_d, 0.0).over, 0);
}

TEST(CudaKernelEmulation, ToLabChecksArguments) {
  HostLevels out(8, 4, 1);
  ImageU8 rgb(8, 4, 3);
  ImageF d(8, 4);
  EXPECT_EQ(emulation::srgb8_to_lab(rgb.cview(), d.cview(), out.geometry(), nullptr).code(),
            StatusCode::kInvalidArgument);
  ImageF wrong(9, 4);
  EXPECT_EQ(emulation::srgb8_to_lab(rgb.cview(), wrong.cview(), out.geometry(), out.level(0)).code(),
            StatusCode::kInvalidArgument);
}

// The CPU chain of every level (c_i, g_i, D_i), then every emulated level from the
// CPU's own input of that level.
void check_joint_levels(const ImageU8& rgb, float missing, float epsilon) {
  Params p;
  p.epsilon = epsilon;
  std::array<cpu::LabPlanes, kMaxLevels + 1> c, g;
  std::array<ImageF, kMaxLevels + 1> d;
  cpu::srgb8_to_lab(rgb.cview(), c[0]);
  cpu::srgb8_to_lab(rgb.cview(), g[0]);
  cpu::sanitize_disparity(layered_disparity(kW, kH, 4, missing).cview(), d[0]);
  ImageF tmp;
  for (int i = 0; i < kMaxLevels; ++i) {
    SCOPED_TRACE("level " + std::to_string(i));
    cpu::joint_level(c[i], d[i], i, p.sigma_image, p.sigma_disparity, p.epsilon, c[i + 1], d[i + 1]);
    g[i + 1].resize(kW, kH);
    for (int ch = 0; ch < 3; ++ch) cpu::unweighted_level(g[i].plane(ch), i, g[i + 1].plane(ch), tmp);
    HostLevels in(kW, kH, 2);
    in.put(c[i], &d[i], 0);
    in.put(g[i], nullptr, 1);
    for (RangeExp ex : {RangeExp::kHardware, RangeExp::kPolynomial}) {
      SCOPED_TRACE(ex == RangeExp::kHardware ? "hardware exp" : "polynomial exp");
      HostLevels out(kW, kH, 2);
      ASSERT_TRUE(emulation::joint_level(in.geometry(), i, p.sigma_image, p.sigma_disparity, p.epsilon, in.level(0),
                                         out.level(0), in.level(1), out.level(1), ex));
      ImageF gd;
      const cpu::LabPlanes gc = out.get(0, &gd);
      const cpu::LabPlanes gg = out.get(1);
      for (int ch = 0; ch < 3; ++ch) {
        const PlaneDiff e = compare_planes(c[i + 1].plane(ch), gc.plane(ch), kLevelLab);
        EXPECT_EQ(e.over, 0) << "image plane " << ch << ": " << e.to_string();
        const PlaneDiff u = compare_planes(g[i + 1].plane(ch), gg.plane(ch), kGaussLab);
        EXPECT_EQ(u.over, 0) << "unweighted plane " << ch << ": " << u.to_string();
      }
      // The host build evaluates k' with (nearly) the CPU's operations; the few
      // pixels whose k' sits at epsilon may still branch apart: counted against the
      // same bound as on the GPU.
      const PlaneDiff ed = compare_planes(d[i + 1], gd, kLevelDisparityPx);
      EXPECT_LE(ed.over, kMaxAmbiguousShare * kW * kH) << "disparity: " << ed.to_string();
      // Without the unweighted image the same kernel writes the same level.
      HostLevels out2(kW, kH, 1);
      ASSERT_TRUE(emulation::joint_level(in.geometry(), i, p.sigma_image, p.sigma_disparity, p.epsilon, in.level(0),
                                         out2.level(0), nullptr, nullptr, ex));
      ImageF gd2;
      const cpu::LabPlanes gc2 = out2.get(0, &gd2);
      for (int ch = 0; ch < 3; ++ch) EXPECT_EQ(compare_planes(gc.plane(ch), gc2.plane(ch), 0.0).over, 0);
      EXPECT_EQ(compare_planes(gd, gd2, 0.0).over, 0);
    }
  }
}

TEST(CudaKernelEmulation, JointLevelsMatchCpuOnPattern) { check_joint_levels(pattern_rgb(kW, kH, 3), 0.3f, 0.25f); }
TEST(CudaKernelEmulation, JointLevelsMatchCpuOnNoiseWithManyMissing) {
  check_joint_levels(noise_rgb(kW, kH, 3), 0.85f, 0.1f);
}

TEST(CudaKernelEmulation, MaskedUnweightedLevelsMatchCpu) {
  for (float missing : {0.0f, 0.7f, 1.0f}) {
    ImageF cur;
    cpu::sanitize_disparity(layered_disparity(kW, kH, 6, missing).cview(), cur);
    for (int i = 0; i < kMaxLevels; ++i) {
      SCOPED_TRACE("missing " + std::to_string(missing) + ", level " + std::to_string(i));
      ImageF ref;
      cpu::unweighted_level_masked(cur, i, ref);
      HostPlane in(kW, kH), out(kW, kH);
      in.put(cur);
      ASSERT_TRUE(emulation::unweighted_masked_level(in.g, i, {in.v.data(), in.g.pitch, 1}, out.v.data()));
      const PlaneDiff e = compare_planes(ref, out.get(), kMaskedPx);
      EXPECT_EQ(e.over, 0) << e.to_string();
      // The same from the d of 16-byte level pixels (step 4: how level 0 reads D_c).
      HostLevels lv(kW, kH, 1);
      cpu::LabPlanes zero;
      zero.resize(kW, kH);
      zero.L.fill(0.0f);
      zero.a.fill(0.0f);
      zero.b.fill(0.0f);
      lv.put(zero, &cur, 0);
      HostPlane out4(kW, kH);
      out4.g.pitch = lv.geometry().pitch;
      out4.v.assign(static_cast<std::size_t>(out4.g.pitch) * kH, NAN);
      ASSERT_TRUE(emulation::unweighted_masked_level(out4.g, i, {&lv.level(0)->d, lv.geometry().pitch * 4, 4},
                                                     out4.v.data()));
      EXPECT_EQ(compare_planes(out.get(), out4.get(), 0.0).over, 0) << "step 4 differs from step 1";
      cur = std::move(ref);
    }
  }
}

TEST(CudaKernelEmulation, RecomposeMatchesCpuForEveryEffectCombination) {
  const int n = 5;
  Params p;
  p.levels = n;
  p.focus_mode = FocusMode::kDisparity;
  p.focus_disparity_px = 30.0f;
  p.aperture_mm = 50.0f;
  // The levels, as the GPU keeps them.
  std::array<cpu::LabPlanes, kMaxLevels + 1> c, g;
  std::array<ImageF, kMaxLevels + 1> d;
  const ImageU8 rgb = pattern_rgb(kW, kH, 8);
  cpu::srgb8_to_lab(rgb.cview(), c[0]);
  cpu::srgb8_to_lab(rgb.cview(), g[0]);
  cpu::sanitize_disparity(layered_disparity(kW, kH, 8, 0.3f).cview(), d[0]);
  ImageF tmp;
  for (int i = 0; i < n; ++i) {
    cpu::joint_level(c[i], d[i], i, p.sigma_image, p.sigma_disparity, p.epsilon, c[i + 1], d[i + 1]);
    g[i + 1].resize(kW, kH);
    for (int ch = 0; ch < 3; ++ch) cpu::unweighted_level(g[i].plane(ch), i, g[i + 1].plane(ch), tmp);
  }
  ImageF u = ImageF::copy_of(d[n].cview());
  for (int i = 0; i < n; ++i) {
    ImageF next;
    cpu::unweighted_level_masked(u, i, next);
    u = std::move(next);
  }
  cpu::Decomposition dec;
  dec.levels = n;
  for (int l = 0; l < n; ++l) {
    dec.B_d[l].resize(kW, kH);
    dec.G_d[l].resize(kW, kH);
    for (int ch = 0; ch < 3; ++ch)
      for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x) {
          dec.B_d[l].plane(ch).at(x, y) = c[l].plane(ch).at(x, y) - c[l + 1].plane(ch).at(x, y);
          dec.G_d[l].plane(ch).at(x, y) = g[l].plane(ch).at(x, y) - g[l + 1].plane(ch).at(x, y);
        }
  }
  for (int ch = 0; ch < 3; ++ch) {
    dec.B_c.plane(ch) = ImageF::copy_of(c[n].plane(ch).cview());
    dec.G_c.plane(ch) = ImageF::copy_of(g[n].plane(ch).cview());
  }
  dec.D_c = ImageF::copy_of(d[n].cview());
  dec.U_c = ImageF::copy_of(u.cview());

  HostLevels levels(kW, kH, 2 * (n + 1));
  HostPlane uplane(kW, kH);
  uplane.g.pitch = levels.geometry().pitch;  // the recomposition reads U_c with the frame pitch
  uplane.v.assign(static_cast<std::size_t>(uplane.g.pitch) * kH, NAN);
  RecomposeLevels lv;
  lv.levels = n;
  for (int l = 0; l <= n; ++l) {
    levels.put(c[l], l == n ? &d[n] : nullptr, 2 * l);
    levels.put(g[l], nullptr, 2 * l + 1);
    lv.c[l] = levels.level(2 * l);
    lv.g[l] = levels.level(2 * l + 1);
  }
  uplane.put(u);
  lv.U_c = uplane.v.data();

  for (int mask = 0; mask < 16; ++mask) {
    SCOPED_TRACE("effects " + std::to_string(mask));
    p.effects = {(mask & 1) != 0, (mask & 2) != 0, (mask & 4) != 0, (mask & 8) != 0};
    ImageU8 rgb_out(kW, kH, 3);
    rgb_out.fill(0xA5);
    ImageF refined(kW, kH);
    refined.fill(NAN);
    // lab_out uses the frame geometry of the levels.
    std::vector<PixelLabD> lab_out(static_cast<std::size_t>(levels.geometry().pitch) * kH,
                                   PixelLabD{NAN, NAN, NAN, NAN});
    ASSERT_TRUE(
        emulation::recompose(levels.geometry(), lv, p, rgb_out.view(), refined.view(), lab_out.data()));
    cpu::LabPlanes ref;
    cpu::recompose(c[0], dec, p, ref);
    for (int ch = 0; ch < 3; ++ch) {
      ImageF got(kW, kH);
      for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x) {
          const PixelLabD& q = lab_out[y * levels.geometry().pitch + x];
          got.at(x, y) = ch == 0 ? q.L : (ch == 1 ? q.a : q.b);
        }
      const PlaneDiff e = compare_planes(ref.plane(ch), got, kRecomposeLab);
      EXPECT_EQ(e.over, 0) << "plane " << ch << ": " << e.to_string();
    }
    ImageU8 ref8(kW, kH, 3);
    cpu::lab_to_srgb8(ref, ref8.view());
    const ByteDiff bd = compare_bytes(ref8.cview(), rgb_out.cview());
    EXPECT_LE(bd.max_abs, kMaxByteDiff) << bd.to_string();
    EXPECT_EQ(compare_planes(dec.D_c, refined, 0.0).over, 0);
  }
}


TEST(CudaKernelEmulation, FillMedianMatchesCpuExactly) {
  // The three kernels' rules (the row fill's nearest valid pixels each way and
  // fill_value, the empty rows, the median search over the gathered window) against
  // cpu::fill_median, bit for bit (the row fill's tiles are the GPU test's): an odd width, many
  // holes, rows with no valid pixel at the top, in the middle and at the bottom,
  // and the LR band at the left; the smallest, the default and the largest window,
  // and once with every valid disparity off the layers' values by a different
  // fraction (many distinct values a window, so the search takes its longest).
  struct Case {
    int w;
    FillMedianParams f;
    bool jitter;
  };
  for (const Case k : {Case{kW, FillMedianParams{}, false}, Case{700, FillMedianParams{}, false},
                       Case{kW, FillMedianParams{1, 8.0f, 6.0f}, false}, Case{kW, FillMedianParams{8, 30.0f, 4.0f}, true},
                       Case{kW, FillMedianParams{}, true}}) {
    const int w = k.w;
    const FillMedianParams f = k.f;
    SCOPED_TRACE("width " + std::to_string(w) + ", radius " + std::to_string(f.radius) +
                 (k.jitter ? ", jittered values" : ""));
    const int h = 61;
    ImageU8 rgb = pattern_rgb(w, h, 9u);
    ImageF disp = layered_disparity(w, h, 4, 0.35f);
    if (k.jitter)
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          if (disp.at(x, y) >= 0.0f) disp.at(x, y) += static_cast<float>((x * 7919 + y * 104729) % 1000) * 1e-3f;
    for (int x = 0; x < w; ++x) disp.at(x, 0) = disp.at(x, 30) = disp.at(x, 31) = disp.at(x, h - 1) = -1.0f;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < 20; ++x) disp.at(x, y) = -1.0f;
    HostLevels levels(w, h, 2);
    ASSERT_TRUE(emulation::srgb8_to_lab(rgb.cview(), disp.cview(), levels.geometry(), levels.level(0)));
    FillMedianTables tables;
    make_fill_median_tables(f.radius, f.sigma_color, f.sigma_space, &tables);
    std::vector<float> filled(static_cast<std::size_t>(levels.geometry().pitch) * h, NAN);
    std::vector<int> row_has(static_cast<std::size_t>(h), -7);
    ASSERT_TRUE(emulation::fill_median(levels.geometry(), levels.level(0), rgb.cview(), &tables, filled.data(),
                                       row_has.data(), levels.level(1)));
    ImageF got;
    (void)levels.get(1, &got);
    ImageF sane, ref_filled, ref;
    cpu::sanitize_disparity(disp.cview(), sane);
    cpu::fill_median(rgb.cview(), sane.cview(), tables, &ref_filled, &ref);
    EXPECT_EQ(compare_planes(ref, got, 0.0).over, 0);
    EXPECT_EQ(row_has[0], 0);
    EXPECT_EQ(row_has[1], 1);
    // Arguments: a grey image is refused naming it.
    ImageU8 grey(w, h, 1);
    const Status s = emulation::fill_median(levels.geometry(), levels.level(0), grey.cview(), &tables, filled.data(),
                                            row_has.data(), levels.level(1));
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(s.message().find("RGB"), std::string::npos) << s.message();
  }
}

}  // namespace
}  // namespace depthcue::cuda::test
