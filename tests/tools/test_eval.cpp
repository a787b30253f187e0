// depthcue-eval: the render-fidelity measures (render_fidelity.h) on hand-made
// images and a small synthetic scene, and the executable end to end on a tiny
// synthetic dataset in the Middlebury 2001 layout (PPM/PGM, so no OpenCV is
// needed): the edge_bad2 and render_* fields, the refine-mode list, usage errors.
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "depthcue/io/pnm.h"
#include "depthcue/pixel_formulas.h"
#include "render_fidelity.h"
#include "sgm_overrides.h"

#if defined(DEPTHCUE_EVAL_TESTS_JSON)
#include <nlohmann/json.hpp>
#endif

namespace depthcue::eval {
namespace {

namespace fs = std::filesystem;

// --- compare_renders on hand-made images ----------------------------------

ImageU8 solid(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  ImageU8 im(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      im.at(x, y, 0) = r;
      im.at(x, y, 1) = g;
      im.at(x, y, 2) = b;
    }
  return im;
}

TEST(CompareRenders, IdenticalImagesGiveInfinitePsnrAndZeroDeltaE) {
  const ImageU8 a = solid(5, 3, 200, 30, 90);
  RenderComparison c;
  ASSERT_TRUE(compare_renders(a.cview(), a.cview(), &c).is_ok());
  EXPECT_TRUE(std::isinf(c.psnr_db) && c.psnr_db > 0) << c.psnr_db;
  EXPECT_EQ(c.de_mean, 0.0);
  EXPECT_EQ(c.de_over10_percent, 0.0);
}

TEST(CompareRenders, OneBlackPixelAgainstWhite) {
  // 2x2 white against the same with one black pixel: MSE = 255^2 * 3 / 12, so
  // PSNR = 10 log10(4); dE(black, white) = 100 (L 0 against 100), mean 25, 25 % > 10.
  const ImageU8 a = solid(2, 2, 255, 255, 255);
  ImageU8 b = solid(2, 2, 255, 255, 255);
  for (int k = 0; k < 3; ++k) b.at(1, 0, k) = 0;
  RenderComparison c;
  ASSERT_TRUE(compare_renders(a.cview(), b.cview(), &c).is_ok());
  EXPECT_NEAR(c.psnr_db, 10.0 * std::log10(4.0), 1e-9);
  EXPECT_NEAR(c.de_mean, 25.0, 0.05);
  EXPECT_DOUBLE_EQ(c.de_over10_percent, 25.0);
  // A grey step of 1 (dE well below 10) counts in the PSNR but not in the share.
  ImageU8 d = solid(2, 2, 255, 255, 255);
  d.at(0, 1, 1) = 254;
  ASSERT_TRUE(compare_renders(a.cview(), d.cview(), &c).is_ok());
  EXPECT_NEAR(c.psnr_db, 10.0 * std::log10(255.0 * 255.0 * 12.0), 1e-9);
  EXPECT_GT(c.de_mean, 0.0);
  EXPECT_EQ(c.de_over10_percent, 0.0);
}

TEST(CompareRenders, RejectsDifferentSizesNamingTheImage) {
  const ImageU8 a = solid(4, 4, 0, 0, 0), b = solid(4, 3, 0, 0, 0);
  RenderComparison c;
  const Status s = compare_renders(a.cview(), b.cview(), &c);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("second render"), std::string::npos) << s.message();
}

TEST(MedianValidDisparity, LowerMedianOfTheValidValues) {
  ImageF d(6, 1);
  const float v[6] = {9, px::kMissing, 3, NAN, 5, 7};  // valid: 3 5 7 9
  for (int x = 0; x < 6; ++x) d.at(x, 0) = v[x];
  float m = 0;
  ASSERT_TRUE(median_valid_disparity(d.cview(), &m).is_ok());
  EXPECT_EQ(m, 5.0f);
  d.fill(px::kMissing);
  EXPECT_EQ(median_valid_disparity(d.cview(), &m).code(), StatusCode::kInvalidArgument);
}

// --- a small synthetic scene ----------------------------------------------

// Deterministic texture (an LCG), so the SGM has something to match.
struct Lcg {
  std::uint32_t s;
  std::uint8_t next() {
    s = s * 1664525u + 1013904223u;
    return static_cast<std::uint8_t>(s >> 24);
  }
};

// A textured background at d = bg and a square of another colour at d = fg.
struct SynthScene {
  ImageU8 left, right;
  ImageF gt;
};

SynthScene make_scene(int w, int h, int bg, int fg) {
  SynthScene s;
  // The texture lives in "world" columns; a view pixel (x, y) at disparity d sees
  // world column x (left) or x + d (right).
  const int ww = w + 32;
  ImageU8 back(ww, h, 3), front(ww, h, 3);
  Lcg g{12345u};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < ww; ++x) {
      const std::uint8_t t = g.next();
      back.at(x, y, 0) = static_cast<std::uint8_t>(60 + t / 2);
      back.at(x, y, 1) = static_cast<std::uint8_t>(90 + t / 3);
      back.at(x, y, 2) = static_cast<std::uint8_t>(40 + t / 4);
      front.at(x, y, 0) = static_cast<std::uint8_t>(150 + t / 3);
      front.at(x, y, 1) = static_cast<std::uint8_t>(40 + t / 4);
      front.at(x, y, 2) = static_cast<std::uint8_t>(110 + t / 2);
    }
  const int x0 = w / 3, x1 = 2 * w / 3, y0 = h / 4, y1 = 3 * h / 4;
  auto in_square = [&](int x, int y) { return x >= x0 && x < x1 && y >= y0 && y < y1; };
  s.left.resize(w, h, 3);
  s.right.resize(w, h, 3);
  s.gt.resize(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const bool f = in_square(x, y);
      s.gt.at(x, y) = static_cast<float>(f ? fg : bg);
      for (int k = 0; k < 3; ++k) s.left.at(x, y, k) = f ? front.at(x + 16, y, k) : back.at(x + 16, y, k);
      // Right pixel xr sees the square where xr + fg lies in it (in left coordinates).
      const bool fr = in_square(x + fg, y);
      for (int k = 0; k < 3; ++k)
        s.right.at(x, y, k) = fr ? front.at(x + fg + 16, y, k) : back.at(std::min(x + bg + 16, ww - 1), y, k);
    }
  return s;
}

