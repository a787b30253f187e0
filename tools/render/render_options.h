// depthcue-render: the command line and its mapping onto depthcue::Params.
//
// Every field of depthcue::Params has one option; the focus options and the
// camera options set focus_mode, focus_*, and camera. Values are range-checked by
// depthcue::validate() and a bad one is reported with the option's name.
#pragma once

#include <string>
#include <vector>

#include "depthcue/io/disparity_file.h"
#include "depthcue/params.h"
#include "depthcue/pipeline.h"
#include "depthcue/stereo/sgm_params.h"

namespace CLI {
class App;
}

namespace depthcue::render {

/// Exit codes (docs/RENDER.md).
constexpr int kExitOk = 0;
constexpr int kExitRuntime = 1;  ///< a file, the backend or an output failed while running
constexpr int kExitUsage = 2;    ///< the command line is wrong (options, values, ranges)

/// The renderer's stereo defaults: SgmParams' with the left margin matched by
/// `opencv` too (OpencvSgbmParams::pad_left).
inline stereo::SgmParams render_sgm_defaults() {
  stereo::SgmParams p;
  p.opencv.pad_left = true;
  return p;
}

/// The search range --num-disparities 0 picks for an image of `width` px: width / 8
/// rounded up to a multiple of 16, in [16, 512] (64 for the 450-px Middlebury
/// scenes, whose largest disparity is 55).
int auto_num_disparities(int width);

struct Options {
  // Input.
  std::string left, right, disparity;
  double disparity_scale = 1.0;
  std::string missing;  ///< "" = the format's own (PFM: inf, PNG/PGM: 0)
  /// --right: the stereo backend ("auto", "cuda", "opencv", "reference") and its
  /// parameters (SgmParams defaults; opencv.pad_left on; num_disparities 0 =
  /// automatic, see auto_num_disparities).
  std::string stereo_backend = "auto";
  int num_disparities = 0;
  stereo::SgmParams sgm = render_sgm_defaults();
  // Focus and camera.
  double focus_m = 0, focus_disparity = 0;
  bool has_focus_m = false, has_focus_disparity = false;
  std::string calib;
  double focal_px = 0, baseline_m = 0;
  bool has_camera = false;
  // Effects and parameters.
  std::string effects = "dof,contrast,usm,desat";
  std::string backend = "auto";
  std::vector<float> gamma;
  Params params;  ///< the CLI's values (focus and camera finished by the caller)
  // Output.
  std::string out, out_disparity, compare;
};

/// Declares every option on `app`, bound to `o`.
void add_options(CLI::App& app, Options& o);

/// After parsing: checks what CLI11 cannot (one input mode, one focus, effects,
/// gamma count, backend name, numbers, output types) and fills o.params, then
/// runs depthcue::validate(). Returns "" or the message of a usage error, which
/// names the option.
std::string finish_options(Options& o, Backend* backend, io::DisparityCoding* coding);

/// "--sigma-image" for "sigma_image = ..." messages of depthcue::validate();
/// "" when the field has no option.
std::string option_for_field(const std::string& validate_message);

/// The preview file written next to --out-disparity: its extension replaced by
/// ".preview.png" (D.pfm -> D.preview.png).
std::string preview_path(const std::string& out_disparity);

}  // namespace depthcue::render
