// depthcue-eval: runs stereo backends and the disparity refinement over a folder of
// stereo datasets and measures the maps against the ground truth (docs/STEREO.md).
//
//   depthcue-eval --data DIR [--scenes a,b] --backend LIST [--json] [--refine MODES]
//                 [--render-fidelity] [--dump DIR] [--all-passes N] [--min-confidence C]
//                 [--sgm key=value,...]
//
// For every scene and backend: raw (the backend's output; a missing pixel counts
// as an error), filled (the raw map, holes filled by the background fill of
// KITTI's devkit) and one refined map per refinement mode (by default the
// library's default mode, RefineParams{}.mode; map "refined" for one mode,
// "refined_<mode>" for several). Per map: bad-1.0 and bad-2.0 on the
// non-occluded and all-pixel masks, D1-all (KITTI), edge_bad2 (bad-2.0 over the
// band of +-3 px around the GT's depth discontinuities, stereo::depth_edge_band
// with its defaults), border_bad2 (bad-2.0 over the left border's band: the
// all-pixel mask's pixels left of column ceil(max GT disparity), where some true
// matches lie outside the right image),
// density and the time of the stage that made it; with --render-fidelity also
// how far the CPU pipeline's picture rendered from the map is from the one
// rendered from the GT (render_fidelity.h: PSNR, mean dE, share of dE > 10).
// With --dump, every map is also written to DIR as PFM (px, inf = missing), with the
// backend's confidence, the GT and the left image, for analysis outside this tool.
// A Markdown table (percentages) on stdout, or with --json a list of records
// (fractions, except the fields named _percent and _db). A progress line on stderr.
//
// Exit codes: 0 success, 1 a scene or backend failed (the others still run),
// 2 a usage error.
//
// Built without OpenCV or CLI11 (it must build on the GPU machine): the few
// options are parsed here, and the JSON is written here.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bench_stats.h"
#include "dataset.h"
#include "render_fidelity.h"
#include "sgm_overrides.h"
#include "depthcue/stereo/refine.h"
#include "depthcue/stereo/stereo_matcher.h"
#include "depthcue/io/pfm.h"
#include "depthcue/io/pnm.h"
#include "depthcue/stereo/metrics.h"
#include "depthcue/version.h"