TEST(FidelityRenderer, GroundTruthAgainstItselfIsExactAndErrorsLowerThePsnr) {
  SynthScene s = make_scene(80, 60, 4, 14);
  // Some unknown GT pixels: the pipeline fills them, in both renders alike.
  for (int y = 20; y < 24; ++y)
    for (int x = 5; x < 12; ++x) s.gt.at(x, y) = px::kMissing;
  FidelityRenderer r;
  ASSERT_TRUE(r.set_scene(s.left.cview(), s.gt.cview()).is_ok());
  EXPECT_EQ(r.params().focus_mode, FocusMode::kDisparity);
  EXPECT_EQ(r.params().focus_disparity_px, 4.0f) << "the median of the GT (most pixels are background)";

  RenderComparison self;
  ASSERT_TRUE(r.measure(s.gt.cview(), &self).is_ok());
  EXPECT_TRUE(std::isinf(self.psnr_db)) << self.psnr_db;
  EXPECT_EQ(self.de_mean, 0.0);
  EXPECT_EQ(self.de_over10_percent, 0.0);

  // Guard: the render is not the input picture (the effects are on).
  RenderComparison vs_input;
  ASSERT_TRUE(compare_renders(r.gt_render().cview(), s.left.cview(), &vs_input).is_ok());
  EXPECT_GT(vs_input.de_mean, 0.5);

  // A small error (the square 1 px nearer) and a large one (the square pushed
  // to the background, so nothing of it is in focus or out of focus as it should).
  ImageF small = ImageF::copy_of(s.gt.cview()), large = ImageF::copy_of(s.gt.cview());
  for (int y = 0; y < s.gt.height(); ++y)
    for (int x = 0; x < s.gt.width(); ++x)
      if (s.gt.at(x, y) == 14.0f) {
        small.at(x, y) = 15.0f;
        large.at(x, y) = 4.0f;
      }
  RenderComparison cs, cl;
  ASSERT_TRUE(r.measure(small.cview(), &cs).is_ok());
  ASSERT_TRUE(r.measure(large.cview(), &cl).is_ok());
  EXPECT_TRUE(std::isfinite(cs.psnr_db));
  EXPECT_GT(cs.de_mean, 0.0);
  EXPECT_LT(cl.psnr_db, cs.psnr_db);
  EXPECT_GT(cl.de_mean, cs.de_mean);
  EXPECT_GE(cl.de_over10_percent, cs.de_over10_percent);

  // A map with every pixel missing still renders (the pipeline treats it as in focus).
  ImageF none(s.gt.width(), s.gt.height());
  none.fill(px::kMissing);
  RenderComparison cn;
  ASSERT_TRUE(r.measure(none.cview(), &cn).is_ok());
  EXPECT_TRUE(std::isfinite(cn.psnr_db));
}

