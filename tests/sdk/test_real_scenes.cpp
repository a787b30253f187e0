// The CPU reference on real Middlebury scenes (tests/data): the rendering does
// what the paper says where the ground truth tells the depth, and the gap
// filling fills real stereo shadows with background.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <cstdio>
#include <string>

#include "depthcue/cpu_reference.h"
#include "depthcue/pipeline.h"
#include "depthcue/pixel_formulas.h"

namespace depthcue {
namespace {

struct Scene {
  cv::Mat rgb;      // 8-bit RGB
  ImageF gt;        // px, -1 = unknown
};

Scene load(const std::string& name) {
  const std::string dir = std::string(DEPTHCUE_TEST_DATA_DIR) + "/middlebury2003/" + name + "/";
  Scene s;
  cv::Mat bgr = cv::imread(dir + "im2.png", cv::IMREAD_COLOR);
  EXPECT_FALSE(bgr.empty()) << dir;
  cv::cvtColor(bgr, s.rgb, cv::COLOR_BGR2RGB);
  cv::Mat g = cv::imread(dir + "disp2.png", cv::IMREAD_GRAYSCALE);
  s.gt.resize(g.cols, g.rows);
  for (int y = 0; y < g.rows; ++y)
    for (int x = 0; x < g.cols; ++x) {
      const int v = g.at<std::uint8_t>(y, x);
      s.gt.at(x, y) = v == 0 ? -1.0f : v / 4.0f;
    }
  return s;
}

ImageView<const std::uint8_t> view(const cv::Mat& m) {
  return {m.data, m.cols, m.rows, m.channels(), static_cast<std::ptrdiff_t>(m.step)};
}

// Mean gradient magnitude of L over the pixels whose GT lies in [d0, d1].
double detail(const cpu::LabPlanes& lab, const ImageF& gt, float d0, float d1) {
  double s = 0;
  long n = 0;
  for (int y = 1; y < lab.height() - 1; ++y)
    for (int x = 1; x < lab.width() - 1; ++x) {
      const float d = gt.at(x, y);
      if (d < d0 || d > d1) continue;
      s += std::hypot(lab.L.at(x + 1, y) - lab.L.at(x - 1, y), lab.L.at(x, y + 1) - lab.L.at(x, y - 1));
      ++n;
    }
  EXPECT_GT(n, 2000) << "region [" << d0 << ", " << d1 << "] too small";
  return s / n;
}

class RealScene : public ::testing::TestWithParam<const char*> {};

TEST_P(RealScene, SharpAndBoostedAtTheFocusDefocusedAway) {
  const Scene s = load(GetParam());
  Params p;
  p.focus_mode = FocusMode::kDisparity;
  p.focus_disparity_px = 45.0f;  // the near objects (cones: the mask; teddy: the bear's front)
  p.aperture_mm = 40.0f;
  const int w = s.rgb.cols, h = s.rgb.rows;
  ImageU8 out(w, h, 3);
  auto pipe = make_cpu_pipeline();
  ASSERT_TRUE(pipe->process({view(s.rgb), s.gt.cview()}, p, {out.view(), {}}, nullptr).is_ok());
  cpu::LabPlanes in_lab, out_lab;
  cpu::srgb8_to_lab(view(s.rgb), in_lab);
  cpu::srgb8_to_lab(out.cview(), out_lab);
  const double near_in = detail(in_lab, s.gt, 42.0f, 48.0f), near_out = detail(out_lab, s.gt, 42.0f, 48.0f);
  const double far_in = detail(in_lab, s.gt, 0.0f, 20.0f), far_out = detail(out_lab, s.gt, 0.0f, 20.0f);
  EXPECT_GT(near_out, 1.1 * near_in) << "in focus: local contrast boosted";
  EXPECT_LT(far_out, 0.6 * far_in) << "far: defocused and dull";
}

TEST_P(RealScene, StereoShadowsFillWithBackground) {
  // Punch the real occlusions out of the GT (left pixels whose match in the right
  // view is hidden by a nearer pixel), as an SGM with an LR check does, refine,
  // and compare the fill with a fill that has no background preference (the mean
  // of the nearest valid pixels left and right in the row). The paper's rule
  // (eq. 12-13) must put background, not foreground, into more of the shadows.
  const Scene s = load(GetParam());
  const int w = s.gt.width(), h = s.gt.height();
  ImageF holes = ImageF::copy_of(s.gt.cview());
  std::vector<std::pair<int, int>> occluded;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float d = s.gt.at(x, y);
      if (d < 0) continue;
      for (int x2 = x + 1; x2 < std::min(w, x + 64); ++x2) {
        const float d2 = s.gt.at(x2, y);
        if (d2 >= 0 && d2 - d > (x2 - x) + 0.5f) {  // x2 lands left of x's match: x is hidden
          holes.at(x, y) = -1.0f;
          occluded.emplace_back(x, y);
          break;
        }
      }
    }
  ASSERT_GT(occluded.size(), 500u);
  cpu::LabPlanes lab;
  cpu::srgb8_to_lab(view(s.rgb), lab);
  ImageF d;
  cpu::sanitize_disparity(holes.cview(), d);
  cpu::Decomposition dec;
  cpu::decompose(lab, d, Params{}, dec);
  auto mean_fill = [&](int x, int y) {
    int l = x, r = x;
    while (l >= 0 && holes.at(l, y) < 0) --l;
    while (r < w && holes.at(r, y) < 0) ++r;
    if (l < 0) return holes.at(r, y);
    if (r >= w) return holes.at(l, y);
    return 0.5f * (holes.at(l, y) + holes.at(r, y));
  };
  long bad = 0, fg = 0, bad_mean = 0, fg_mean = 0;
  for (auto [x, y] : occluded) {
    const float err = dec.D_c.at(x, y) - s.gt.at(x, y);
    const float err_mean = mean_fill(x, y) - s.gt.at(x, y);
    bad += std::fabs(err) > 2.0f;
    fg += err > 4.0f;  // filled with something nearer than the truth
    bad_mean += std::fabs(err_mean) > 2.0f;
    fg_mean += err_mean > 4.0f;
  }
  const double n = static_cast<double>(occluded.size());
  std::printf("%s: %zu occluded px; bad-2.0 refined %.3f, mean fill %.3f; foreground-filled refined %.3f, mean fill %.3f\n",
              GetParam(), occluded.size(), bad / n, bad_mean / n, fg / n, fg_mean / n);
  EXPECT_LT(fg, fg_mean) << "the paper's fill must prefer the background";
  EXPECT_LT(bad, bad_mean);
}

INSTANTIATE_TEST_SUITE_P(Middlebury2003, RealScene, ::testing::Values("cones", "teddy"));

}  // namespace
}  // namespace depthcue
