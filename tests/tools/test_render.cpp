// depthcue-render end to end, through the real executable, on the Middlebury
// cones scene of tests/data: outputs, the look (sharp and boosted at the focus,
// blurred and duller away from it), pass-through, exit codes, messages that name
// the bad file or option, and no partial output on failure.
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "../sdk/io/io_test_util.h"
#include "depthcue/backends.h"
#include "depthcue/io/cv/disparity_png.h"
#include "depthcue/io/cv/image_file.h"
#include "depthcue/io/pfm.h"
#include "depthcue/pixel_formulas.h"

namespace depthcue {
namespace {

using test::ScratchDir;

struct RunResult {
  int code = -1;
  std::string output;  // stdout and stderr
};

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

RunResult render(const std::vector<std::string>& args) {
  std::string cmd = quote(DEPTHCUE_RENDER_EXE);
  for (const auto& a : args) cmd += " " + quote(a);
  cmd += " 2>&1";
  RunResult r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string cones(const std::string& f) { return test::test_data_file("middlebury2003/cones/" + f); }

std::vector<std::string> gt_args(const std::string& out) {
  return {"--left", cones("im2.png"), "--disparity", cones("disp2.png"), "--disparity-scale", "4",
          "--backend", "cpu", "--out", out};
}
std::vector<std::string> operator+(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

ImageU8 load_rgb(const std::string& p) {
  ImageU8 img;
  const Status s = io::read_rgb8(p, &img);
  EXPECT_TRUE(s.is_ok()) << s.to_string();
  return img;
}
ImageF load_gt() {
  io::DisparityCoding c;
  c.scale = 4;
  ImageF d;
  EXPECT_TRUE(io::cv_disparity_files().load(cones("disp2.png"), c, &d).is_ok());
  return d;
}

// Detail: mean |Laplacian| of the luma; colourfulness: mean max-min over RGB.
// Both over the pixels where `mask(x, y)` holds (away from the border).
template <typename M>
void measure(const ImageU8& img, M mask, double* detail, double* chroma) {
  auto luma = [&](int x, int y) {
    return 0.299 * img.at(x, y, 0) + 0.587 * img.at(x, y, 1) + 0.114 * img.at(x, y, 2);
  };
  double sd = 0, sc = 0;
  long long n = 0;
  for (int y = 4; y < img.height() - 4; ++y)
    for (int x = 4; x < img.width() - 4; ++x) {
      if (!mask(x, y)) continue;
      sd += std::fabs(4 * luma(x, y) - luma(x - 1, y) - luma(x + 1, y) - luma(x, y - 1) - luma(x, y + 1));
      const int mx = std::max({img.at(x, y, 0), img.at(x, y, 1), img.at(x, y, 2)});
      const int mn = std::min({img.at(x, y, 0), img.at(x, y, 1), img.at(x, y, 2)});
      sc += mx - mn;
      ++n;
    }
  ASSERT_GT(n, 2000) << "region too small to measure";
  *detail = sd / n;
  *chroma = sc / n;
}

// True where every GT pixel within 6 px lies within [lo, hi] (no depth edge near).
auto depth_band(const ImageF& gt, float lo, float hi) {
  return [&gt, lo, hi](int x, int y) {
    for (int dy = -6; dy <= 6; dy += 3)
      for (int dx = -6; dx <= 6; dx += 3) {
        const int xx = std::clamp(x + dx, 0, gt.width() - 1), yy = std::clamp(y + dy, 0, gt.height() - 1);
        const float v = gt.at(xx, yy);
        if (!(v >= lo && v <= hi)) return false;
      }
    return true;
  };
}

bool has_temp_files(const ScratchDir& dir) {
  for (const auto& f : dir.files())
    if (f[0] == '.') return true;
  return false;
}

// --- success -----------------------------------------------------------------

TEST(Render, GroundTruthRenderWritesEveryOutput) {
  ScratchDir dir;
  const RunResult r = render(gt_args(dir.file("out.png")) + std::vector<std::string>{
      "--focus-disparity", "50", "--out-disparity", dir.file("d.pfm"), "--compare", dir.file("c.png")});
  ASSERT_EQ(r.code, 0) << r.output;
  const ImageU8 out = load_rgb(dir.file("out.png"));
  EXPECT_EQ(out.width(), 450);
  EXPECT_EQ(out.height(), 375);
  ImageF d;
  ASSERT_TRUE(io::read_pfm(dir.file("d.pfm"), &d).is_ok());
  ASSERT_EQ(d.width(), 450);
  ASSERT_EQ(d.channels(), 1);
  long long finite = 0;
  for (int y = 0; y < d.height(); ++y)
    for (int x = 0; x < d.width(); ++x) finite += std::isfinite(d.at(x, y));
  EXPECT_EQ(finite, 450 * 375) << "the refined disparity is dense";
  const ImageU8 preview = load_rgb(dir.file("d.preview.png"));
  EXPECT_EQ(preview.width(), 450);
  const ImageU8 cmp = load_rgb(dir.file("c.png"));
  EXPECT_EQ(cmp.width(), 2 * 450 + 6);
  EXPECT_EQ(cmp.height(), 375);
  EXPECT_FALSE(has_temp_files(dir));
  EXPECT_EQ(dir.files().size(), 4u);
  // Each stage's time, load and save included.
  for (const char* s : {"load left", "load disparity", "pipeline total", "encode", "save", " ms"})
    EXPECT_NE(r.output.find(s), std::string::npos) << s << "\n" << r.output;
  EXPECT_NE(r.output.find("default camera pair"), std::string::npos) << r.output;
}

// Focus on the front cones (d ~ 50): they stay sharp and get more local
// contrast; the background (d ~ 20) loses detail and colour. Focus on the
// background: the reverse for detail, and the cones (in front of the focus)
// are blurred but not desaturated.
TEST(Render, SharpAtTheFocusDefocusedAndDullerAwayFromIt) {
  ScratchDir dir;
  const ImageF gt = load_gt();
  const ImageU8 in = load_rgb(cones("im2.png"));
  const auto near = depth_band(gt, 46, 56), far = depth_band(gt, 15, 24);
  double in_near_d, in_near_c, in_far_d, in_far_c;
  measure(in, near, &in_near_d, &in_near_c);
  measure(in, far, &in_far_d, &in_far_c);

  ASSERT_EQ(render(gt_args(dir.file("fg.png")) + std::vector<std::string>{"--focus-disparity", "50",
                                                                          "--aperture-mm", "30"}).code, 0);
  const ImageU8 fg = load_rgb(dir.file("fg.png"));
  double near_d, near_c, far_d, far_c;
  measure(fg, near, &near_d, &near_c);
  measure(fg, far, &far_d, &far_c);
  EXPECT_GT(near_d, 1.05 * in_near_d) << "in focus: sharp, local contrast boosted";
  EXPECT_GT(near_c, 0.95 * in_near_c) << "in focus: colour kept";
  EXPECT_LT(far_d, 0.5 * in_far_d) << "behind the focus: defocused";
  EXPECT_LT(far_c, 0.8 * in_far_c) << "behind the focus: desaturated";

  ASSERT_EQ(render(gt_args(dir.file("bg.png")) + std::vector<std::string>{"--focus-disparity", "20",
                                                                          "--aperture-mm", "30"}).code, 0);
  const ImageU8 bg = load_rgb(dir.file("bg.png"));
  measure(bg, near, &near_d, &near_c);
  measure(bg, far, &far_d, &far_c);
  EXPECT_GT(far_d, 1.05 * in_far_d) << "background in focus";
  EXPECT_LT(near_d, 0.5 * in_near_d) << "foreground defocused";
  EXPECT_GT(near_c, 0.9 * in_near_c) << "in front of the focus: not desaturated";
}

TEST(Render, EffectsNonePassesTheImageThrough) {
  ScratchDir dir;
  const RunResult r = render(gt_args(dir.file("none.png")) + std::vector<std::string>{"--focus-disparity", "30",
                                                                                "--effects", "none"});
  ASSERT_EQ(r.code, 0) << r.output;
  const ImageU8 in = load_rgb(cones("im2.png")), out = load_rgb(dir.file("none.png"));
  ASSERT_EQ(out.width(), in.width());
  long long diff = 0;
  for (int y = 0; y < in.height(); ++y)
    for (int x = 0; x < in.width() * 3; ++x) diff += in.row(y)[x] != out.row(y)[x];
  EXPECT_EQ(diff, 0) << "sRGB -> Lab -> sRGB must round to the same 8-bit values";
}

TEST(Render, EveryDisparityFormatGivesTheSameResult) {
  ScratchDir dir;
  const ImageF gt = load_gt();
  // The same disparities as PFM (inf = missing) and as a KITTI-style 16-bit PNG.
  ASSERT_TRUE(io::cv_disparity_files().save(dir.file("gt.pfm"), gt.cview(), {}).is_ok());
  io::DisparityCoding k;
  k.scale = 256;
  ASSERT_TRUE(io::cv_disparity_files().save(dir.file("gt16.png"), gt.cview(), k).is_ok());
  // Two levels keep the four renders quick; the comparison does not need more.
  const std::vector<std::string> common = {"--left", cones("im2.png"), "--focus-disparity", "40", "--backend", "cpu",
                                           "--levels", "2", "--gamma", "1.5"};
  ASSERT_EQ(render(common + std::vector<std::string>{"--disparity", cones("disp2.png"), "--disparity-scale", "4",
                                                     "--out", dir.file("a.png")}).code, 0);
  ASSERT_EQ(render(common + std::vector<std::string>{"--disparity", dir.file("gt.pfm"), "--out", dir.file("b.png")})
                .code, 0);
  ASSERT_EQ(render(common + std::vector<std::string>{"--disparity", dir.file("gt16.png"), "--disparity-scale",
                                                     "256", "--missing", "0", "--out", dir.file("c.png")}).code, 0);
  const std::string a = test::read_bytes(dir.file("a.png"));
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, test::read_bytes(dir.file("b.png")));
  EXPECT_EQ(a, test::read_bytes(dir.file("c.png")));
  // A wrong scale changes the picture (the option is not ignored).
  ASSERT_EQ(render(common + std::vector<std::string>{"--disparity", cones("disp2.png"), "--disparity-scale", "2",
                                                     "--out", dir.file("d.png")}).code, 0);
  EXPECT_NE(a, test::read_bytes(dir.file("d.png")));
}

TEST(Render, StereoPairModeUsesTheSelectedStereoBackend) {
  ScratchDir dir;
  const RunResult r = render({"--left", cones("im2.png"), "--right", cones("im6.png"), "--focus-disparity", "50",
                        "--backend", "cpu", "--stereo-backend", "opencv", "--out", dir.file("s.png"),
                        "--out-disparity", dir.file("s.pfm")});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("stereo"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("opencv, 64 disparities"), std::string::npos) << r.output;
  ImageF d;
  ASSERT_TRUE(io::read_pfm(dir.file("s.pfm"), &d).is_ok());
  const ImageF gt = load_gt();
  long long n = 0, bad = 0;
  for (int y = 0; y < gt.height(); ++y)
    for (int x = 0; x < gt.width(); ++x) {
      if (gt.at(x, y) < 0) continue;
      ++n;
      bad += !(std::fabs(d.at(x, y) - gt.at(x, y)) <= 3.0f);
    }
  EXPECT_LT(static_cast<double>(bad) / n, 0.15) << "refined SGBM disparity vs ground truth, 3 px";
}

TEST(Render, FocusDistanceWithCalibrationFile) {
  ScratchDir dir;
  // A Middlebury-style calib.txt: f = 1000 px, B = 100 mm, doffs = 10 px:
  // z = 2 m is at d = 1000 * 0.1 / 2 - 10 = 40 px.
  test::write_bytes(dir.file("calib.txt"),
                    "cam0=[1000 0 225; 0 1000 187; 0 0 1]\ncam1=[1000 0 235; 0 1000 187; 0 0 1]\n"
                    "doffs=10\nbaseline=100\nwidth=450\nheight=375\nndisp=64\n");
  // One level: only the focus the tool reports is checked here.
  RunResult r = render(gt_args(dir.file("m.png")) +
                       std::vector<std::string>{"--levels", "1", "--focus-m", "2", "--calib", dir.file("calib.txt")});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("focus at 40.00 px"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("default camera"), std::string::npos) << r.output;
  // --focal-px / --baseline-m: no offset, z = f B / d: 1000 * 0.1 / 2 = 50 px.
  r = render(gt_args(dir.file("n.png")) +
             std::vector<std::string>{"--levels", "1", "--focus-m", "2", "--focal-px", "1000", "--baseline-m", "0.1"});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("focus at 50.00 px"), std::string::npos) << r.output;
}

TEST(Render, FocusDistanceWithoutCalibrationSaysTheDefaultIsUsed) {
  ScratchDir dir;
  const RunResult r = render(gt_args(dir.file("m.png")) + std::vector<std::string>{"--levels", "1", "--focus-m", "2.5"});
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("default camera pair of depthcue/params.h"), std::string::npos) << r.output;
}

TEST(Render, AutoBackendNotesAFallbackOnce) {
  ScratchDir dir;
  std::vector<std::string> a =
      gt_args(dir.file("a.png")) + std::vector<std::string>{"--levels", "1", "--focus-disparity", "30"};
  a[7] = "auto";  // --backend
  const RunResult r = render(a);
  ASSERT_EQ(r.code, 0) << r.output;
  std::size_t count = 0;
  for (std::size_t p = r.output.find("backend auto:"); p != std::string::npos; p = r.output.find("backend auto:", p + 1))
    ++count;
  if (built_with_cuda() && count == 0) GTEST_SKIP() << "CUDA backend in use: no fallback to note";
  EXPECT_EQ(count, 1u) << r.output;
  EXPECT_NE(r.output.find("backend cpu"), std::string::npos) << r.output;
}

TEST(Render, CudaBackendWhereUnavailableIsARuntimeError) {
  ScratchDir dir;
  std::vector<std::string> a = gt_args(dir.file("a.png")) + std::vector<std::string>{"--focus-disparity", "30"};
  a[7] = "cuda";
  const RunResult r = render(a);
  if (r.code == 0) GTEST_SKIP() << "the CUDA backend works on this machine";
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("--backend cuda"), std::string::npos) << r.output;
  EXPECT_TRUE(dir.files().empty());
}

