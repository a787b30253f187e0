// depthcue-sgm-rejections: why our reference SGM leaves pixels out, measured.
//
//   depthcue-sgm-rejections --data DIR [--scenes a,b] [--variant NAME[:key=value,...]]...
//                           [--breakdown] [--no-opencv] [--tsv FILE]
//
// Every scene is loaded by depthcue-eval's loader (tools/eval/dataset.h) and matched
// with the eval's settings: SgmParams{} with the dataset's num_disparities, and
// `opencv` (StereoSGBM, its documented settings) as the baseline. Each variant
// changes fields of those defaults:
//   p1, p2, adaptive_p2 (0/1), adaptive_p2_scale, uniqueness_ratio (or u), lr_check
//   (0/1), lr_max_diff, speckle_window, speckle_range, median (0/1), subpixel (0/1),
//   census (9x7 / cs9x7), paths (4/8), ndisp_add (added to the dataset's range),
// and two harness-only experiments that are not parameters of our SGM:
//   uniq_exclude=N  the uniqueness test's s2 over |k - k*| > N (the specification: 1)
//   lr_mode=winner  StereoSGBM's left-right check instead of the specification's:
//                   the right view's disparity of pixel xr is that of the left pixel
//                   with the smallest S(k*) among the accepted ones whose winner
//                   maps to xr (larger x first on ties, as OpenCV scans); a right
//                   pixel no left winner maps to rejects nothing. lr_max_diff and
//                   the out-of-image rejection stay.
// The chain is the reference's own functions (census, cost_volume, aggregate,
// winner_takes_all, remove_speckles); the stages after the winner-takes-all are
// re-run here to record which rule rejected each pixel, and for the specification's
// LR check the final map is checked against ref::finish() bit for bit (a mismatch
// is an error, exit 1). Variants that share the cost volume and the aggregation
// (census, paths, P1, P2, adaptive P2, range) share one aggregation.
//
// Output (Markdown, percentages): with --breakdown, for each scene and variant the
// share of the `all` mask's pixels that each rule rejects (uniqueness, LR check
// with the match outside the right image, LR check disagreeing, speckle filter),
// how many of those had a value within 2 px of the GT before the rule removed them,
// and the same split by region (below), with StereoSGBM's missing and wrong pixels
// per region, the census cost at the GT disparity against the best one more than
// 1 px from it, and the aggregated margin (s2 - S(k*)) / s2 that the uniqueness
// test reads (variants that share an aggregation are printed together). Always: bad-2.0 over the `all` mask (a missing pixel is an error) of
// the raw map and the background-filled map, and the density, scene x variant,
// and per variant the mean and the comparison with the first variant (the rule of
// docs/STEREO_EVAL.md's Tsukuba analysis: Tsukuba raw no worse than SGBM's, no other scene worse by more than 0.1 %
// raw or filled, better on average). --tsv writes every number, one line each.
//
// Regions of the `all` mask's pixels, the first that applies:
//   border       x < the scene's largest GT disparity (the left band whose true
//                match may lie outside the right image)
//   occluded     in `all` but not in `nonocc` (where the dataset has `nonocc`)
//   edge         the depth-edge band of the GT (stereo::depth_edge_band, defaults)
//   textureless  the squared horizontal grey gradient (I(x+1) - I(x))^2, averaged
//                over 3x3, below 4 (Middlebury 2001's definition), grey = the
//                reference's own grey image (8-bit input)
//   textured     the rest
//
// Exit 0, 1 (a scene failed or a self-check mismatched), 2 (usage).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "dataset.h"
#include "sgm_overrides.h"
#include "depthcue/stereo/metrics.h"
#include "depthcue/stereo/refine.h"
#include "depthcue/stereo/sgm_formulas.h"
#include "depthcue/stereo/sgm_reference.h"
#include "depthcue/stereo/stereo_matcher.h"

