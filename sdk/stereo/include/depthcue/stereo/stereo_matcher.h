// depthcue: the stereo backend interface, one interface for every backend.
//
// A backend turns a rectified stereo pair into the left view's disparity map in
// px (float32), with the depth-cue pipeline's missing value px::kMissing (-1) for
// every rejected pixel, and optionally a confidence map in [0, 1] (0 where
// rejected). Backends are chosen at run time by name, not by #ifdef, so one binary
// can hold one against another:
//
//   reference  the scalar reference SGM (sgm_reference.h); always there; slow
//   opencv     OpenCV's StereoSGBM (MODE_HH for 8 paths, MODE_HH4 for 4), with
//              OpenCV's documented settings (SgmParams::opencv); builds with OpenCV
//   cuda       our SGM on the GPU (cuda/stereo); builds with CUDA, needs a GPU
//
// Backend libraries register themselves (register_stereo_backend) when they are
// linked; link depthcue::stereo_all to get every backend this build has.
//
// Thread-safety: make_stereo_matcher() and the registry are thread-safe; a
// StereoMatcher object is thread-bound (one pair at a time, from one thread);
// separate objects may run concurrently.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "depthcue/image.h"
#include "depthcue/status.h"
#include "depthcue/stereo/sgm_params.h"
#include "depthcue/stereo/stereo_image.h"

namespace depthcue::stereo {

/// Per-call timing of one compute(), milliseconds of wall time.
struct MatchTimings {
  double total_ms = 0;   ///< the whole compute() call
  double device_ms = 0;  ///< `cuda`: the GPU work alone (events), else 0
};

class StereoMatcher {
 public:
  virtual ~StereoMatcher() = default;
  /// The backend's name ("reference", "opencv", "cuda").
  virtual const char* name() const = 0;
  /// The parameters it was made with (validated).
  virtual const SgmParams& params() const = 0;
  /// Allocates whatever frames of width x height need, so that compute() on
  /// such frames allocates nothing. Optional: compute() prepares itself.
  virtual Status prepare(int width, int height) = 0;
  /// Computes the left view's disparity. `disparity` (and `confidence` unless it
  /// is empty) must have the images' size and one channel. Errors (the outputs are
  /// then untouched): kInvalidArgument for images of the wrong size or type,
  /// kInternal for a library or device failure. Every backend's prologue is here:
  /// the pair (check_stereo_pair) and the outputs (check_outputs) are checked,
  /// naming the backend, and the call is timed; then match() does the work.
  Status compute(const StereoImage& left, const StereoImage& right, ImageView<float> disparity,
                 ImageView<float> confidence, MatchTimings* timings = nullptr);
  /// Convenience: resizes *disparity (and *confidence if not null) first.
  Status compute(const StereoImage& left, const StereoImage& right, ImageF* disparity,
                 ImageF* confidence = nullptr, MatchTimings* timings = nullptr);

 protected:
  /// The backend's work on a checked pair and checked outputs (compute()).
  /// *device_ms (null when the caller wants no timings): the GPU's time for it, where
  /// the backend measures one (else left 0).
  virtual Status match(const StereoImage& left, const StereoImage& right, ImageView<float> disparity,
                       ImageView<float> confidence, double* device_ms) = 0;
};

using StereoMatcherFactory = std::unique_ptr<StereoMatcher> (*)(const SgmParams& params, Status* status);

/// Registers (or replaces) a backend. Returns true, so that a library can write
/// `const bool registered = register_stereo_backend("cuda", &make);`.
bool register_stereo_backend(const char* name, StereoMatcherFactory factory);

/// Creates the backend `name` with `params`. Returns null and sets *status on
/// failure: kInvalidArgument for bad parameters (naming the field) or an unknown
/// name (listing the known ones), kUnavailable for a backend this build lacks
/// ("cuda" without CUDA, "opencv" without OpenCV) or that cannot run here (no GPU).
std::unique_ptr<StereoMatcher> make_stereo_matcher(std::string_view name, const SgmParams& params, Status* status);

/// The registered backend names, sorted.
std::vector<std::string> stereo_backends();

/// The reference backend (also reachable as make_stereo_matcher("reference")).
std::unique_ptr<StereoMatcher> make_reference_matcher(const SgmParams& params, Status* status);

/// Checks the output views of compute() against the input size.
Status check_outputs(const StereoImage& left, ImageView<float> disparity, ImageView<float> confidence,
                     const char* what);

}  // namespace depthcue::stereo