namespace depthcue::eval {
namespace {

using stereo::bad_rate;
using stereo::d1_rate;
using stereo::density;

// The edge band of edge_bad2, the library's defaults: jumps of more than 2 px
// (along rows across up to 8 unknown GT pixels), +-3 px around their near side.
const stereo::DepthEdgeBandParams kEdgeBand{};

constexpr int kExitOk = 0, kExitRuntime = 1, kExitUsage = 2;

const char* kUsage =
    "usage: depthcue-eval --data DIR [--scenes a,b] --backend LIST [--json] [--refine MODES]\n"
    "                     [--render-fidelity] [--dump DIR] [--all-passes N] [--min-confidence C]\n"
    "                     [--sgm key=value,...]\n"
    "  --data DIR      a folder laid out like shared/data/stereo (docs/STEREO.md)\n"
    "  --scenes a,b    scenes by name (middlebury2003/cones), last component (cones)\n"
    "                  or dataset (kitti2015); default: all\n"
    "  --backend LIST  comma-separated stereo backends, e.g. cuda,reference,opencv\n"
    "  --json          print JSON records instead of the Markdown table\n"
    "  --refine MODES  comma-separated refinements of the raw map: fill_median, paper,\n"
    "                  background, fill_wm, fill_median_all (default: the library's,\n"
    "                  RefineParams{}.mode);\n"
    "                  one mode: map `refined`, several: `refined_<mode>`\n"
    "  --render-fidelity  also render the left image with the CPU pipeline from each map\n"
    "                  and from the GT and compare the pictures (PSNR, CIE76 dE)\n"
    "  --dump DIR      also write every map, the raw map's confidence, the GT (PFM, px,\n"
    "                  inf = missing) and the left image (PPM) to the existing folder DIR\n"
    "                  as <scene>_<backend>_<map>.pfm (scene's '/' as '_')\n"
    "  --all-passes N  fill_median_all: passes over every pixel (RefineParams::all_passes)\n"
    "  --min-confidence C  fill_median_all: raw pixels of lower matcher confidence are\n"
    "                  holes (RefineParams::min_confidence; the backend's confidence map)\n"
    "  --sgm LIST      our SGM's parameters changed from SgmParams{} for every scene, e.g.\n"
    "                  p2=200,adaptive_p2_scale=8 (keys: the SgmParams fields p1 p2 adaptive_p2\n"
    "                  adaptive_p2_scale uniqueness_ratio|u lr_check lr_max_diff speckle_window\n"
    "                  speckle_range median subpixel paths census); the opencv backend ignores it\n"
    "  --version       print the version and exit\n";

struct Options {
  std::string data, scenes, dump, refine = stereo::to_string(stereo::RefineParams{}.mode);
  std::vector<std::string> backends;
  bool json = false, render_fidelity = false, version = false;
  int all_passes = stereo::RefineParams{}.all_passes;
  float min_confidence = stereo::RefineParams{}.min_confidence;
  std::string sgm;            ///< --sgm as given ("" = none)
  stereo::SgmParams sgm_params;  ///< SgmParams{} with --sgm applied; num_disparities per scene
};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> v;
  std::stringstream ss(s);
  for (std::string t; std::getline(ss, t, ',');)
    if (!t.empty()) v.push_back(t);
  return v;
}

// Returns "" or a usage error.
std::string parse(int argc, char** argv, Options* o, bool* help) {
  *help = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string* out) -> std::string {
      if (i + 1 >= argc) return a + " needs a value";
      *out = argv[++i];
      return "";
    };
    std::string err, v;
    if (a == "--help" || a == "-h") {
      *help = true;
      return "";
    } else if (a == "--version") {
      o->version = true;
      return "";
    } else if (a == "--data") {
      err = value(&o->data);
    } else if (a == "--scenes") {
      err = value(&o->scenes);
    } else if (a == "--backend") {
      err = value(&v);
      o->backends = split(v);
      if (err.empty() && o->backends.empty()) err = "--backend needs at least one name";
    } else if (a == "--json") {
      o->json = true;
    } else if (a == "--refine") {
      err = value(&o->refine);
      if (err.empty() && split(o->refine).empty()) err = "--refine needs at least one mode";
    } else if (a == "--render-fidelity") {
      o->render_fidelity = true;
    } else if (a == "--dump") {
      err = value(&o->dump);
    } else if (a == "--sgm") {
      err = value(&o->sgm);
      if (err.empty()) {
        o->sgm_params = stereo::SgmParams{};
        if (std::string e = apply_sgm_overrides(o->sgm, &o->sgm_params); !e.empty()) err = "--sgm: " + e;
      }
    } else if (a == "--all-passes" || a == "--min-confidence") {
      err = value(&v);
      char* end = nullptr;
      const double x = err.empty() ? std::strtod(v.c_str(), &end) : 0;
      if (err.empty() && (end == v.c_str() || *end != '\0')) err = a + " needs a number, not \"" + v + "\"";
      if (err.empty() && a == "--all-passes") {
        if (!(x == std::floor(x) && x >= 1 && x <= 8))
          err = "--all-passes " + v + " is not an integer in [1, 8]";
        else
          o->all_passes = static_cast<int>(x);
      } else if (err.empty()) {
        o->min_confidence = static_cast<float>(x);
      }
    } else {
      err = "unknown option " + a;
    }
    if (!err.empty()) return err;
  }
  if (o->data.empty()) return "--data is required";
  if (o->backends.empty()) return "--backend is required";
  return "";
}