TEST(Render, HelpExitsZero) {
  const RunResult r = render({"--help"});
  EXPECT_EQ(r.code, 0);
  for (const char* o : {"--left", "--right", "--disparity", "--disparity-scale", "--missing", "--focus-m", "--calib",
                        "--focal-px", "--baseline-m", "--focus-disparity", "--effects", "--backend", "--levels",
                        "--sigma-image", "--sigma-disparity", "--epsilon", "--aperture-mm", "--v0-mm",
                        "--scale-px-per-mm", "--gamma", "--rho", "--xi", "--out", "--out-disparity", "--compare"})
    EXPECT_NE(r.output.find(o), std::string::npos) << o;
}

// --- runtime errors: exit 1, the file named, nothing written -----------------

struct BadInput {
  const char* name;
  std::string file_content;  // written to <dir>/<file_name>; "" = do not create
  const char* file_name;
  const char* role;  // "--left" or "--disparity" or "--calib"
  const char* expect;
};

class RenderBadInput : public ::testing::TestWithParam<BadInput> {};

TEST_P(RenderBadInput, FailsWithExitOneNamingTheFileAndWritesNothing) {
  ScratchDir dir;
  const BadInput& b = GetParam();
  const std::string path = dir.file(b.file_name);
  if (!b.file_content.empty()) test::write_bytes(path, b.file_content);
  std::vector<std::string> a = {"--left", cones("im2.png"), "--disparity", cones("disp2.png"), "--disparity-scale",
                                "4", "--focus-m", "2", "--backend", "cpu"};
  const std::string role = b.role;
  if (role == "--left") a[1] = path;
  if (role == "--disparity") {
    a[3] = path;
    a[5] = "1";
  }
  if (role == "--calib") a.insert(a.end(), {"--calib", path});
  ScratchDir out;
  a.insert(a.end(), {"--out", out.file("o.png"), "--out-disparity", out.file("o.pfm"), "--compare", out.file("c.png")});
  const RunResult r = render(a);
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find(path), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(b.expect), std::string::npos) << r.output;
  EXPECT_TRUE(out.files().empty()) << "no output, no temporary file left: " << out.files().size();
}

