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
#include "depthcue/pixel_formulas.h"
#include "gpu_test_util.h"
#include "tolerances.h"

namespace depthcue::cuda::test {
namespace {

constexpr int kW = 331;  // odd sizes; the coarse levels' taps reach past the borders
constexpr int kH = 239;

// Host planes laid out as the GPU's frame planes (pitch != width), NaN-filled.
class HostPlanes {
 public:
  HostPlanes(int w, int h, int n) : g_{w, h, w + 9}, mem_(static_cast<std::size_t>(g_.pitch) * h * n, NAN) {}
  PlaneGeometry geometry() const { return g_; }
  float* plane(int i) { return mem_.data() + static_cast<std::size_t>(g_.pitch) * g_.height * i; }
  LabDevice lab(int first) { return {plane(first), plane(first + 1), plane(first + 2)}; }
  void put(const ImageF& src, int i) {
    for (int y = 0; y < g_.height; ++y)
      for (int x = 0; x < g_.width; ++x) plane(i)[y * g_.pitch + x] = src.at(x, y);
  }
  void put(const cpu::LabPlanes& src, int first) {
    for (int c = 0; c < 3; ++c) put(src.plane(c), first + c);
  }
  ImageF get(int i) {
    ImageF out(g_.width, g_.height);
    for (int y = 0; y < g_.height; ++y)
      for (int x = 0; x < g_.width; ++x) out.at(x, y) = plane(i)[y * g_.pitch + x];
    return out;
  }

 private:
  PlaneGeometry g_;
  std::vector<float> mem_;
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
  HostPlanes out(w, h, 4);
  ASSERT_TRUE(emulation::srgb8_to_lab(rgb.cview(), disp.cview(), out.geometry(), out.lab(0), out.plane(3)));
  cpu::LabPlanes ref;
  cpu::srgb8_to_lab(rgb.cview(), ref);
  ImageF ref_d;
  cpu::sanitize_disparity(disp.cview(), ref_d);
  EXPECT_EQ(compare_planes(ref.L, out.get(0), kLabL).over, 0);
  EXPECT_EQ(compare_planes(ref.a, out.get(1), kLabAB).over, 0);
  EXPECT_EQ(compare_planes(ref.b, out.get(2), kLabAB).over, 0);
  EXPECT_EQ(compare_planes(ref_d, out.get(3), 0.0).over, 0);
}

TEST(CudaKernelEmulation, ToLabChecksArguments) {
  HostPlanes out(8, 4, 4);
  ImageU8 rgb(8, 4, 3);
  ImageF d(8, 4);
  EXPECT_EQ(emulation::srgb8_to_lab(rgb.cview(), d.cview(), out.geometry(), LabDevice{}, out.plane(3)).code(),
            StatusCode::kInvalidArgument);
  ImageF wrong(9, 4);
  EXPECT_EQ(emulation::srgb8_to_lab(rgb.cview(), wrong.cview(), out.geometry(), out.lab(0), out.plane(3)).code(),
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
    HostPlanes in(kW, kH, 7), out(kW, kH, 7);
    in.put(c[i], 0);
    in.put(d[i], 3);
    in.put(g[i], 4);
    ASSERT_TRUE(emulation::joint_level(in.geometry(), i, p.sigma_image, p.sigma_disparity, p.epsilon, in.lab(0),
                                       in.plane(3), out.lab(0), out.plane(3), in.lab(4), out.lab(4)));
    for (int ch = 0; ch < 3; ++ch) {
      const PlaneDiff e = compare_planes(c[i + 1].plane(ch), out.get(ch), kLevelLab);
      EXPECT_EQ(e.over, 0) << "image plane " << ch << ": " << e.to_string();
      const PlaneDiff u = compare_planes(g[i + 1].plane(ch), out.get(4 + ch), kGaussLab);
      EXPECT_EQ(u.over, 0) << "unweighted plane " << ch << ": " << u.to_string();
    }
    // The host build of the kernel evaluates k' with the CPU's own operations
    // (no FMA on a baseline x86-64 or where the CPU reference does not fuse), so no
    // pixel is excluded here; a few may still differ where the CPU's vectorised
    // clones fuse: they are counted against the same bound as on the GPU.
    const PlaneDiff ed = compare_planes(d[i + 1], out.get(3), kLevelDisparityPx);
    EXPECT_LE(ed.over, kMaxAmbiguousShare * kW * kH) << "disparity: " << ed.to_string();
    // Without the unweighted image the same kernel writes the same two outputs.
    HostPlanes out2(kW, kH, 4);
    ASSERT_TRUE(emulation::joint_level(in.geometry(), i, p.sigma_image, p.sigma_disparity, p.epsilon, in.lab(0),
                                       in.plane(3), out2.lab(0), out2.plane(3), ConstLabDevice{}, LabDevice{}));
    for (int ch = 0; ch < 4; ++ch) EXPECT_EQ(compare_planes(out.get(ch), out2.get(ch), 0.0).over, 0);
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
      HostPlanes in(kW, kH, 1), out(kW, kH, 1);
      in.put(cur, 0);
      ASSERT_TRUE(emulation::unweighted_masked_level(in.geometry(), i, in.plane(0), out.plane(0)));
      const PlaneDiff e = compare_planes(ref, out.get(0), kMaskedPx);
      EXPECT_EQ(e.over, 0) << e.to_string();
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

  HostPlanes levels(kW, kH, 6 * (n + 1) + 2);
  RecomposeLevels lv;
  lv.levels = n;
  for (int l = 0; l <= n; ++l) {
    levels.put(c[l], 6 * l);
    levels.put(g[l], 6 * l + 3);
    lv.c[l] = levels.lab(6 * l);
    lv.g[l] = levels.lab(6 * l + 3);
  }
  levels.put(d[n], 6 * (n + 1));
  levels.put(u, 6 * (n + 1) + 1);
  lv.D_c = levels.plane(6 * (n + 1));
  lv.U_c = levels.plane(6 * (n + 1) + 1);

  for (int mask = 0; mask < 16; ++mask) {
    SCOPED_TRACE("effects " + std::to_string(mask));
    p.effects = {(mask & 1) != 0, (mask & 2) != 0, (mask & 4) != 0, (mask & 8) != 0};
    HostPlanes lab(kW, kH, 4);
    ImageU8 rgb_out(kW, kH, 3);
    rgb_out.fill(0xA5);
    ASSERT_TRUE(emulation::recompose(levels.geometry(), lv, p, rgb_out.view(),
                                     {lab.plane(3), kW, kH, 1, lab.geometry().pitch}, lab.lab(0)));
    cpu::LabPlanes ref;
    cpu::recompose(c[0], dec, p, ref);
    for (int ch = 0; ch < 3; ++ch) {
      const PlaneDiff e = compare_planes(ref.plane(ch), lab.get(ch), kRecomposeLab);
      EXPECT_EQ(e.over, 0) << "plane " << ch << ": " << e.to_string();
    }
    ImageU8 ref8(kW, kH, 3);
    cpu::lab_to_srgb8(ref, ref8.view());
    const ByteDiff bd = compare_bytes(ref8.cview(), rgb_out.cview());
    EXPECT_LE(bd.max_abs, kMaxByteDiff) << bd.to_string();
    EXPECT_EQ(compare_planes(dec.D_c, lab.get(3), 0.0).over, 0);
  }
}

}  // namespace
}  // namespace depthcue::cuda::test