struct Record {
  std::string scene, backend, map;
  double bad1_nonocc = -1, bad2_nonocc = -1, bad1_all = -1, bad2_all = -1, d1_all = -1, edge_bad2 = -1, border_bad2 = -1;
  double density = 0, ms = 0;
  bool has_render = false;  ///< the render_* fields are set (--render-fidelity)
  RenderComparison render;
};

std::string num(double v, int digits) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

std::string json_string(const std::string& s) { return "\"" + bench::json_escape(s) + "\""; }

void print_json(const std::vector<Record>& rs) {
  std::printf("[\n");
  for (std::size_t i = 0; i < rs.size(); ++i) {
    const Record& r = rs[i];
    std::string s = "  {\"scene\": " + json_string(r.scene) + ", \"backend\": " + json_string(r.backend) +
                    ", \"map\": " + json_string(r.map);
    auto field = [&](const char* k, double v) {
      if (v >= 0) s += std::string(", \"") + k + "\": " + num(v, 6);
    };
    field("bad1_nonocc", r.bad1_nonocc);
    field("bad2_nonocc", r.bad2_nonocc);
    field("bad1_all", r.bad1_all);
    field("bad2_all", r.bad2_all);
    field("d1_all", r.d1_all);
    field("edge_bad2", r.edge_bad2);
    field("border_bad2", r.border_bad2);
    s += ", \"density\": " + num(r.density, 6) + ", \"ms\": " + num(r.ms, 3);
    if (r.has_render) {
      // JSON has no infinity: identical renders write null (as JSON.stringify does).
      s += ", \"render_psnr_db\": " + (std::isfinite(r.render.psnr_db) ? num(r.render.psnr_db, 4) : "null");
      s += ", \"render_de_mean\": " + num(r.render.de_mean, 5) +
           ", \"render_de_over10_percent\": " + num(r.render.de_over10_percent, 4);
    }
    s += "}";
    std::printf("%s%s\n", s.c_str(), i + 1 < rs.size() ? "," : "");
  }
  std::printf("]\n");
}

void print_markdown(const std::vector<Record>& rs, const std::string& refine, const std::string& sgm, bool render) {
  const std::string sgm_note = sgm.empty() ? "" : "; our SGM: SgmParams{} with " + sgm;
  std::printf("Errors in %% (a missing pixel counts as an error); refine mode(s) %s%s; edge bad-2 = bad-2.0 "
              "within 3 px of a GT depth jump > 2 px; border bad-2 = bad-2.0 left of column max GT disparity; ms = wall time of the stage.%s\n\n",
              refine.c_str(), sgm_note.c_str(),
              render ? " Render: the CPU pipeline's picture from the map against the one from the GT "
                       "(PSNR dB, mean CIE76 dE, % of pixels with dE > 10)."
                     : "");
  std::printf("| scene | backend | map | bad-1 nonocc | bad-2 nonocc | bad-1 all | bad-2 all | D1 all | edge bad-2 "
              "| border bad-2 | density | ms |%s\n",
              render ? " PSNR dB | mean dE | dE > 10 % |" : "");
  std::printf("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|%s\n", render ? "---:|---:|---:|" : "");
  auto pct = [](double v) { return v < 0 ? std::string("-") : num(100.0 * v, 2); };
  for (const Record& r : rs) {
    std::string extra;
    if (render)
      extra = !r.has_render ? " - | - | - |"
                            : " " + (std::isfinite(r.render.psnr_db) ? num(r.render.psnr_db, 2) : "inf") + " | " +
                                  num(r.render.de_mean, 2) + " | " + num(r.render.de_over10_percent, 2) + " |";
    std::printf("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |%s\n", r.scene.c_str(),
                r.backend.c_str(), r.map.c_str(), pct(r.bad1_nonocc).c_str(), pct(r.bad2_nonocc).c_str(),
                pct(r.bad1_all).c_str(), pct(r.bad2_all).c_str(), pct(r.d1_all).c_str(), pct(r.edge_bad2).c_str(),
                pct(r.border_bad2).c_str(),
                num(100.0 * r.density, 1).c_str(), num(r.ms, 1).c_str(), extra.c_str());
  }
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// One scene's per-map measures that depend only on the GT: the edge band and, with
// --render-fidelity, the GT's render.
struct SceneReference {
  Image<std::uint8_t> edge_band;
  Image<std::uint8_t> border_band;  ///< the all mask left of column ceil(max GT disparity)
  FidelityRenderer* renderer = nullptr;  ///< null: no render fidelity for this scene
  double render_ms = 0;                  ///< wall time spent rendering and comparing
};

// The left border's band: the pixels of the all-pixel mask (every GT pixel where the
// scene has no mask) left of column ceil(max GT disparity).
void border_band(const Scene& s, Image<std::uint8_t>* band) {
  const int w = s.gt.width(), h = s.gt.height();
  float dmax = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) dmax = std::max(dmax, s.gt.at(x, y));
  const int xb = std::min(w, static_cast<int>(std::ceil(dmax)));
  band->resize(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const bool in_mask = s.all.empty() ? s.gt.at(x, y) >= 0 : s.all.at(x, y) != 0;
      band->at(x, y) = x < xb && in_mask && s.gt.at(x, y) >= 0 ? 1 : 0;
    }
}

