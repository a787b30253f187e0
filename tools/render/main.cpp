// depthcue-render: renders the pictorial depth cues of one stereo frame offline.
//
//   depthcue-render --left L.png (--right R.png [--stereo-backend auto|cuda|opencv|reference]
//                                 | --disparity D [--disparity-scale S] [--missing V])
//                   (--focus-m Z [--calib FILE | --focal-px F --baseline-m B] | --focus-disparity D)
//                   [--effects ...] [--backend cpu|cuda|auto] [--levels N] [parameters...]
//                   --out OUT.png [--out-disparity D.pfm] [--compare C.png]
//
// The manual is docs/RENDER.md. Exit codes: 0 success, 1 runtime error (a file
// that cannot be read or parsed, sizes that do not fit, an unavailable backend,
// an output that cannot be written), 2 usage error (the command line). Outputs
// are all or nothing: each is written to a temporary file in its folder, and
// only when every one is complete are they renamed onto their names.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "depthcue/backends.h"
#include "depthcue/io/cv/compare_image.h"
#include "depthcue/io/cv/disparity_png.h"
#include "depthcue/io/cv/disparity_preview.h"
#include "depthcue/io/cv/image_file.h"
#include "depthcue/io/file.h"
#include "depthcue/io/middlebury_calib.h"
#include "depthcue/pixel_formulas.h"
#include "depthcue/stereo/stereo_matcher.h"
#include "depthcue/version.h"
#include "render_options.h"

namespace depthcue::render {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

int fail(int code, const std::string& msg) {
  std::fprintf(stderr, "depthcue-render: error: %s\n", msg.c_str());
  return code;
}
void note(const std::string& msg) { std::fprintf(stderr, "depthcue-render: note: %s\n", msg.c_str()); }
void stage(const char* name, double ms, const std::string& what = "") {
  std::printf("  %-22s %9.2f ms%s%s\n", name, ms, what.empty() ? "" : "  ", what.c_str());
}
std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

struct Output {
  std::string what;  // "--out", ...
  io::PendingFile file;
  std::vector<std::uint8_t> bytes;
};

// Finishes the focus and camera from the calibration file; a problem is a
// runtime error naming the file.
Status apply_calibration(const Options& o, Params* p) {
  if (o.calib.empty()) {
    if (!o.has_camera) {
      const CameraModel def;
      char pair[96];
      std::snprintf(pair, sizeof pair, "focal length %g px, baseline %g m", def.focal_length_px, def.baseline_m);
      if (o.has_focus_m)
        note(std::string("no calibration given: using the documented default camera pair of depthcue/params.h (") +
             pair + ") to turn disparity into distance; give --calib or --focal-px and --baseline-m for true distances");
      else if (p->image_scale_px_per_mm == 0.0f)
        note(std::string("no calibration given: the blur radius uses the default camera pair of depthcue/params.h (") +
             pair + "): r = A / B * |d0 - d|");
    }
    return Status::ok();
  }
  io::MiddleburyCalib c;
  if (Status s = io::read_middlebury_calib(o.calib, &c); !s) return s;
  p->camera = c.camera();
  for (const std::string& e : validation_errors(*p))
    if (e.rfind("camera.", 0) == 0) return {StatusCode::kBadFormat, o.calib + ": " + e};
  if (o.has_focus_m && c.doffs_px != 0.0) {
    // Z = f B / (d + doffs): focus on the disparity of z0 in this map's px. The
    // blur r = k |1/z0 - 1/Z| = k / (f B) |d0 - d| is then exact.
    const double d0 = c.disparity_at(o.focus_m);
    if (!(d0 > 0))
      return {StatusCode::kInvalidArgument,
              "--focus-m " + std::to_string(o.focus_m) + ": with " + o.calib + " (doffs " +
                  std::to_string(c.doffs_px) + " px) this distance has disparity " + std::to_string(d0) +
                  " px, outside the scene's disparity range (> 0)"};
    p->focus_mode = FocusMode::kDisparity;
    p->focus_disparity_px = static_cast<float>(d0);
  }
  return Status::ok();
}

int run(int argc, char** argv) {
  CLI::App app{"depthcue-render: renders depth of field, depth-dependent local contrast, depth-buffer unsharp "
               "masking and depth-based desaturation of one stereo frame (docs/RENDER.md).",
               "depthcue-render"};
  app.footer("Exit codes: 0 success, 1 runtime error (a file, the backend, an output), 2 usage error.");
  app.set_version_flag("--version", std::string("depthcue-render ") + DEPTHCUE_VERSION_STRING, "print the version and exit");
  Options o;
  add_options(app, o);
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return app.exit(e);  // --help
  } catch (const CLI::ParseError& e) {
    return fail(kExitUsage, std::string(e.what()) + " (run with --help for the options)");
  }
  o.has_focus_m = app.count("--focus-m") > 0;
  o.has_focus_disparity = app.count("--focus-disparity") > 0;
  o.has_camera = app.count("--focal-px") > 0;
  Backend backend = Backend::kAuto;
  io::DisparityCoding coding;
  if (std::string e = finish_options(o, &backend, &coding); !e.empty()) return fail(kExitUsage, e);
  Params& p = o.params;