TEST(FidelityRenderer, RejectsAGroundTruthOfAnotherSizeOrWithoutValues) {
  const SynthScene s = make_scene(40, 30, 4, 10);
  FidelityRenderer r;
  ImageF small(20, 30);
  small.fill(5);
  Status st = r.set_scene(s.left.cview(), small.cview());
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("ground truth"), std::string::npos) << st.message();
  ImageF none(40, 30);
  none.fill(px::kMissing);
  st = r.set_scene(s.left.cview(), none.cview());
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  RenderComparison c;
  EXPECT_EQ(r.measure(s.gt.cview(), &c).code(), StatusCode::kFailedPrecondition);
}

// --- --sgm: our SGM's parameters from the command line ----------------------

TEST(SgmOverrides, SetsEveryKeyInOrder) {
  stereo::SgmParams p;
  ASSERT_EQ(apply_sgm_overrides("p1=10,p2=300,adaptive_p2=0,adaptive_p2_scale=8,u=7,lr_check=0,lr_max_diff=3,"
                                "speckle_window=50,speckle_range=2,median=off,subpixel=false,paths=4,census=cs9x7",
                                &p),
            "");
  EXPECT_EQ(p.p1, 10);
  EXPECT_EQ(p.p2, 300);
  EXPECT_FALSE(p.adaptive_p2);
  EXPECT_EQ(p.adaptive_p2_scale, 8);
  EXPECT_EQ(p.uniqueness_ratio, 7);
  EXPECT_FALSE(p.lr_check);
  EXPECT_EQ(p.lr_max_diff, 3);
  EXPECT_EQ(p.speckle_window, 50);
  EXPECT_EQ(p.speckle_range, 2);
  EXPECT_FALSE(p.median);
  EXPECT_FALSE(p.subpixel);
  EXPECT_EQ(p.paths, 4);
  EXPECT_EQ(p.census, stereo::CensusType::kCenterSymmetric9x7);
  // The later pair wins; the long name of `u` is the same field; empty items are skipped.
  ASSERT_EQ(apply_sgm_overrides("p2=200,,p2=250,uniqueness_ratio=9,", &p), "");
  EXPECT_EQ(p.p2, 250);
  EXPECT_EQ(p.uniqueness_ratio, 9);
  // Every key the header lists is taken.
  for (const std::string& k : sgm_field_keys()) {
    stereo::SgmParams q;
    const std::string v = k == "census" ? "9x7" : k == "paths" ? "8" : k == "p2" ? "120" : "1";
    EXPECT_EQ(set_sgm_field(&q, k, v), "") << k;
  }
}

TEST(SgmOverrides, DecimalIntegersOnly) {
  int v = 7;
  EXPECT_TRUE(parse_decimal_int("-12", &v));
  EXPECT_EQ(v, -12);
  EXPECT_TRUE(parse_decimal_int("2147483647", &v));
  EXPECT_EQ(v, 2147483647);
  for (const char* bad : {"", " 5", "+5", "5 ", "0x10", "1e3", "2147483648", "-2147483649", "99999999999999999999",
                          "\xff"}) {
    v = 7;
    EXPECT_FALSE(parse_decimal_int(bad, &v)) << bad;
    EXPECT_EQ(v, 7) << bad;  // untouched
  }
}

TEST(SgmOverrides, FlagsTurnOnAsWellAsOff) {
  for (const char* on : {"1", "true", "on"}) {
    stereo::SgmParams p;
    p.adaptive_p2 = p.lr_check = p.median = p.subpixel = false;
    const std::string v(on);
    ASSERT_EQ(apply_sgm_overrides("adaptive_p2=" + v + ",lr_check=" + v + ",median=" + v + ",subpixel=" + v, &p), "")
        << on;
    EXPECT_TRUE(p.adaptive_p2) << on;
    EXPECT_TRUE(p.lr_check) << on;
    EXPECT_TRUE(p.median) << on;
    EXPECT_TRUE(p.subpixel) << on;
  }
}

TEST(SgmOverrides, EmptyListLeavesTheDefaults) {
  stereo::SgmParams p;
  ASSERT_EQ(apply_sgm_overrides("", &p), "");
  EXPECT_EQ(stereo::describe(p), stereo::describe(stereo::SgmParams{}));
}