// --dump: `d` as PFM (missing -> inf, the Middlebury convention) at DIR/<stem>.pfm.
bool dump_map(const std::string& dir, const std::string& stem, const ImageF& d) {
  if (dir.empty()) return true;
  ImageF out = ImageF::copy_of(d.cview());
  for (int y = 0; y < out.height(); ++y)
    for (int x = 0; x < out.width(); ++x)
      if (!(out.at(x, y) >= 0) || !std::isfinite(out.at(x, y))) out.at(x, y) = INFINITY;
  if (Status s = io::write_pfm(dir + "/" + stem + ".pfm", out.cview()); !s) {
    std::fprintf(stderr, "\ndepthcue-eval: --dump: %s\n", s.to_string().c_str());
    return false;
  }
  return true;
}

std::string scene_tag(const std::string& name) {
  std::string t = name;
  std::replace(t.begin(), t.end(), '/', '_');
  return t;
}

Record measure(const Scene& s, SceneReference& ref, const std::string& backend, const std::string& map,
               const ImageF& d, double ms) {
  Record r;
  r.scene = s.info.name;
  r.backend = backend;
  r.map = map;
  const bool kitti = s.info.dataset.rfind("kitti", 0) == 0;
  r.bad1_nonocc = bad_rate(d, s.gt, s.nonocc, 1.0f);
  r.bad2_nonocc = bad_rate(d, s.gt, s.nonocc, 2.0f);
  r.bad1_all = bad_rate(d, s.gt, s.all, 1.0f);
  r.bad2_all = bad_rate(d, s.gt, s.all, 2.0f);
  r.d1_all = kitti ? d1_rate(d, s.gt, s.all) : -1;
  r.edge_bad2 = bad_rate(d, s.gt, ref.edge_band, 2.0f);
  r.border_bad2 = bad_rate(d, s.gt, ref.border_band, 2.0f);
  r.density = density(d);
  r.ms = ms;
  if (ref.renderer) {
    const auto t0 = std::chrono::steady_clock::now();
    if (Status st = ref.renderer->measure(d.cview(), &r.render); st)
      r.has_render = true;
    else
      std::fprintf(stderr, "\ndepthcue-eval: %s %s %s: render fidelity: %s\n", s.info.name.c_str(), backend.c_str(),
                   map.c_str(), st.to_string().c_str());
    ref.render_ms += ms_since(t0);
  }
  return r;
}