  // Every output file is created (empty, under a temporary name) before any
  // work, so a folder that does not exist fails at once.
  std::vector<Output> outs;
  auto add_out = [&](const std::string& what, const std::string& path) -> Status {
    Output out;
    out.what = what;
    if (Status s = io::PendingFile::create(path, &out.file); !s) return s;
    outs.push_back(std::move(out));
    return Status::ok();
  };
  {
    Status s = add_out("--out", o.out);
    if (s && !o.out_disparity.empty()) s = add_out("--out-disparity", o.out_disparity);
    if (s && !o.out_disparity.empty()) s = add_out("preview", preview_path(o.out_disparity));
    if (s && !o.compare.empty()) s = add_out("--compare", o.compare);
    if (!s) return fail(kExitRuntime, s.message());
  }

  if (Status s = apply_calibration(o, &p); !s) return fail(kExitRuntime, s.message());

  std::printf("depthcue-render\n");
  const auto t_all = Clock::now();
  // --- load --------------------------------------------------------------
  auto t0 = Clock::now();
  ImageU8 left;
  if (Status s = io::read_rgb8(o.left, &left); !s) return fail(kExitRuntime, s.message());
  stage("load left", ms_since(t0), o.left + " (" + size_text(left.width(), left.height()) + ")");

  ImageF disparity;
  if (!o.right.empty()) {
    t0 = Clock::now();
    ImageU8 right;
    if (Status s = io::read_rgb8(o.right, &right); !s) return fail(kExitRuntime, s.message());
    stage("load right", ms_since(t0), o.right);
    if (right.width() != left.width() || right.height() != left.height())
      return fail(kExitRuntime, "--right " + o.right + " is " + size_text(right.width(), right.height()) +
                                    " but --left " + o.left + " is " + size_text(left.width(), left.height()));
    stereo::SgmParams sp = o.sgm;
    sp.num_disparities = o.num_disparities ? o.num_disparities : auto_num_disparities(left.width());
    t0 = Clock::now();
    Status s;
    std::unique_ptr<stereo::StereoMatcher> matcher;
    if (o.stereo_backend == "auto") {
      // cuda where this build has it and a GPU is usable, else opencv, else the reference.
      for (const char* b : {"cuda", "opencv", "reference"}) {
        Status bs;
        matcher = stereo::make_stereo_matcher(b, sp, &bs);
        if (matcher) break;
        if (bs.code() != StatusCode::kUnavailable) return fail(kExitRuntime, "stereo backend " + std::string(b) + ": " + bs.message());
        if (std::string(b) == "cuda") note("--stereo-backend auto: cuda is unavailable (" + bs.message() + "); trying opencv");
      }
      if (!matcher) return fail(kExitRuntime, "--stereo-backend auto: no stereo backend is available");
    } else {
      matcher = stereo::make_stereo_matcher(o.stereo_backend, sp, &s);
      if (!matcher) return fail(kExitRuntime, "--stereo-backend " + o.stereo_backend + ": " + s.message());
    }
    stereo::MatchTimings mt;
    s = matcher->compute(stereo::StereoImage::from(left.cview()), stereo::StereoImage::from(right.cview()),
                         &disparity, nullptr, &mt);
    if (!s) return fail(kExitRuntime, std::string("stereo backend ") + matcher->name() + ": " + s.message());
    stage("stereo", ms_since(t0), std::string(matcher->name()) + ", " + std::to_string(sp.num_disparities) +
                                      " disparities from " + std::to_string(sp.min_disparity) + ", " +
                                      std::to_string(sp.paths) + " paths" +
                                      (std::string(matcher->name()) == "opencv"
                                           ? ", block " + std::to_string(sp.opencv.block_size)
                                           : std::string()));
  } else {
    t0 = Clock::now();
    if (Status s = io::cv_disparity_files().load(o.disparity, coding, &disparity); !s)
      return fail(kExitRuntime, s.message());
    stage("load disparity", ms_since(t0), o.disparity);
    if (disparity.width() != left.width() || disparity.height() != left.height())
      return fail(kExitRuntime, "--disparity " + o.disparity + " is " +
                                    size_text(disparity.width(), disparity.height()) + " but --left " + o.left +
                                    " is " + size_text(left.width(), left.height()));
  }
  long long valid = 0;
  float dmin = px::kFloatMax, dmax = 0;
  for (int y = 0; y < disparity.height(); ++y)
    for (int x = 0; x < disparity.width(); ++x) {
      const float v = disparity.at(x, y);
      if (!px::is_valid_disparity(v)) continue;
      ++valid;
      dmin = std::min(dmin, v);
      dmax = std::max(dmax, v);
    }
  const double total_px = static_cast<double>(disparity.width()) * disparity.height();
  if (valid == 0) {
    note("the disparity map has no valid pixel: everything is treated as in focus");
    dmin = dmax = 0;
  }