TEST(SgmOverrides, AnErrorNamesTheKeyOrTheField) {
  struct Case {
    const char* list;
    const char* names;  // a piece the message must contain
  };
  for (const Case& c : {Case{"q2=1", "unknown key q2"}, Case{"p2", "expected key=value"},
                        Case{"=5", "expected key=value"}, Case{"p2=x", "p2: not an integer"},
                        Case{"p2=12abc", "p2: not an integer"}, Case{"p2= 5", "p2: not an integer"},
                        Case{"p1=99999999999", "p1: not an integer"}, Case{"census=5x5", "census: must be"},
                        Case{"median=2", "median: must be"}, Case{"num_disparities=64", "unknown key num_disparities"},
                        // Range checks are stereo::validate's, which names the field.
                        Case{"p2=5000", "p2 = 5000 is out of range"}, Case{"paths=5", "paths = 5"},
                        Case{"p1=200,p2=100", "p2 = 100 is out of range"},
                        Case{"u=100", "uniqueness_ratio = 100"}}) {
    stereo::SgmParams p;
    const std::string e = apply_sgm_overrides(c.list, &p);
    EXPECT_NE(e.find(c.names), std::string::npos) << c.list << " -> \"" << e << "\"";
  }
}

// --- the executable end to end ---------------------------------------------

struct RunResult {
  int code = -1;
  std::string out;  // stdout only
};

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// stdout, or stdout and stderr together with `with_stderr`.
RunResult eval(const std::vector<std::string>& args, bool with_stderr = false) {
  std::string cmd = quote(DEPTHCUE_EVAL_EXE);
  for (const auto& a : args) cmd += " " + quote(a);
  cmd += with_stderr ? " 2>&1" : " 2>/dev/null";
  RunResult r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// A data folder with one Middlebury-2001-style scene (16 disparities), removed at the end.
class EvalData : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* t = std::getenv("TMPDIR");
    std::string tmpl = std::string(t && *t ? t : "/tmp") + "/depthcue-eval-test-XXXXXX";
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    ASSERT_NE(::mkdtemp(buf.data()), nullptr);
    root_ = buf.data();
    const fs::path dir = fs::path(root_) / "middlebury2001" / "synth";
    fs::create_directories(dir);
    const SynthScene s = make_scene(96, 64, 3, 11);
    ASSERT_TRUE(io::write_pnm((dir / "imL.ppm").string(), s.left.cview()).is_ok());
    ASSERT_TRUE(io::write_pnm((dir / "imR.ppm").string(), s.right.cview()).is_ok());
    ImageU8 gt(96, 64, 1);
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 96; ++x) gt.at(x, y) = static_cast<std::uint8_t>(8 * s.gt.at(x, y));
    ASSERT_TRUE(io::write_pnm((dir / "groundtruth.pgm").string(), gt.cview()).is_ok());
    std::ofstream((dir / "info.txt").string()) << "8\n15\n";
  }
  void TearDown() override {
    std::error_code ec;
    if (!root_.empty()) fs::remove_all(root_, ec);
  }
  std::string root_;
};

TEST_F(EvalData, MarkdownTableHasTheEdgeColumnAndTheRenderColumnsOnRequest) {
  RunResult r = eval({"--data", root_, "--backend", "reference"});
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("| edge bad-2 |"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("PSNR"), std::string::npos) << r.out;
  r = eval({"--data", root_, "--backend", "reference", "--render-fidelity"});
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("| PSNR dB | mean dE | dE > 10 % |"), std::string::npos) << r.out;
}

TEST_F(EvalData, UsageErrors) {
  EXPECT_EQ(eval({"--data", root_, "--backend", "reference", "--refine", "sharpen"}).code, 2);
  EXPECT_EQ(eval({"--data", root_, "--backend", "reference", "--refine", ","}).code, 2);
  RunResult r = eval({"--data", root_, "--backend", "reference", "--sgm", "p2=5000"}, true);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--sgm: p2"), std::string::npos) << r.out;
  r = eval({"--data", root_, "--backend", "reference", "--sgm", "p3=1"}, true);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("--sgm: unknown key p3"), std::string::npos) << r.out;
  EXPECT_EQ(eval({"--data", root_, "--backend", "reference", "--sgm"}).code, 2);
}