namespace depthcue::eval {
namespace {

namespace ref = stereo::ref;
namespace sgm = stereo::sgm;

constexpr int kExitOk = 0, kExitRuntime = 1, kExitUsage = 2;

const char* kUsage =
    "usage: depthcue-sgm-rejections --data DIR [--scenes a,b] [--variant NAME[:key=value,...]]...\n"
    "                               [--breakdown] [--no-opencv] [--tsv FILE]\n"
    "  keys: p1 p2 adaptive_p2 adaptive_p2_scale uniqueness_ratio|u lr_check lr_max_diff\n"
    "        speckle_window speckle_range median subpixel census(9x7|cs9x7) paths ndisp_add\n"
    "        harness-only: lr_mode(spec|winner) uniq_exclude(N)\n"
    "  the first variant is the baseline of the comparison (default: `default`, no change)\n";

enum class LrMode { kSpec, kWinner };

struct Variant {
  std::string name;
  stereo::SgmParams p;
  int ndisp_add = 0;
  LrMode lr = LrMode::kSpec;
  int uniq_exclude = 1;  ///< the uniqueness test's s2 is over |k - k*| > this (the specification: 1)
};

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::size_t a = 0;
  while (a <= s.size()) {
    const std::size_t b = s.find(sep, a);
    const std::string t = s.substr(a, b == std::string::npos ? std::string::npos : b - a);
    if (!t.empty()) out.push_back(t);
    if (b == std::string::npos) break;
    a = b + 1;
  }
  return out;
}

// The harness-only keys here; every SgmParams key through the shared parser
// (tools/eval/sgm_overrides.h), which depthcue-eval's --sgm uses too.
std::string set_field(Variant* v, const std::string& key, const std::string& val) {
  if (key == "lr_mode") {
    if (val == "spec") v->lr = LrMode::kSpec;
    else if (val == "winner") v->lr = LrMode::kWinner;
    else return "lr_mode must be spec or winner";
    return "";
  }
  if (key == "ndisp_add" || key == "uniq_exclude") {
    int x = 0;
    if (!parse_decimal_int(val, &x)) return key + ": not an integer: " + val;
    (key == "ndisp_add" ? v->ndisp_add : v->uniq_exclude) = x;
    return "";
  }
  return eval::set_sgm_field(&v->p, key, val);
}

std::string parse_variant(const std::string& arg, Variant* v) {
  const std::size_t colon = arg.find(':');
  v->name = arg.substr(0, colon);
  if (v->name.empty()) return "--variant: empty name";
  if (colon == std::string::npos) return "";
  for (const std::string& kv : split(arg.substr(colon + 1), ',')) {
    const std::size_t eq = kv.find('=');
    if (eq == std::string::npos) return "--variant " + v->name + ": expected key=value, got " + kv;
    if (std::string e = set_field(v, kv.substr(0, eq), kv.substr(eq + 1)); !e.empty())
      return "--variant " + v->name + ": " + e;
  }
  return "";
}

// Variants with the same key share the cost volume and the aggregated sums.
std::string aggregation_key(const Variant& v) {
  const stereo::SgmParams& p = v.p;
  return std::to_string(static_cast<int>(p.census)) + "/" + std::to_string(p.paths) + "/" + std::to_string(p.p1) +
         "/" + std::to_string(p.p2) + "/" + std::to_string(p.adaptive_p2) + "/" +
         std::to_string(p.adaptive_p2_scale) + "/" + std::to_string(v.ndisp_add);
}

// Why a pixel is missing from the final map (or that it is not).
enum Stage : std::uint8_t { kAccepted = 0, kUniqueness, kLrOutside, kLrDisagree, kSpeckle, kStages };
const char* const kStageNames[kStages] = {"accepted", "uniqueness", "LR outside", "LR disagree", "speckle"};

enum Region : std::uint8_t { kBorder = 0, kOccluded, kEdge, kTextureless, kTextured, kRegions, kNotEvaluated = 255 };
const char* const kRegionNames[kRegions] = {"border", "occluded", "edge", "textureless", "textured"};

struct Chain {
  ImageF final_map;             // px, -1 = rejected
  Image<std::uint8_t> stage;    // Stage of every pixel
  ImageF before;                // the value the rejecting rule removed (accepted: the final value)
  Image<std::int16_t> runner_up;  // uniqueness rejects: |k2 - k*| of the disparity that failed the test
  ImageF confidence;              // (s2 - S(k*)) / s2 of every pixel: the uniqueness test rejects below u / 100
};

// The stages after aggregation: winner-takes-all, the LR check (the specification's
// or StereoSGBM's), the 3x3 median and the speckle filter, recording which rule
// rejected each pixel. Returns false when the specification's chain differs from
// ref::finish() (a self-check of this re-implementation).
bool run_chain(const ref::Volume<std::uint16_t>& sum, const stereo::SgmParams& p, LrMode lr, int uniq_exclude,
               bool want_before, Chain* out) {
  const int w = sum.width, h = sum.height, n = sum.n;
  ref::WtaResult wta;
  if (uniq_exclude == 1 || p.uniqueness_ratio == 0) {
    ref::winner_takes_all(sum, p, &wta);
  } else {
    // Harness-only: the uniqueness test with s2 over |k - k*| > uniq_exclude.
    stereo::SgmParams q = p;
    q.uniqueness_ratio = 0;
    ref::winner_takes_all(sum, q, &wta);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const std::uint16_t* sv = sum.at(x, y);
        const int kb = wta.best.at(x, y);
        std::uint32_t s2 = 0xFFFFFFFFu;
        for (int k = 0; k < n; ++k)
          if (std::abs(k - kb) > uniq_exclude) s2 = std::min<std::uint32_t>(s2, sv[k]);
        if (!sgm::is_unique(sv[kb], s2, p.uniqueness_ratio)) {
          wta.best.at(x, y) = -1;
          wta.disparity.at(x, y) = px::kMissing;
        }
      }
  }
  ref::WtaResult wta_all;  // the winner without the uniqueness test (the values it removes)
  if (want_before && p.uniqueness_ratio > 0) {
    stereo::SgmParams q = p;
    q.uniqueness_ratio = 0;
    ref::winner_takes_all(sum, q, &wta_all);
  }
  const ImageF& unfiltered = (want_before && p.uniqueness_ratio > 0) ? wta_all.disparity : wta.disparity;
  out->confidence = ImageF::copy_of(wta.confidence.cview());
  out->stage.resize(w, h, 1);
  out->before.resize(w, h, 1);
  out->runner_up.resize(w, h, 1);
  out->runner_up.fill(0);
  Image<std::uint8_t> ok(w, h);
  std::vector<int> d2(static_cast<std::size_t>(w));
  std::vector<std::uint32_t> c2(static_cast<std::size_t>(w));
  for (int y = 0; y < h; ++y) {
    if (lr == LrMode::kWinner) {
      std::fill(d2.begin(), d2.end(), -1);
      std::fill(c2.begin(), c2.end(), 0xFFFFFFFFu);
      for (int x = w - 1; x >= 0; --x) {
        const int k = wta.best.at(x, y);
        if (k < 0) continue;
        const int xr = x - (p.min_disparity + k);
        if (xr < 0 || xr >= w) continue;
        const std::uint32_t s = sum.at(x, y)[k];
        if (c2[static_cast<std::size_t>(xr)] > s) {
          c2[static_cast<std::size_t>(xr)] = s;
          d2[static_cast<std::size_t>(xr)] = k;
        }
      }
    }
    for (int x = 0; x < w; ++x) {
      const int k = wta.best.at(x, y);
      Stage st = kAccepted;
      if (k < 0) {
        st = kUniqueness;
        // The runner-up: the smallest S more than 1 from the winner (the test's s2).
        const std::uint16_t* sv = sum.at(x, y);
        int kb = 0;
        for (int j = 1; j < n; ++j)
          if (sv[j] < sv[kb]) kb = j;
        int k2 = -1;
        for (int j = 0; j < n; ++j)
          if (std::abs(j - kb) > uniq_exclude && (k2 < 0 || sv[j] < sv[k2])) k2 = j;
        out->runner_up.at(x, y) = static_cast<std::int16_t>(k2 < 0 ? 0 : std::abs(k2 - kb));
      } else if (p.lr_check) {
        const int xr = x - (p.min_disparity + k);
        if (xr < 0 || xr >= w) {
          st = kLrOutside;
        } else if (lr == LrMode::kSpec) {
          if (!sgm::lr_consistent(k, wta.right_best.at(xr, y), p.lr_max_diff)) st = kLrDisagree;
        } else {
          const int kr = d2[static_cast<std::size_t>(xr)];
          if (kr >= 0 && std::abs(kr - k) > p.lr_max_diff) st = kLrDisagree;
        }
      }
      out->stage.at(x, y) = st;
      out->before.at(x, y) = unfiltered.at(x, y);
      ok.at(x, y) = st == kAccepted ? 1 : 0;
    }
  }
  // 3x3 median of the accepted values (ref::finish's loop).
  ImageF med(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const bool a = ok.at(x, y) != 0;
      float v = a ? wta.disparity.at(x, y) : px::kMissing;
      if (a && p.median) {
        float buf[9];
        int m = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = x + dx, yy = y + dy;
            if (xx < 0 || yy < 0 || xx >= w || yy >= h || !ok.at(xx, yy)) continue;
            buf[m++] = wta.disparity.at(xx, yy);
          }
        v = sgm::median_of(buf, m);
      }
      med.at(x, y) = v;
    }
  Image<std::uint8_t> kept = Image<std::uint8_t>::copy_of(ok.cview());
  if (p.speckle_window > 0) ref::remove_speckles(med, p.speckle_window, p.speckle_range, &kept);
  out->final_map.resize(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (ok.at(x, y) && !kept.at(x, y)) out->stage.at(x, y) = kSpeckle;
      if (ok.at(x, y)) out->before.at(x, y) = med.at(x, y);
      out->final_map.at(x, y) = kept.at(x, y) ? med.at(x, y) : px::kMissing;
    }
  if (lr != LrMode::kSpec) return true;
  ImageF check;
  ref::finish(wta, p, &check, nullptr);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float a = check.at(x, y), b = out->final_map.at(x, y);
      if (!(a == b || (std::isnan(a) && std::isnan(b)))) return false;
    }
  return true;
}