  // --- describe the focus ------------------------------------------------
  const DofModel m = make_dof_model(p);
  const double fb = static_cast<double>(p.camera.focal_length_px) * p.camera.baseline_m;
  const double d0 = static_cast<double>(m.inv_z0) * fb;
  char line[256];
  std::snprintf(line, sizeof line, "disparity %.2f..%.2f px (%.1f %% valid); focus at %.2f px = %.3f m%s", dmin, dmax,
                100.0 * valid / total_px, d0, 1.0 / m.inv_z0,
                p.camera.calibrated ? "" : " (default camera)");
  std::printf("%s\n", line);
  std::snprintf(line, sizeof line, "blur radius: %.2f px at d = %.2f, %.2f px at d = %.2f (sharp below 1 px)",
                px::blur_radius(dmin, m), dmin, px::blur_radius(dmax, m), dmax);
  std::printf("%s\n", line);

  // --- pipeline ----------------------------------------------------------
  Status st;
  std::string fallback;
  auto pipeline = make_pipeline(backend, &st, &fallback);
  if (!pipeline) return fail(kExitRuntime, "--backend " + o.backend + ": " + st.message());
  if (!fallback.empty()) note(fallback);
  t0 = Clock::now();
  if (Status s = pipeline->configure(left.width(), left.height()); !s)
    return fail(kExitRuntime, "backend " + std::string(pipeline->name()) + ": " + s.message());
  stage("configure", ms_since(t0), std::string("backend ") + pipeline->name());
  ImageU8 enhanced(left.width(), left.height(), 3);
  ImageF refined(left.width(), left.height(), 1);
  FrameTimings timings;
  FrameInput in{left.cview(), disparity.cview()};
  FrameOutput out{enhanced.view(), refined.view()};
  t0 = Clock::now();
  if (Status s = pipeline->process(in, p, out, &timings); !s)
    return fail(kExitRuntime, "backend " + std::string(pipeline->name()) + ": " + s.to_string());
  const double process_ms = ms_since(t0);
  for (int i = 0; i < timings.count; ++i) stage(timings.stages[i].name, timings.stages[i].ms);
  stage("pipeline total", process_ms, std::string("backend ") + pipeline->name() + ", " +
                                          std::to_string(p.levels) + " levels, effects " + o.effects);

  // --- encode and save ---------------------------------------------------
  t0 = Clock::now();
  for (Output& ou : outs) {
    Status s;
    const std::string& path = ou.file.target();
    if (ou.what == "--out") {
      s = io::encode_image(path, enhanced.cview(), &ou.bytes);
    } else if (ou.what == "--out-disparity") {
      io::DisparityCoding oc;
      if (io::lower_extension(path) != ".pfm") oc.scale = 256;  // KITTI's convention, 0 = missing
      s = io::cv_disparity_files().encode(path, refined.cview(), oc, &ou.bytes);
    } else if (ou.what == "preview") {
      ImageU8 preview;
      s = io::make_disparity_preview(refined.cview(), &preview);
      if (s) s = io::encode_image(path, preview.cview(), &ou.bytes);
    } else {
      ImageU8 cmp;
      s = io::make_compare_image(left.cview(), enhanced.cview(), &cmp);
      if (s) s = io::encode_image(path, cmp.cview(), &ou.bytes);
    }
    if (!s) return fail(kExitRuntime, s.message());
  }
  const double encode_ms = ms_since(t0);
  t0 = Clock::now();
  for (Output& ou : outs)
    if (Status s = ou.file.write(ou.bytes); !s) return fail(kExitRuntime, s.message());
  for (Output& ou : outs)
    if (Status s = ou.file.commit(); !s) return fail(kExitRuntime, s.message());
  std::string names;
  for (const Output& ou : outs) names += (names.empty() ? "" : ", ") + ou.file.target();
  stage("encode", encode_ms);
  stage("save", ms_since(t0), names);
  stage("total", ms_since(t_all));
  return kExitOk;
}

}  // namespace
}  // namespace depthcue::render

int main(int argc, char** argv) {
  try {
    return depthcue::render::run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "depthcue-render: error: %s\n", e.what());
    return depthcue::render::kExitRuntime;
  }
}