std::string pfm_header(int w, int h) { return "Pf\n" + std::to_string(w) + " " + std::to_string(h) + "\n-1.0\n"; }

INSTANTIATE_TEST_SUITE_P(
    Cases, RenderBadInput,
    ::testing::Values(
        BadInput{"missing_left", "", "nope.png", "--left", "No such file"},
        BadInput{"left_not_an_image", "hello", "left.png", "--left", "not an image"},
        BadInput{"missing_disparity", "", "nope.pfm", "--disparity", "No such file"},
        BadInput{"truncated_pfm", pfm_header(450, 375) + std::string(1000, '\0'), "t.pfm", "--disparity", "truncated"},
        BadInput{"wrong_magic_pfm", "P5\n450 375\n255\n" + std::string(450 * 375, '\1'), "w.pfm", "--disparity",
                 "not a PFM"},
        BadInput{"absurd_size_pfm", pfm_header(1000000, 1000000), "a.pfm", "--disparity", "out of range"},
        BadInput{"small_pfm", pfm_header(10, 10) + std::string(400, '\0'), "s.pfm", "--disparity", "10x10"},
        BadInput{"colour_png_disparity", test::read_bytes(test::test_data_file("middlebury2003/cones/im2.png")),
                 "rgb.png", "--disparity", "colour"},
        BadInput{"missing_calib", "", "calib.txt", "--calib", "No such file"},
        BadInput{"bad_calib", "cam0=[1 2]\nbaseline=100\n", "calib.txt", "--calib", "cam0"}),
    [](const auto& tp) { return std::string(tp.param.name); });