// Regions of the `all` mask's pixels (see the header).
Image<std::uint8_t> regions(const Scene& s, const Image<std::uint16_t>& grey) {
  const int w = s.gt.width(), h = s.gt.height();
  Image<std::uint8_t> band;
  if (!stereo::depth_edge_band(s.gt, stereo::DepthEdgeBandParams{}, &band)) {
    band.resize(w, h, 1);
    band.fill(0);
  }
  float dmax = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (s.all.at(x, y)) dmax = std::max(dmax, s.gt.at(x, y));
  const int border = static_cast<int>(std::ceil(dmax));
  Image<float> g2(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int xn = std::min(x + 1, w - 1);
      const float d = static_cast<float>(grey.at(xn, y)) - static_cast<float>(grey.at(x, y));
      g2.at(x, y) = d * d;
    }
  Image<std::uint8_t> r(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      std::uint8_t c = kNotEvaluated;
      if (s.all.at(x, y)) {
        if (x < border) {
          c = kBorder;
        } else if (!s.nonocc.empty() && !s.nonocc.at(x, y)) {
          c = kOccluded;
        } else if (band.at(x, y)) {
          c = kEdge;
        } else {
          float a = 0;
          int m = 0;
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const int xx = std::clamp(x + dx, 0, w - 1), yy = std::clamp(y + dy, 0, h - 1);
              a += g2.at(xx, yy);
              ++m;
            }
          c = a / static_cast<float>(m) < 4.0f ? kTextureless : kTextured;
        }
      }
      r.at(x, y) = c;
    }
  return r;
}

