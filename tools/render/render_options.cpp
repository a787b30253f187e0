// depthcue-render: option declarations and their checks. See render_options.h.
#include "render_options.h"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <sstream>

#include <CLI/CLI.hpp>

#include "depthcue/io/cv/disparity_png.h"
#include "depthcue/io/cv/image_file.h"
#include "depthcue/io/file.h"
#include "depthcue/parse_number.h"

namespace depthcue::render {
namespace {

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string default_gamma(const Params& p) {
  std::string s;
  for (int i = 0; i < p.levels; ++i) s += (i ? "," : "") + fmt(p.gamma[i]);
  return s;
}

// "dof,contrast,usm,desat" | "none" | "all".
std::string parse_effects(const std::string& text, EffectSwitches* e) {
  *e = EffectSwitches{};
  if (text == "none") {
    e->dof = e->local_contrast = e->depth_usm = e->desaturation = false;
    return "";
  }
  if (text == "all") return "";
  e->dof = e->local_contrast = e->depth_usm = e->desaturation = false;
  std::stringstream in(text);
  std::string item;
  int n = 0;
  while (std::getline(in, item, ',')) {
    ++n;
    if (item == "dof") e->dof = true;
    else if (item == "contrast") e->local_contrast = true;
    else if (item == "usm") e->depth_usm = true;
    else if (item == "desat") e->desaturation = true;
    else
      return "--effects: '" + item + "' is not one of dof, contrast, usm, desat (or give 'none' or 'all' alone)";
  }
  if (n == 0) return "--effects: empty list; give dof,contrast,usm,desat, a part of it, or none";
  return "";
}

}  // namespace

void add_options(CLI::App& app, Options& o) {
  const Params d;  // the documented defaults, shown in --help
  const char* in = "Input";
  app.add_option("--left", o.left, "Left view (PNG, JPEG, PPM, ...): the reference view, 8-bit sRGB")
      ->required()->group(in);
  auto* right = app.add_option("--right", o.right,
                                "Right view of a rectified pair: disparity by the stereo backend (--stereo-backend)")
                    ->group(in);
  auto* disp = app.add_option("--disparity", o.disparity,
                              "Disparity of the left view: PFM (.pfm), grey 8/16-bit PNG (.png) or PGM (.pgm)")
                   ->group(in);
  right->excludes(disp);
  disp->excludes(right);
  app.add_option("--disparity-scale", o.disparity_scale,
                 "disparity = stored value / S (KITTI PNG: 256, Middlebury 2003 PNG: 4, PFM: 1)")
      ->capture_default_str()->needs(disp)->group(in);
  app.add_option("--missing", o.missing,
                 "Stored value meaning 'missing' (default: 0 for PNG/PGM, inf for PFM; non-finite is always missing)")
      ->needs(disp)->group(in);
  app.add_option("--stereo-backend", o.stereo_backend,
                 "With --right: auto (cuda where a GPU is usable, else opencv), cuda, opencv (StereoSGBM) or "
                 "reference (the scalar SGM: slow)")
      ->capture_default_str()->needs(right)->group(in);
  app.add_option("--num-disparities,--sgbm-num-disparities", o.num_disparities,
                 "With --right: disparities searched, 16..512 (0 = width / 8 rounded up to 16)")
      ->capture_default_str()->needs(right)->group(in);
  app.add_option("--min-disparity", o.sgm.min_disparity, "With --right: smallest disparity searched, px")
      ->capture_default_str()->needs(right)->group(in);
  app.add_option("--stereo-paths", o.sgm.paths, "With --right: SGM aggregation paths, 4 or 8")
      ->capture_default_str()->needs(right)->group(in);
  app.add_option("--sgbm-block-size", o.sgm.opencv.block_size, "With --stereo-backend opencv: SGBM block size, odd, 1..11")
      ->capture_default_str()->needs(right)->group(in);

  const char* fo = "Focus and camera";
  auto* fm = app.add_option("--focus-m", o.focus_m, "Focus distance z0 in metres (uses the camera model)")->group(fo);
  auto* fd = app.add_option("--focus-disparity", o.focus_disparity,
                            "Focus by disparity d0 in px (in the disparity map's px, after --disparity-scale)")
                 ->group(fo);
  fm->excludes(fd);
  fd->excludes(fm);
  auto* calib = app.add_option("--calib", o.calib, "Middlebury calib.txt: focal length, baseline and doffs")->group(fo);
  auto* f = app.add_option("--focal-px", o.focal_px, "Focal length in px (with --baseline-m)")->group(fo);
  auto* b = app.add_option("--baseline-m", o.baseline_m, "Stereo baseline in m (with --focal-px)")->group(fo);
  f->needs(b);
  b->needs(f);
  calib->excludes(f);
  calib->excludes(b);
  f->excludes(calib);
  b->excludes(calib);

  const char* ef = "Effects and parameters (depthcue::Params)";
  app.add_option("--effects", o.effects, "Comma-separated: dof,contrast,usm,desat; or none (pass-through), all")
      ->capture_default_str()->group(ef);
  app.add_option("--backend", o.backend, "cpu, cuda or auto (CUDA where it works, else the CPU)")
      ->capture_default_str()->group(ef);
  app.add_option("--levels", o.params.levels, "a trous levels N, 1..8")->capture_default_str()->group(ef);
  app.add_option("--sigma-image", o.params.sigma_image,
                 "Image range-weight scale at level 0, (CIELAB delta E)^2, doubles per level")
      ->capture_default_str()->group(ef);
  app.add_option("--sigma-disparity", o.params.sigma_disparity,
                 "Disparity range-weight scale at level 0, px^2, doubles per level")
      ->capture_default_str()->group(ef);
  app.add_option("--epsilon", o.params.epsilon,
                 "Outline-refinement threshold on k', [0, 1]; 1 disables it (--refinement paper)")
      ->capture_default_str()->group(ef);
  app.add_option("--refinement", o.params.refinement,
                 "How the refined disparity D_c is made: fill_median (the background fill, then a "
                 "colour-weighted median over the holes) or paper (the EAAW gap filling and outline refinement)")
      ->transform(CLI::CheckedTransformer(
          std::map<std::string, Refinement>{{"fill_median", Refinement::kFillMedian}, {"paper", Refinement::kPaper}},
          CLI::ignore_case))
      ->default_str("fill_median")
      ->group(ef);
  app.add_option("--fill-radius", o.params.fill_median.radius, "Fill median: window radius, px, 1..8")
      ->capture_default_str()->group(ef);
  app.add_option("--fill-sigma-color", o.params.fill_median.sigma_color,
                 "Fill median: colour scale, 8-bit levels per channel")
      ->capture_default_str()->group(ef);
  app.add_option("--fill-sigma-space", o.params.fill_median.sigma_space, "Fill median: distance scale, px")
      ->capture_default_str()->group(ef);
  app.add_option("--aperture-mm", o.params.aperture_mm, "Thin-lens aperture A in mm (eye 4.6, the paper's study 11.5)")
      ->capture_default_str()->group(ef);
  app.add_option("--v0-mm", o.params.lens_image_distance_mm,
                 "Lens-to-image distance v0 in mm (eye 24, the paper's study 60)")
      ->capture_default_str()->group(ef);
  app.add_option("--scale-px-per-mm", o.params.image_scale_px_per_mm,
                 "Image-plane scale s in px/mm; 0 = automatic (focal length / v0)")
      ->capture_default_str()->group(ef);
  app.add_option("--gamma", o.gamma,
                 "Local-contrast gain per level g0,g1,...: one value per level, or one value for all (default " +
                     default_gamma(d) + ")")
      ->delimiter(',')->group(ef);
  app.add_option("--rho", o.params.rho, "Depth-buffer unsharp-mask strength, L units per px of disparity")
      ->capture_default_str()->group(ef);
  app.add_option("--xi", o.params.xi, "Desaturation scale xi (larger = weaker)")->capture_default_str()->group(ef);

  const char* ou = "Output";
  app.add_option("--out", o.out, "Enhanced image (.png, .jpg, ...)")->required()->group(ou);
  app.add_option("--out-disparity", o.out_disparity,
                 "Refined disparity D_c (.pfm: float px, inf = missing; .png/.pgm: 16-bit, px * 256, 0 = missing); "
                 "a colour-mapped preview PNG is written next to it")
      ->group(ou);
  app.add_option("--compare", o.compare, "Side-by-side before/after image (.png, .jpg, ...)")->group(ou);
}

std::string option_for_field(const std::string& msg) {
  std::string field = msg.substr(0, msg.find(" = "));
  if (field.rfind("gamma[", 0) == 0) return "--gamma";
  static const std::pair<const char*, const char*> map[] = {
      {"levels", "--levels"},
      {"sigma_image", "--sigma-image"},
      {"sigma_disparity", "--sigma-disparity"},
      {"epsilon", "--epsilon"},
      {"refinement", "--refinement"},
      {"fill_median.radius", "--fill-radius"},
      {"fill_median.sigma_color", "--fill-sigma-color"},
      {"fill_median.sigma_space", "--fill-sigma-space"},
      {"focus_distance_m", "--focus-m"},
      {"focus_disparity_px", "--focus-disparity"},
      {"aperture_mm", "--aperture-mm"},
      {"lens_image_distance_mm", "--v0-mm"},
      {"image_scale_px_per_mm", "--scale-px-per-mm"},
      {"rho", "--rho"},
      {"xi", "--xi"},
      {"camera.focal_length_px", "--focal-px"},
      {"camera.baseline_m", "--baseline-m"},
  };
  for (const auto& [k, v] : map)
    if (field == k) return v;
  return "";
}

int auto_num_disparities(int width) {
  const int n = (width / 8 + 15) / 16 * 16;
  return n < 16 ? 16 : (n > 512 ? 512 : n);
}

std::string preview_path(const std::string& out_disparity) {
  const std::string ext = io::lower_extension(out_disparity);
  const std::string stem = out_disparity.substr(0, out_disparity.size() - ext.size());
  return stem + ".preview.png";
}

std::string finish_options(Options& o, Backend* backend, io::DisparityCoding* coding) {
  if (o.right.empty() && o.disparity.empty())
    return "give --right R.png (a stereo pair: disparity by the stereo backend) or --disparity D (a disparity file)";
  if (!o.has_focus_m && !o.has_focus_disparity)
    return "give --focus-m Z (focus distance in m) or --focus-disparity D (focus disparity in px)";

  const io::DisparityFiles files = io::cv_disparity_files();
  if (!o.disparity.empty() && !files.find(o.disparity))
    return "--disparity " + o.disparity + ": unknown disparity file type '" + io::lower_extension(o.disparity) +
           "' (known: " + files.describe() + ")";
  if (!std::isfinite(o.disparity_scale) || !(o.disparity_scale > 0))
    return "--disparity-scale: " + fmt(o.disparity_scale) + " must be a finite number > 0";
  coding->scale = o.disparity_scale;
  coding->missing.reset();
  if (!o.missing.empty()) {
    double m = 0;
    if (!parse_number(o.missing, &m)) return "--missing: '" + o.missing + "' is not a number (or inf)";
    coding->missing = m;
  }
  if (!o.right.empty()) {
    static const char* const kStereo[] = {"auto", "cuda", "opencv", "reference"};
    bool known = false;
    for (const char* k : kStereo) known = known || o.stereo_backend == k;
    if (!known)
      return "--stereo-backend: '" + o.stereo_backend + "' is not one of auto, cuda, opencv, reference";
    if (o.num_disparities != 0 && (o.num_disparities < 16 || o.num_disparities > 512))
      return "--num-disparities: " + std::to_string(o.num_disparities) + " must be 0 (automatic) or in [16, 512]";
    if (o.sgm.opencv.block_size < 1 || o.sgm.opencv.block_size > 11 || o.sgm.opencv.block_size % 2 == 0)
      return "--sgbm-block-size: " + std::to_string(o.sgm.opencv.block_size) + " must be odd, in [1, 11]";
    // The rest (paths, min disparity) by the one validate() of SgmParams, with the
    // range it names; num_disparities is checked once the width is known.
    stereo::SgmParams check = o.sgm;
    check.num_disparities = 128;
    if (Status s = stereo::validate(check); !s) {
      const std::string m = s.message();
      const std::string opt = m.rfind("paths", 0) == 0 ? "--stereo-paths"
                              : m.rfind("min_disparity", 0) == 0 ? "--min-disparity" : "stereo";
      return opt + ": " + m;
    }
  }

  if (Status s = parse_backend(o.backend, backend); !s) return "--backend: " + s.message();
  if (std::string e = parse_effects(o.effects, &o.params.effects); !e.empty()) return e;

  Params& p = o.params;
  if (!o.gamma.empty()) {
    const int n = static_cast<int>(o.gamma.size());
    if (n == 1) {
      for (float& g : p.gamma) g = o.gamma[0];
    } else if (n == p.levels) {
      for (int i = 0; i < n; ++i) p.gamma[i] = o.gamma[static_cast<std::size_t>(i)];
    } else {
      return "--gamma: " + std::to_string(n) + " values for " + std::to_string(p.levels) +
             " levels; give one value per level (--levels) or a single value for all";
    }
  }
  if (o.has_focus_m) {
    p.focus_mode = FocusMode::kDistance;
    p.focus_distance_m = static_cast<float>(o.focus_m);
  } else {
    p.focus_mode = FocusMode::kDisparity;
    p.focus_disparity_px = static_cast<float>(o.focus_disparity);
  }
  if (o.has_camera) {
    p.camera.focal_length_px = static_cast<float>(o.focal_px);
    p.camera.baseline_m = static_cast<float>(o.baseline_m);
    p.camera.calibrated = true;
  }
  std::string all;
  for (const std::string& e : validation_errors(p)) {
    const std::string opt = option_for_field(e);
    all += (all.empty() ? "" : "\n") + (opt.empty() ? e : opt + ": " + e);
  }
  if (!all.empty()) return all;

  // Outputs: known types, distinct names.
  if (!io::can_write_image(o.out))
    return "--out " + o.out + ": cannot write '" + io::lower_extension(o.out) + "' images (use .png or .jpg)";
  if (!o.compare.empty() && !io::can_write_image(o.compare))
    return "--compare " + o.compare + ": cannot write '" + io::lower_extension(o.compare) +
           "' images (use .png or .jpg)";
  if (!o.out_disparity.empty() && !files.find(o.out_disparity))
    return "--out-disparity " + o.out_disparity + ": unknown disparity file type '" +
           io::lower_extension(o.out_disparity) + "' (known: " + files.describe() + ")";
  std::vector<std::pair<std::string, std::string>> outs = {{"--out", o.out}};
  if (!o.compare.empty()) outs.emplace_back("--compare", o.compare);
  if (!o.out_disparity.empty()) {
    outs.emplace_back("--out-disparity", o.out_disparity);
    outs.emplace_back("the preview of --out-disparity", preview_path(o.out_disparity));
  }
  for (std::size_t i = 0; i < outs.size(); ++i)
    for (std::size_t j = i + 1; j < outs.size(); ++j)
      if (outs[i].second == outs[j].second)
        return outs[i].first + " and " + outs[j].first + " name the same file " + outs[i].second;
  return "";
}

}  // namespace depthcue::render