TEST(Render, OutputFolderMissingWritesNoOutputAtAll) {
  ScratchDir dir;
  const RunResult r = render(gt_args(dir.file("out.png")) + std::vector<std::string>{
      "--focus-disparity", "30", "--compare", dir.file("no/such/dir/c.png")});
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("no/such/dir/c.png"), std::string::npos) << r.output;
  EXPECT_TRUE(dir.files().empty()) << "--out must not be written when another output fails";
}

TEST(Render, ExistingOutputIsKeptOnFailure) {
  ScratchDir dir;
  test::write_bytes(dir.file("out.png"), "previous result");
  std::vector<std::string> a = gt_args(dir.file("out.png")) + std::vector<std::string>{"--focus-disparity", "30"};
  a[3] = dir.file("missing.png");  // --disparity
  EXPECT_EQ(render(a).code, 1);
  EXPECT_EQ(test::read_bytes(dir.file("out.png")), "previous result");
  EXPECT_EQ(dir.files().size(), 1u);
}

// --- usage errors: exit 2, the option named, nothing written -----------------

struct BadOption {
  const char* name;
  std::vector<std::string> args;  // appended to a valid GT command (focus given unless replaced)
  const char* expect;
  bool replace_focus = false;
};

class RenderBadOption : public ::testing::TestWithParam<BadOption> {};