bool good(float est, float gt) { return est >= 0 && std::isfinite(est) && std::fabs(est - gt) <= 2.0f; }

std::string pct(double v, int digits = 2) {
  if (v < 0) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", digits, 100.0 * v);
  return b;
}

struct Result {
  double raw = -1, filled = -1, density = -1, raw_nonocc = -1;
};

Result score(const Scene& s, const ImageF& raw) {
  Result r;
  ImageF filled;
  stereo::background_fill(raw.cview(), &filled);
  r.raw = stereo::bad_rate(raw, s.gt, s.all, 2.0f);
  r.filled = stereo::bad_rate(filled, s.gt, s.all, 2.0f);
  r.density = stereo::density(raw);
  r.raw_nonocc = s.nonocc.empty() ? -1 : stereo::bad_rate(raw, s.gt, s.nonocc, 2.0f);
  return r;
}

// The breakdown tables of one scene and variant.
void print_breakdown(const Scene& s, const Image<std::uint8_t>& reg, const std::string& vname, const Chain& c,
                     const ref::Volume<std::uint8_t>& cost, int min_disparity, const ImageF* sgbm, std::FILE* tsv) {
  const int w = s.gt.width(), h = s.gt.height();
  double total = 0;
  double region_n[kRegions] = {};
  double st_n[kRegions][kStages] = {}, st_good[kRegions][kStages] = {};
  double cv_missing[kRegions] = {}, cv_bad[kRegions] = {};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int r = reg.at(x, y);
      if (r == kNotEvaluated) continue;
      total += 1;
      region_n[r] += 1;
      const int st = c.stage.at(x, y);
      st_n[r][st] += 1;
      if (good(c.before.at(x, y), s.gt.at(x, y))) st_good[r][st] += 1;
      if (sgbm) {
        const float d = sgbm->at(x, y);
        if (!(d >= 0 && std::isfinite(d))) cv_missing[r] += 1;
        else if (!good(d, s.gt.at(x, y))) cv_bad[r] += 1;
      }
    }
  std::printf("\n#### %s, %s: the `all` mask's %.0f pixels\n\n", s.info.name.c_str(), vname.c_str(), total);
  std::printf("| rule | rejected %% of all | of them right before (within 2 px) %% | cost to raw bad-2 %% |\n");
  std::printf("|---|---:|---:|---:|\n");
  for (int st = 1; st < kStages; ++st) {
    double nn = 0, gg = 0;
    for (int r = 0; r < kRegions; ++r) {
      nn += st_n[r][st];
      gg += st_good[r][st];
    }
    std::printf("| %s | %s | %s | %s |\n", kStageNames[st], pct(nn / total).c_str(),
                nn > 0 ? pct(gg / nn, 1).c_str() : "-", pct(gg / total).c_str());
    if (tsv)
      std::fprintf(tsv, "breakdown\t%s\t%s\tall\t%s\t%.6f\t%.6f\n", s.info.name.c_str(), vname.c_str(), kStageNames[st],
                   nn / total, gg / total);
  }
  double acc = 0, acc_bad = 0;
  for (int r = 0; r < kRegions; ++r) {
    acc += st_n[r][kAccepted];
    acc_bad += st_n[r][kAccepted] - st_good[r][kAccepted];
  }
  {
    double hist[4] = {};  // runner-up distance 2, 3-4, 5-8, > 8
    double nu = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        if (reg.at(x, y) == kNotEvaluated || c.stage.at(x, y) != kUniqueness) continue;
        const int d = c.runner_up.at(x, y);
        hist[d <= 2 ? 0 : (d <= 4 ? 1 : (d <= 8 ? 2 : 3))] += 1;
        nu += 1;
      }
    if (nu > 0)
      std::printf("| (uniqueness: the runner-up 2 / 3-4 / 5-8 / > 8 px from the winner) | %s / %s / %s / %s %% of "
                  "them | | |\n",
                  pct(hist[0] / nu, 1).c_str(), pct(hist[1] / nu, 1).c_str(), pct(hist[2] / nu, 1).c_str(),
                  pct(hist[3] / nu, 1).c_str());
  }
  std::printf("| (accepted, wrong) | %s of all (%s of the accepted) | | |\n", pct(acc_bad / total).c_str(),
              pct(acc > 0 ? acc_bad / acc : 0).c_str());
  std::printf("\n| region | %% of all | uniq. | LR out | LR disagr. | speckle | rejected, right before | accepted wrong |");
  if (sgbm) std::printf(" SGBM missing | SGBM accepted wrong |");
  std::printf("\n|---|---:|---:|---:|---:|---:|---:|---:|%s\n", sgbm ? "---:|---:|" : "");
  for (int r = 0; r < kRegions; ++r) {
    const double nr = region_n[r];
    if (nr == 0) continue;
    double rg = 0;
    for (int st = 1; st < kStages; ++st) rg += st_good[r][st];
    std::printf("| %s | %s | %s | %s | %s | %s | %s | %s |", kRegionNames[r], pct(nr / total, 1).c_str(),
                pct(st_n[r][kUniqueness] / nr, 1).c_str(), pct(st_n[r][kLrOutside] / nr, 1).c_str(),
                pct(st_n[r][kLrDisagree] / nr, 1).c_str(), pct(st_n[r][kSpeckle] / nr, 1).c_str(),
                pct(rg / nr, 1).c_str(), pct((st_n[r][kAccepted] - st_good[r][kAccepted]) / nr, 1).c_str());
    if (sgbm) std::printf(" %s | %s |", pct(cv_missing[r] / nr, 1).c_str(), pct(cv_bad[r] / nr, 1).c_str());
    std::printf("\n");
    if (tsv) {
      std::fprintf(tsv, "region\t%s\t%s\t%s\t%.6f", s.info.name.c_str(), vname.c_str(), kRegionNames[r], nr / total);
      for (int st = 1; st < kStages; ++st) std::fprintf(tsv, "\t%.6f", st_n[r][st] / nr);
      std::fprintf(tsv, "\t%.6f\t%.6f", rg / nr, (st_n[r][kAccepted] - st_good[r][kAccepted]) / nr);
      if (sgbm) std::fprintf(tsv, "\t%.6f\t%.6f", cv_missing[r] / nr, cv_bad[r] / nr);
      std::fprintf(tsv, "\n");
    }
  }
  std::printf("(region rows: %% of the region's pixels; rejected, right before: rejected pixels whose removed value "
              "was within 2 px of the GT)\n");
  if (sgbm) {
    double m = 0, b = 0;
    for (int r = 0; r < kRegions; ++r) {
      m += cv_missing[r];
      b += cv_bad[r];
    }
    std::printf("\nSGBM over the `all` mask: missing %s %%, accepted and wrong %s %% (ours: rejected %s %%, accepted "
                "and wrong %s %%)\n",
                pct(m / total).c_str(), pct(b / total).c_str(), pct((total - acc) / total).c_str(),
                pct(acc_bad / total).c_str());
  }
  // How discriminative the costs are, by region: the census cost at the GT disparity
  // (rounded), the best cost more than 1 px from it, and the aggregated margin that
  // the uniqueness test reads.
  std::vector<float> conf[kRegions];
  double c_gt[kRegions] = {}, c_margin[kRegions] = {}, c_n[kRegions] = {};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int r = reg.at(x, y);
      if (r == kNotEvaluated) continue;
      conf[r].push_back(c.confidence.at(x, y));
      const int kg = static_cast<int>(std::lround(s.gt.at(x, y))) - min_disparity;
      if (kg < 0 || kg >= cost.n) continue;
      const std::uint8_t* cv = cost.at(x, y);
      int other = 1 << 20;
      for (int k = 0; k < cost.n; ++k)
        if (std::abs(k - kg) > 1) other = std::min(other, static_cast<int>(cv[k]));
      if (other == (1 << 20)) continue;
      c_gt[r] += cv[kg];
      c_margin[r] += other - static_cast<int>(cv[kg]);
      c_n[r] += 1;
    }
  std::printf("\n| region | C(d_gt) mean | min C(\\|d - d_gt\\| > 1) - C(d_gt) mean | median (s2 - S(k*)) / s2 "
              "%% | (s2 - S(k*)) / s2 < 5 %% share |\n|---|---:|---:|---:|---:|\n");
  for (int r = 0; r < kRegions; ++r) {
    if (conf[r].empty()) continue;
    std::vector<float>& v = conf[r];
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    const double med = v[v.size() / 2];
    double low = 0;
    for (float f : v) low += f < 0.05f ? 1 : 0;
    std::printf("| %s | %.1f | %.1f | %.1f | %s |\n", kRegionNames[r], c_n[r] > 0 ? c_gt[r] / c_n[r] : -1.0,
                c_n[r] > 0 ? c_margin[r] / c_n[r] : -1.0, 100.0 * med, pct(low / static_cast<double>(v.size()), 1).c_str());
  }
}