TEST_F(EvalData, SgmOverridesReachTheMatcherAndTheTableSaysSo) {
  RunResult base = eval({"--data", root_, "--backend", "reference"});
  ASSERT_EQ(base.code, 0) << base.out;
  EXPECT_EQ(base.out.find("our SGM:"), std::string::npos) << base.out;
  // Without the left-right check and the speckle filter the raw map keeps pixels that
  // the defaults reject (the square's occluded outline), so its row differs.
  RunResult r = eval({"--data", root_, "--backend", "reference", "--sgm", "lr_check=0,speckle_window=0"});
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("our SGM: SgmParams{} with lr_check=0,speckle_window=0"), std::string::npos) << r.out;
  auto raw_row = [](const std::string& out) {
    const std::size_t hit = out.find("| reference | raw |");
    if (hit == std::string::npos) return std::string();
    const std::size_t a = out.rfind('\n', hit) + 1;  // the whole line, from its scene cell
    return out.substr(a, out.find('\n', hit) - a);
  };
  ASSERT_FALSE(raw_row(base.out).empty()) << base.out;
  ASSERT_FALSE(raw_row(r.out).empty()) << r.out;
  // The density column (cells: scene, backend, map, 7 errors, density) differs.
  auto density = [](const std::string& row) {
    std::vector<std::string> cells;
    std::size_t a = 0;
    while ((a = row.find('|', a)) != std::string::npos) {
      const std::size_t b = row.find('|', a + 1);
      if (b == std::string::npos) break;
      cells.push_back(row.substr(a + 1, b - a - 1));
      a = b;
    }
    return cells.size() > 10 ? std::stod(cells[10]) : -1.0;
  };
  const double d0 = density(raw_row(base.out)), d1 = density(raw_row(r.out));
  ASSERT_GT(d0, 0) << raw_row(base.out);
  EXPECT_GT(d1, d0) << raw_row(base.out) << "\n" << raw_row(r.out);
}

#if defined(DEPTHCUE_EVAL_TESTS_OPENCV)
// StereoSGBM is the baseline: --sgm must not reach it (it reads SgmParams' paths and
// LR-check fields too).
TEST_F(EvalData, SgmOverridesLeaveTheOpencvBaselineAlone) {
  auto rows = [](const std::string& out) {
    // Every opencv row without its last cell (ms, a wall time).
    std::string kept;
    for (std::size_t a = out.find("| opencv |"); a != std::string::npos; a = out.find("| opencv |", a + 1)) {
      const std::size_t start = out.rfind('\n', a) + 1, end = out.find('\n', a);
      const std::string line = out.substr(start, end - start);
      kept += line.substr(0, line.rfind('|', line.size() - 2)) + "\n";
    }
    return kept;
  };
  RunResult base = eval({"--data", root_, "--backend", "opencv"});
  ASSERT_EQ(base.code, 0) << base.out;
  RunResult r = eval({"--data", root_, "--backend", "opencv", "--sgm", "paths=4,lr_check=0,lr_max_diff=0"});
  ASSERT_EQ(r.code, 0) << r.out;
  ASSERT_FALSE(rows(base.out).empty()) << base.out;
  EXPECT_EQ(rows(base.out), rows(r.out));
}
#endif

#if defined(DEPTHCUE_EVAL_TESTS_JSON)
TEST_F(EvalData, JsonRecordsCarryEdgeBad2AlwaysAndRenderFieldsWithTheOption) {
  RunResult r = eval({"--data", root_, "--backend", "reference", "--json"});
  ASSERT_EQ(r.code, 0) << r.out;
  nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), 3u) << r.out;  // raw, filled, refined
  for (const auto& rec : j) {
    ASSERT_TRUE(rec.contains("edge_bad2")) << rec.dump();
    const double e = rec["edge_bad2"];
    EXPECT_GE(e, 0.0);
    EXPECT_LE(e, 1.0);
    EXPECT_FALSE(rec.contains("render_psnr_db")) << rec.dump();
  }
  // The raw map misses pixels by the square's outline (occlusion, LR check), so
  // its error in the band is above its all-pixel error.
  EXPECT_EQ(j[0]["map"], "raw");
  EXPECT_GT(j[0]["edge_bad2"].get<double>(), j[0]["bad2_all"].get<double>()) << j[0].dump();

  r = eval({"--data", root_, "--backend", "reference", "--json", "--render-fidelity", "--refine", "paper,fill_wm"});
  ASSERT_EQ(r.code, 0) << r.out;
  j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), 4u) << r.out;
  EXPECT_EQ(j[2]["map"], "refined_paper");
  EXPECT_EQ(j[3]["map"], "refined_fill_wm");
  for (const auto& rec : j) {
    ASSERT_TRUE(rec.contains("render_psnr_db") && rec.contains("render_de_mean") &&
                rec.contains("render_de_over10_percent"))
        << rec.dump();
    // No estimate here equals the GT exactly (sub-pixel values, outline errors).
    ASSERT_TRUE(rec["render_psnr_db"].is_number()) << rec.dump();
    EXPECT_GT(rec["render_psnr_db"].get<double>(), 10.0) << rec.dump();
    EXPECT_GT(rec["render_de_mean"].get<double>(), 0.0) << rec.dump();
    const double over = rec["render_de_over10_percent"];
    EXPECT_GE(over, 0.0);
    EXPECT_LE(over, 100.0);
  }
}
#endif

}  // namespace
}  // namespace depthcue::eval