TEST_P(RenderBadOption, FailsWithExitTwoNamingTheOption) {
  ScratchDir dir;
  std::vector<std::string> a = gt_args(dir.file("o.png"));
  if (!GetParam().replace_focus) a.insert(a.end(), {"--focus-disparity", "30"});
  // Each "--option value" replaces that option's value if the command has it.
  const std::vector<std::string>& extra = GetParam().args;
  for (std::size_t i = 0; i < extra.size(); ++i) {
    const bool pair = i + 1 < extra.size() && extra[i + 1].rfind("--", 0) != 0;
    std::string value = pair ? extra[i + 1] : "";
    if (value == "SAME") value = dir.file("o.png");
    std::size_t at = 0;
    while (at < a.size() && a[at] != extra[i]) ++at;
    if (pair && at + 1 < a.size()) {
      a[at + 1] = value;
    } else {
      a.push_back(extra[i]);
      if (pair) a.push_back(value);
    }
    if (pair) ++i;
  }
  const RunResult r = render(a);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(GetParam().expect), std::string::npos) << r.output;
  EXPECT_TRUE(dir.files().empty());
}

INSTANTIATE_TEST_SUITE_P(
    Cases, RenderBadOption,
    ::testing::Values(
        BadOption{"sigma_image", {"--sigma-image", "-1"}, "--sigma-image"},
        BadOption{"sigma_disparity", {"--sigma-disparity", "0"}, "--sigma-disparity"},
        BadOption{"epsilon", {"--epsilon", "2"}, "--epsilon"},
        BadOption{"levels", {"--levels", "0"}, "--levels"},
        BadOption{"levels_high", {"--levels", "9"}, "--levels"},
        BadOption{"aperture", {"--aperture-mm", "-1"}, "--aperture-mm"},
        BadOption{"v0", {"--v0-mm", "0"}, "--v0-mm"},
        BadOption{"scale", {"--scale-px-per-mm", "-3"}, "--scale-px-per-mm"},
        BadOption{"rho", {"--rho", "1000"}, "--rho"},
        BadOption{"xi", {"--xi", "0"}, "--xi"},
        BadOption{"gamma_count", {"--gamma", "1,2"}, "--gamma"},
        BadOption{"gamma_range", {"--gamma", "1,1,1,1,17"}, "--gamma"},
        BadOption{"not_a_number", {"--rho", "lots"}, "--rho"},
        BadOption{"focus_m", {"--focus-m", "-2"}, "--focus-m", true},
        BadOption{"focus_disparity", {"--focus-disparity", "0"}, "--focus-disparity", true},
        BadOption{"no_focus", {}, "--focus-m", true},
        BadOption{"two_focuses", {"--focus-m", "2"}, "--focus-m"},
        BadOption{"focal_without_baseline", {"--focal-px", "1000"}, "--baseline-m"},
        BadOption{"calib_and_focal", {"--calib", "c.txt", "--focal-px", "1", "--baseline-m", "1"}, "--calib"},
        BadOption{"baseline", {"--focal-px", "1000", "--baseline-m", "-1"}, "--baseline-m"},
        BadOption{"effects", {"--effects", "dof,blur"}, "--effects"},
        BadOption{"effects_empty", {"--effects", ""}, "--effects"},
        BadOption{"backend", {"--backend", "gpu"}, "--backend"},
        BadOption{"disparity_scale", {"--disparity-scale", "0"}, "--disparity-scale"},
        BadOption{"missing_value", {"--missing", "abc"}, "--missing"},
        BadOption{"right_and_disparity", {"--right", "r.png"}, "--right"},
        BadOption{"disparity_type", {"--disparity", "d.tiff"}, "--disparity"},
        BadOption{"out_type", {"--out", "o.xyz"}, "--out"},
        BadOption{"out_disparity_type", {"--out-disparity", "d.exr"}, "--out-disparity"},
        BadOption{"same_outputs", {"--compare", "SAME"}, "name the same file"},
        BadOption{"unknown_option", {"--frobnicate", "3"}, "--frobnicate"},
        BadOption{"sgbm_without_right", {"--sgbm-block-size", "5"}, "--sgbm-block-size"}),
    [](const auto& tp) { return std::string(tp.param.name); });

