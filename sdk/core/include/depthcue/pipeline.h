// depthcue: the depth-cue pipeline interface, one interface for every backend.
//
// A backend (the CPU reference, CUDA) turns an 8-bit sRGB left image and its
// disparity map into the enhanced 8-bit sRGB image and the refined dense
// disparity D_c. Backends are chosen at run time (make_pipeline in
// depthcue/backends.h), so one binary can hold one against the other.
//
// Thread-safety: a pipeline object is thread-bound (one frame at a time, from one
// thread); separate objects may run concurrently.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "depthcue/image.h"
#include "depthcue/params.h"
#include "depthcue/status.h"

namespace depthcue {

enum class Backend { kCpu, kCuda, kAuto };
/// "cpu", "cuda" or "auto"; anything else is kInvalidArgument naming the value.
Status parse_backend(std::string_view text, Backend* out);
const char* to_string(Backend b);

/// Per-stage wall time of one frame, in milliseconds. Fixed capacity: filling it
/// never allocates. Stage names are static strings.
struct FrameTimings {
  static constexpr int kMaxStages = 16;
  struct Stage {
    const char* name = "";
    double ms = 0.0;
  };
  std::array<Stage, kMaxStages> stages{};
  int count = 0;
  double total_ms = 0.0;

  void clear() { count = 0; total_ms = 0.0; }
  void add(const char* name, double ms) {
    if (count < kMaxStages) stages[count++] = {name, ms};
    total_ms += ms;
  }
  /// "to_lab 3.1 ms, decompose 80.2 ms, ..."
  std::string to_string() const;
};

struct FrameInput {
  /// Left image, 8-bit sRGB, 3 interleaved channels (R, G, B).
  ImageView<const std::uint8_t> rgb;
  /// Disparity of the left view on the same grid, in px (float32). Missing: any
  /// value < 0 or non-finite (producers write -1).
  ImageView<const float> disparity;
};

struct FrameOutput {
  /// Enhanced image, 8-bit sRGB, 3 interleaved channels, same size as the input.
  ImageView<std::uint8_t> rgb;
  /// Refined disparity D_c in px, same size; -1 where it stays missing (only where
  /// no valid input pixel lies within the transform's reach, e.g. an all-missing
  /// frame). Optional: leave empty if not wanted.
  ImageView<float> refined_disparity;
};

class DepthCuePipeline {
 public:
  virtual ~DepthCuePipeline() = default;
  virtual const char* name() const = 0;
  /// Allocates the work buffers for frames of width x height (any levels up to
  /// kMaxLevels). process() on frames of this size never allocates. Calling it
  /// again with another size reallocates. Refuses a size that is not positive
  /// (kInvalidArgument), then allocate() does the backend's part.
  Status configure(int width, int height);
  /// Processes one frame. Every backend's prologue is here: the parameters
  /// (validate()) and the frame (check_frame()) are checked first, and on error
  /// nothing is written; `timings` (may be null) is cleared; then run() does the
  /// work.
  Status process(const FrameInput& in, const Params& params, const FrameOutput& out, FrameTimings* timings);

 protected:
  /// configure()'s work for a positive size.
  virtual Status allocate(int width, int height) = 0;
  /// process()'s work on checked parameters and a checked frame; `timings` is
  /// null or cleared.
  virtual Status run(const FrameInput& in, const Params& params, const FrameOutput& out, FrameTimings* timings) = 0;
};

/// The CPU reference backend: rows processed in parallel on all cores (OpenMP).
std::unique_ptr<DepthCuePipeline> make_cpu_pipeline();

/// Checks that the views of a frame fit together (sizes, channel counts, no null
/// data). Used by every backend before it touches a pixel.
Status check_frame(const FrameInput& in, const FrameOutput& out);

}  // namespace depthcue