int run(int argc, char** argv) {
  Options o;
  bool help = false;
  if (const std::string e = parse(argc, argv, &o, &help); !e.empty()) {
    std::fprintf(stderr, "depthcue-eval: %s\n%s", e.c_str(), kUsage);
    return kExitUsage;
  }
  if (help) {
    std::printf("%s", kUsage);
    return kExitOk;
  }
  if (o.version) {
    std::printf("depthcue-eval %s\n", DEPTHCUE_VERSION_STRING);
    return kExitOk;
  }
  std::vector<stereo::RefineParams> refines;
  for (const std::string& m : split(o.refine)) {
    stereo::RefineParams r;
    r.all_passes = o.all_passes;
    r.min_confidence = o.min_confidence;
    if (Status s = stereo::validate(r); !s) {
      std::fprintf(stderr, "depthcue-eval: %s\n%s", s.message().c_str(), kUsage);
      return kExitUsage;
    }
    if (Status s = stereo::parse_refine_mode(m, &r.mode); !s) {
      std::fprintf(stderr, "depthcue-eval: --refine: %s\n%s", s.message().c_str(), kUsage);
      return kExitUsage;
    }
    refines.push_back(r);
  }
  std::vector<SceneInfo> scenes;
  if (Status s = find_scenes(o.data, &scenes); !s) {
    std::fprintf(stderr, "depthcue-eval: --data: %s\n", s.message().c_str());
    return kExitUsage;
  }
  if (Status s = select_scenes(o.scenes, &scenes); !s) {
    std::fprintf(stderr, "depthcue-eval: %s\n", s.message().c_str());
    return kExitUsage;
  }
  // Every backend must exist before any work starts.
  for (const std::string& b : o.backends) {
    Status s;
    if (!stereo::make_stereo_matcher(b, stereo::SgmParams{}, &s)) {
      std::fprintf(stderr, "depthcue-eval: --backend %s: %s\n", b.c_str(), s.to_string().c_str());
      return s.code() == StatusCode::kInvalidArgument ? kExitUsage : kExitRuntime;
    }
  }
  const bool tty = ::isatty(2);
  int failures = 0;
  std::vector<Record> records;
  const std::size_t steps = scenes.size() * o.backends.size();
  std::size_t step = 0;
  FidelityRenderer renderer;
  double render_ms = 0;
  for (const SceneInfo& info : scenes) {
    Scene scene;
    if (Status s = load_scene(info, &scene); !s) {
      std::fprintf(stderr, "%sdepthcue-eval: %s: %s\n", tty ? "\n" : "", info.name.c_str(), s.to_string().c_str());
      ++failures;
      step += o.backends.size();
      continue;
    }
    SceneReference ref;
    if (Status s = stereo::depth_edge_band(scene.gt, kEdgeBand, &ref.edge_band); !s) {
      std::fprintf(stderr, "%sdepthcue-eval: %s: edge band: %s\n", tty ? "\n" : "", info.name.c_str(),
                   s.to_string().c_str());
      ++failures;
    }
    border_band(scene, &ref.border_band);
    if (!o.dump.empty()) {
      bool ok = dump_map(o.dump, scene_tag(info.name) + "_gt", scene.gt);
      if (Status s = io::write_pnm(o.dump + "/" + scene_tag(info.name) + "_left.ppm", scene.left.cview()); !s) {
        std::fprintf(stderr, "%sdepthcue-eval: --dump: %s\n", tty ? "\n" : "", s.to_string().c_str());
        ok = false;
      }
      if (!ok) ++failures;
    }
    if (o.render_fidelity) {
      const auto t0 = std::chrono::steady_clock::now();
      if (Status s = renderer.set_scene(scene.left.cview(), scene.gt.cview()); s) {
        ref.renderer = &renderer;
      } else {
        std::fprintf(stderr, "%sdepthcue-eval: %s: render fidelity: %s\n", tty ? "\n" : "", info.name.c_str(),
                     s.to_string().c_str());
        ++failures;
      }
      ref.render_ms += ms_since(t0);
    }
    for (const std::string& b : o.backends) {
      ++step;
      std::fprintf(stderr, "%s[%zu/%zu] %s %s (%dx%d, %d disparities)%s", tty ? "\r\033[K" : "", step, steps,
                   info.name.c_str(), b.c_str(), scene.left.width(), scene.left.height(), info.num_disparities,
                   tty ? "" : "\n");
      std::fflush(stderr);
      // --sgm is our SGM's: StereoSGBM keeps its baseline settings (it reads paths and
      // the LR check's fields of SgmParams too).
      stereo::SgmParams p = b == "opencv" ? stereo::SgmParams{} : o.sgm_params;
      p.num_disparities = info.num_disparities;
      Status s;
      auto m = stereo::make_stereo_matcher(b, p, &s);
      const stereo::StereoImage L = stereo::StereoImage::from(scene.left.cview());
      const stereo::StereoImage R = stereo::StereoImage::from(scene.right.cview());
      ImageF raw, confidence;
      stereo::MatchTimings t;
      const bool want_confidence = !o.dump.empty() || o.min_confidence > 0;
      if (m) s = m->prepare(scene.left.width(), scene.left.height());
      // cuda: one untimed frame first (module loading, first-touch of the workspace).
      if (m && s.is_ok() && b == "cuda") s = m->compute(L, R, &raw);
      if (m && s.is_ok()) s = m->compute(L, R, &raw, want_confidence ? &confidence : nullptr, &t);
      if (!m || !s.is_ok()) {
        std::fprintf(stderr, "%sdepthcue-eval: %s %s: %s\n", tty ? "\n" : "", info.name.c_str(), b.c_str(),
                     s.to_string().c_str());
        ++failures;
        continue;
      }
      const std::string stem = scene_tag(info.name) + "_" + b + "_";
      if (!dump_map(o.dump, stem + "raw", raw) || !dump_map(o.dump, stem + "confidence", confidence)) ++failures;
      records.push_back(measure(scene, ref, b, "raw", raw, t.total_ms));
      auto t0 = std::chrono::steady_clock::now();
      ImageF filled;
      stereo::background_fill(raw.cview(), &filled);
      records.push_back(measure(scene, ref, b, "filled", filled, ms_since(t0)));
      if (!dump_map(o.dump, stem + "filled", filled)) ++failures;
      for (const stereo::RefineParams& refine : refines) {
        const std::string map =
            refines.size() == 1 ? std::string("refined") : std::string("refined_") + stereo::to_string(refine.mode);
        t0 = std::chrono::steady_clock::now();
        ImageF refined;
        s = stereo::refine_disparity(scene.left.cview(), raw.cview(), confidence.cview(), refine, &refined);
        if (!s.is_ok()) {
          std::fprintf(stderr, "%sdepthcue-eval: %s %s %s: %s\n", tty ? "\n" : "", info.name.c_str(), b.c_str(),
                       map.c_str(), s.to_string().c_str());
          ++failures;
          continue;
        }
        records.push_back(measure(scene, ref, b, map, refined, ms_since(t0)));
        if (!dump_map(o.dump, stem + map, refined)) ++failures;
      }
    }
    render_ms += ref.render_ms;
  }
  if (tty) std::fprintf(stderr, "\r\033[K");
  std::fprintf(stderr, "depthcue-eval: %zu scene(s), %zu backend(s), %d failure(s)\n", scenes.size(),
               o.backends.size(), failures);
  if (o.render_fidelity) std::fprintf(stderr, "depthcue-eval: render fidelity took %.1f s\n", render_ms / 1000.0);
  if (o.json)
    print_json(records);
  else
    print_markdown(records, o.refine, o.sgm, o.render_fidelity);
  return failures ? kExitRuntime : kExitOk;
}

}  // namespace
}  // namespace depthcue::eval

int main(int argc, char** argv) { return depthcue::eval::run(argc, argv); }