// The scalar reference SGM as the stereo backend (small crop: it is slow), and the
// cuda backend where this machine has no GPU.
TEST(Render, StereoBackendReferenceAndUnavailableCuda) {
  ScratchDir dir;
  ImageU8 l, r;
  ASSERT_TRUE(io::read_rgb8(cones("im2.png"), &l).is_ok());
  ASSERT_TRUE(io::read_rgb8(cones("im6.png"), &r).is_ok());
  auto crop = [](const ImageU8& im) {
    ImageU8 c(160, 96, 3);
    for (int y = 0; y < 96; ++y)
      for (int x = 0; x < 160; ++x)
        for (int ch = 0; ch < 3; ++ch) c.at(x, y, ch) = im.at(x + 200, y + 150, ch);
    return c;
  };
  ASSERT_TRUE(io::write_image(dir.file("l.png"), crop(l).cview()).is_ok());
  ASSERT_TRUE(io::write_image(dir.file("r.png"), crop(r).cview()).is_ok());
  RunResult res = render({"--left", dir.file("l.png"), "--right", dir.file("r.png"), "--focus-disparity", "30",
                          "--backend", "cpu", "--stereo-backend", "reference", "--num-disparities", "64",
                          "--out", dir.file("o.png"), "--out-disparity", dir.file("o.pfm")});
  ASSERT_EQ(res.code, 0) << res.output;
  EXPECT_NE(res.output.find("reference, 64 disparities"), std::string::npos) << res.output;
  ImageF d;
  ASSERT_TRUE(io::read_pfm(dir.file("o.pfm"), &d).is_ok());
  long valid = 0;
  for (int y = 0; y < d.height(); ++y)
    for (int x = 0; x < d.width(); ++x) valid += d.at(x, y) >= 0;
  EXPECT_EQ(valid, 160L * 96) << "the refined map is dense";
  res = render({"--left", dir.file("l.png"), "--right", dir.file("r.png"), "--focus-disparity", "30",
                "--backend", "cpu", "--stereo-backend", "cuda", "--out", dir.file("c.png")});
  if (res.code != 0) {  // no usable GPU here (on a GPU machine cuda simply works)
    EXPECT_EQ(res.code, 1) << res.output;
    EXPECT_NE(res.output.find("--stereo-backend cuda"), std::string::npos) << res.output;
    EXPECT_FALSE(std::filesystem::exists(dir.file("c.png")));
  }
}