int run(int argc, char** argv) {
  std::string data, scenes_filter, tsv_path;
  bool breakdown = false, with_opencv = true;
  std::vector<Variant> variants;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    std::string v;
    if (a == "--data" && value(&data)) continue;
    if (a == "--scenes" && value(&scenes_filter)) continue;
    if (a == "--tsv" && value(&tsv_path)) continue;
    if (a == "--breakdown") {
      breakdown = true;
      continue;
    }
    if (a == "--no-opencv") {
      with_opencv = false;
      continue;
    }
    if (a == "--variant" && value(&v)) {
      Variant var;
      if (std::string e = parse_variant(v, &var); !e.empty()) {
        std::fprintf(stderr, "depthcue-sgm-rejections: %s\n%s", e.c_str(), kUsage);
        return kExitUsage;
      }
      variants.push_back(var);
      continue;
    }
    if (a == "--help" || a == "-h") {
      std::printf("%s", kUsage);
      return kExitOk;
    }
    std::fprintf(stderr, "depthcue-sgm-rejections: bad argument %s\n%s", a.c_str(), kUsage);
    return kExitUsage;
  }
  if (data.empty()) {
    std::fprintf(stderr, "depthcue-sgm-rejections: --data is required\n%s", kUsage);
    return kExitUsage;
  }
  if (variants.empty()) variants.push_back(Variant{"default", {}, 0, LrMode::kSpec, 1});
  for (const Variant& v : variants) {
    stereo::SgmParams p = v.p;
    if (Status s = stereo::validate(p); !s) {
      std::fprintf(stderr, "depthcue-sgm-rejections: --variant %s: %s\n", v.name.c_str(), s.message().c_str());
      return kExitUsage;
    }
  }
  std::vector<SceneInfo> scenes;
  if (Status s = find_scenes(data, &scenes); !s) {
    std::fprintf(stderr, "depthcue-sgm-rejections: --data: %s\n", s.message().c_str());
    return kExitUsage;
  }
  if (Status s = select_scenes(scenes_filter, &scenes); !s) {
    std::fprintf(stderr, "depthcue-sgm-rejections: %s\n", s.message().c_str());
    return kExitUsage;
  }
  std::FILE* tsv = tsv_path.empty() ? nullptr : std::fopen(tsv_path.c_str(), "w");
  if (!tsv_path.empty() && !tsv) {
    std::fprintf(stderr, "depthcue-sgm-rejections: cannot write %s\n", tsv_path.c_str());
    return kExitUsage;
  }
  // Variants grouped by their aggregation, in the order given.
  std::vector<std::size_t> order(variants.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return aggregation_key(variants[a]) < aggregation_key(variants[b]);
  });
  int failures = 0;
  std::vector<std::string> names;
  std::vector<std::vector<Result>> results;  // [scene][variant]
  std::vector<Result> sgbm_results;
  for (const SceneInfo& info : scenes) {
    Scene scene;
    if (Status s = load_scene(info, &scene); !s) {
      std::fprintf(stderr, "depthcue-sgm-rejections: %s: %s\n", info.name.c_str(), s.to_string().c_str());
      ++failures;
      continue;
    }
    names.push_back(info.name);
    const stereo::StereoImage L = stereo::StereoImage::from(scene.left.cview());
    const stereo::StereoImage R = stereo::StereoImage::from(scene.right.cview());
    Image<std::uint16_t> gl, gr;
    stereo::to_grey(L, &gl);
    stereo::to_grey(R, &gr);
    const bool is16 = L.type == stereo::PixelType::kGrey16;
    const Image<std::uint8_t> reg = regions(scene, gl);
    ImageF sgbm;
    Result sgbm_r;
    if (with_opencv) {
      stereo::SgmParams p;
      p.num_disparities = info.num_disparities;
      Status s;
      auto m = stereo::make_stereo_matcher("opencv", p, &s);
      if (m) s = m->compute(L, R, &sgbm);
      if (!m || !s.is_ok()) {
        std::fprintf(stderr, "depthcue-sgm-rejections: %s opencv: %s\n", info.name.c_str(), s.to_string().c_str());
        ++failures;
        sgbm = ImageF();
      } else {
        sgbm_r = score(scene, sgbm);
      }
    }
    sgbm_results.push_back(sgbm_r);
    std::vector<Result> row(variants.size());
    std::string key;
    ref::Volume<std::uint16_t> sum;
    ref::Volume<std::uint8_t> cost;
    for (std::size_t vi : order) {
      const Variant& v = variants[vi];
      stereo::SgmParams p = v.p;
      p.num_disparities = info.num_disparities + v.ndisp_add;
      if (Status s = stereo::validate(p); !s) {
        std::fprintf(stderr, "depthcue-sgm-rejections: %s %s: %s\n", info.name.c_str(), v.name.c_str(),
                     s.message().c_str());
        ++failures;
        continue;
      }
      std::fprintf(stderr, "[%s] %s\n", info.name.c_str(), v.name.c_str());
      if (aggregation_key(v) != key) {
        key = aggregation_key(v);
        ref::CensusImage cl, cr;
        ref::census(gl, p.census, &cl);
        ref::census(gr, p.census, &cr);
        ref::cost_volume(cl, cr, p.min_disparity, p.num_disparities, stereo::census_max_cost(p.census), &cost);
        ref::aggregate(cost, gl, is16, p, p.paths == 8 ? ref::kPaths8 : ref::kPaths4, p.paths, &sum);
      }
      Chain c;
      if (!run_chain(sum, p, v.lr, v.uniq_exclude, breakdown, &c)) {
        std::fprintf(stderr, "depthcue-sgm-rejections: %s %s: the re-run chain differs from ref::finish\n",
                     info.name.c_str(), v.name.c_str());
        ++failures;
      }
      row[vi] = score(scene, c.final_map);
      if (breakdown) print_breakdown(scene, reg, v.name, c, cost, p.min_disparity, sgbm.empty() ? nullptr : &sgbm, tsv);
    }
    if (breakdown && !sgbm.empty()) {
      std::printf("\nSGBM on %s: density %s %%, raw bad-2 all %s %%, filled %s %%\n", info.name.c_str(),
                  pct(sgbm_r.density).c_str(), pct(sgbm_r.raw).c_str(), pct(sgbm_r.filled).c_str());
    }
    results.push_back(row);
  }
  // Scene x variant tables.
  auto header = [&](const char* what) {
    std::printf("\n%s\n\n| scene | SGBM |", what);
    for (const Variant& v : variants) std::printf(" %s |", v.name.c_str());
    std::printf("\n|---|---:|");
    for (std::size_t i = 0; i < variants.size(); ++i) std::printf("---:|");
    std::printf("\n");
  };
  header("bad-2.0 over the `all` mask, raw / filled (%; a missing pixel is an error)");
  std::vector<double> mean_raw(variants.size()), mean_filled(variants.size());
  double sgbm_mean_raw = 0, sgbm_mean_filled = 0;
  for (std::size_t si = 0; si < results.size(); ++si) {
    std::printf("| %s | %s / %s |", names[si].c_str(), pct(sgbm_results[si].raw).c_str(),
                pct(sgbm_results[si].filled).c_str());
    sgbm_mean_raw += sgbm_results[si].raw / static_cast<double>(results.size());
    sgbm_mean_filled += sgbm_results[si].filled / static_cast<double>(results.size());
    for (std::size_t vi = 0; vi < variants.size(); ++vi) {
      const Result& r = results[si][vi];
      std::printf(" %s / %s |", pct(r.raw).c_str(), pct(r.filled).c_str());
      mean_raw[vi] += r.raw / static_cast<double>(results.size());
      mean_filled[vi] += r.filled / static_cast<double>(results.size());
      if (tsv)
        std::fprintf(tsv, "score\t%s\t%s\t%.6f\t%.6f\t%.6f\t%.6f\n", names[si].c_str(), variants[vi].name.c_str(),
                     r.raw, r.filled, r.density, r.raw_nonocc);
    }
    if (tsv)
      std::fprintf(tsv, "score\t%s\tSGBM\t%.6f\t%.6f\t%.6f\t%.6f\n", names[si].c_str(), sgbm_results[si].raw,
                   sgbm_results[si].filled, sgbm_results[si].density, sgbm_results[si].raw_nonocc);
    std::printf("\n");
  }
  std::printf("| mean | %s / %s |", pct(sgbm_mean_raw).c_str(), pct(sgbm_mean_filled).c_str());
  for (std::size_t vi = 0; vi < variants.size(); ++vi)
    std::printf(" %s / %s |", pct(mean_raw[vi]).c_str(), pct(mean_filled[vi]).c_str());
  std::printf("\n");
  header("density of the raw map (%)");
  for (std::size_t si = 0; si < results.size(); ++si) {
    std::printf("| %s | %s |", names[si].c_str(), pct(sgbm_results[si].density, 1).c_str());
    for (std::size_t vi = 0; vi < variants.size(); ++vi) std::printf(" %s |", pct(results[si][vi].density, 1).c_str());
    std::printf("\n");
  }
  // Each variant against the first (the rule of the Tsukuba analysis).
  std::printf("\nAgainst `%s`: Tsukuba raw vs SGBM's; scenes worse by more than 0.1 %% (raw or filled); mean change\n\n",
              variants[0].name.c_str());
  std::printf("| variant | tsukuba raw (SGBM) | scenes worse > 0.1 | worst change (scene) | mean raw change | mean "
              "filled change | all three hold |\n|---|---|---:|---|---:|---:|---|\n");
  for (std::size_t vi = 0; vi < variants.size(); ++vi) {
    int worse = 0;
    double worst = -1e9;
    std::string worst_where;
    std::string tsukuba = "-";
    bool tsukuba_ok = true;
    for (std::size_t si = 0; si < results.size(); ++si) {
      const Result& r = results[si][vi];
      const Result& b = results[si][0];
      if (names[si].find("tsukuba") != std::string::npos) {
        tsukuba = pct(r.raw) + " (" + pct(sgbm_results[si].raw) + ")";
        tsukuba_ok = sgbm_results[si].raw < 0 || r.raw <= sgbm_results[si].raw;
        continue;
      }
      const double dr = r.raw - b.raw, df = r.filled - b.filled;
      if (dr > 0.001 || df > 0.001) ++worse;
      const double m = std::max(dr, df);
      if (m > worst) {
        worst = m;
        worst_where = names[si] + (dr >= df ? " raw" : " filled");
      }
    }
    const double mr = mean_raw[vi] - mean_raw[0], mf = mean_filled[vi] - mean_filled[0];
    const bool holds = tsukuba_ok && worse == 0 && mr < 0 && mf < 0;
    char wbuf[32] = "-";
    if (!worst_where.empty()) std::snprintf(wbuf, sizeof wbuf, "%+.2f", 100.0 * worst);
    char mrb[32], mfb[32];
    std::snprintf(mrb, sizeof mrb, "%+.2f", 100.0 * mr);
    std::snprintf(mfb, sizeof mfb, "%+.2f", 100.0 * mf);
    std::printf("| %s | %s | %d | %s (%s) | %s | %s | %s |\n", variants[vi].name.c_str(), tsukuba.c_str(), worse, wbuf,
                worst_where.c_str(), mrb, mfb, holds ? "yes" : "no");
  }
  if (tsv) std::fclose(tsv);
  return failures ? kExitRuntime : kExitOk;
}

}  // namespace
}  // namespace depthcue::eval

int main(int argc, char** argv) { return depthcue::eval::run(argc, argv); }