TEST(Render, StereoOptionErrorsNameTheOption) {
  ScratchDir dir;
  const std::vector<std::string> base = {"--left", cones("im2.png"), "--right", cones("im6.png"),
                                         "--focus-disparity", "3", "--out", dir.file("o.png")};
  for (const auto& [opt, value] : std::vector<std::pair<std::string, std::string>>{
           {"--stereo-backend", "gpu"}, {"--num-disparities", "8"}, {"--num-disparities", "600"},
           {"--stereo-paths", "6"}, {"--min-disparity", "-5000"}}) {
    std::vector<std::string> a = base;
    a.push_back(opt);
    a.push_back(value);
    const RunResult r = render(a);
    EXPECT_EQ(r.code, 2) << opt << " " << value << ": " << r.output;
    EXPECT_NE(r.output.find(opt), std::string::npos) << r.output;
  }
  EXPECT_TRUE(dir.files().empty());
}

TEST(Render, UsageErrorsForMissingRequiredOptions) {
  ScratchDir dir;
  RunResult r = render({"--left", cones("im2.png"), "--focus-disparity", "3", "--out", dir.file("o.png")});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--right"), std::string::npos) << r.output;
  r = render({"--left", cones("im2.png"), "--disparity", cones("disp2.png"), "--focus-disparity", "3"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--out"), std::string::npos) << r.output;
  r = render({"--left", cones("im2.png"), "--right", cones("im6.png"), "--focus-disparity", "3",
              "--sgbm-block-size", "4", "--out", dir.file("o.png")});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--sgbm-block-size"), std::string::npos) << r.output;
  EXPECT_TRUE(dir.files().empty());
}

}  // namespace
}  // namespace depthcue
