// depthcue: the per-frame work of the device after capture: rectify -> stereo ->
// depth cues (docs/DEVICE.md, "Frame loop").
//
// A FrameProcessor is what the frame loop runs on each captured pair once it is
// ready. Two implementations:
//   gpu   (--backend cuda with --stereo cuda or none, in a build with CUDA): the
//         GPU-resident path of cuda/camera: one upload from pinned host memory,
//         rectify, SGM, depth cues on the GPU, one download of the enhanced image
//         (and of the rectified left image, the refined disparity and the SGM map
//         only where a frame asks for them); stages timed with CUDA events.
//   host  every other combination: the CPU remap (OpenCV's cv::remap, or the
//         reference remap in a build without OpenCV), the named stereo matcher and
//         the depth-cue pipeline of the backend, host memory in and out.
// Creating one may be slow (a CUDA context, the kernels' tables, the matcher's
// buffers), so the frame loop does it off the frame path and shows the plain
// picture meanwhile.
//
// Thread-safety: thread-bound (made on one thread, then used by the frame loop's
// processing thread only).
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "depthcue/capture/frame_source.h"
#include "depthcue/pipeline.h"
#include "depthcue/protocol/types.h"
#include "depthcue/stereo/rectification.h"
#include "depthcue/stereo/sgm_params.h"
#include "depthcue/temporal_filter.h"

namespace depthcue::device {

/// What one frame asks of the processor.
struct FrameWork {
  const capture::CapturedFrame* frame = nullptr;
  /// Resolved: kMatcher (needs the right image), kGroundTruth (the frame's), or kNone.
  protocol::DisparitySource disparity = protocol::DisparitySource::kNone;
  int max_disparity_px = 128;
  Params params;                    ///< with the rectified camera model
  bool want_refined = false;        ///< FrameResult::refined (the disparity stream)
  bool want_rectified_left = false; ///< FrameResult::rectified_left (the raw-left stream)
  bool want_matched = false;        ///< FrameResult::matched (a quality sample)
  /// The temporal filter of the matcher's disparity (docs/ALGORITHM.md, "Temporal
  /// filter"): between the matcher and the depth cues, kMatcher frames only; its
  /// history starts afresh with a new geometry or when it is switched on.
  /// FrameResult::matched stays the matcher's own map.
  bool temporal = true;
  TemporalFilterParams temporal_params;
};

/// One frame's outputs; buffers owned by the caller and reused (sized by the
/// processor, reallocated only when the size grows).
struct FrameResult {
  ImageU8 enhanced;        ///< 8-bit sRGB, 3 channels
  ImageU8 rectified_left;  ///< only with want_rectified_left
  /// The unrectified pair side by side, copied by the fail-safe path when a
  /// raw_pair stream is wanted (its frame goes back at once); 0 wide otherwise.
  ImageU8 raw_pair;
  ImageF refined;          ///< only with want_refined
  ImageF matched;          ///< only with want_matched and kMatcher
};

/// The frame geometry a processor is prepared for.
struct FrameGeometry {
  int width = 0, height = 0;
  /// The rectification maps, null when frames arrive rectified.
  std::shared_ptr<const stereo::RectificationMaps> maps;
  int max_disparity_px = 128;
  bool operator==(const FrameGeometry& o) const {
    return width == o.width && height == o.height && maps == o.maps && max_disparity_px == o.max_disparity_px;
  }
  bool operator!=(const FrameGeometry& o) const { return !(*this == o); }
};

class FrameProcessor {
 public:
  virtual ~FrameProcessor() = default;
  /// "gpu" or "host".
  virtual const char* kind() const = 0;
  /// The depth-cue backend's name ("cuda", "cpu").
  virtual const char* backend() const = 0;
  /// The stereo matcher's name ("cuda", "opencv", "reference"); "" without one.
  virtual const char* matcher() const = 0;
  /// True if it runs on the GPU (a fault may need reset_gpu()).
  virtual bool uses_gpu() const = 0;
  /// Allocates for this geometry (again only when it changes).
  virtual Status prepare(const FrameGeometry& g) = 0;
  virtual const FrameGeometry& geometry() const = 0;
  /// Pins host memory frames are read from or written to (the GPU path; others
  /// ignore it). The memory must outlive the processor.
  virtual void pin(const void* data, std::size_t bytes) {
    (void)data;
    (void)bytes;
  }
  /// One frame; appends its stages (name, ms) to *stages.
  virtual Status process(const FrameWork& work, FrameResult* out, std::vector<protocol::StageTiming>* stages) = 0;
  /// Tests: make the next process() fail the way a device fault does (the GPU
  /// path launches a trapping kernel; the host path fails its next frame).
  virtual void inject_fault() = 0;
};

/// What the service asks for: the depth-cue backend and the stereo matcher
/// ("none", "opencv", "reference", "cuda"; "auto" is resolved before).
struct ProcessorChoice {
  Backend backend = Backend::kAuto;
  std::string stereo = "none";
  int max_disparity_px = 128;
};

/// Makes processors of one choice, again after a fault.
struct ProcessorFactory {
  std::function<std::unique_ptr<FrameProcessor>(Status*)> make;
  /// Resets the GPU after a fault left its context unusable (every CUDA object of
  /// the process must be gone). Null where there is no GPU path.
  std::function<Status()> reset_gpu;
  std::string describe;  ///< e.g. "gpu: cuda SGM + cuda depth cues"
};

/// The factory for `choice`, checked cheaply now (unknown matcher, a backend this
/// build lacks, CUDA asked for without a GPU): *status says why it cannot be made.
ProcessorFactory make_processor_factory(const ProcessorChoice& choice, Status* status);

/// "auto" for --stereo: "cuda" where this build has it and a GPU is usable, else
/// "opencv" where built, else "reference". Other names pass through.
std::string resolve_stereo_backend(const std::string& name);

/// The matcher settings of the device for a search range: the library's defaults,
/// and for `opencv` its multi-threaded mode with the left columns matched too
/// (OpencvSgbmParams::three_way, pad_left): the CPU camera path's choice.
stereo::SgmParams device_sgm_params(const std::string& stereo, int max_disparity_px);

/// True if this build has the GPU-resident path (cuda/camera).
bool built_with_gpu_path();

/// The rectification maps of a calibration for frames of width x height with
/// the device's alpha (kDeviceRectifyAlpha); null for an already rectified
/// calibration (its camera model in *camera). kUnavailable in a build without
/// OpenCV for an unrectified one.
Status compute_device_maps(const stereo::StereoCalibration& c,
                           std::shared_ptr<const stereo::RectificationMaps>* maps, CameraModel* camera);

/// The CPU remap of one 8-bit RGB view through maps (x, y) into *out.
Status remap_rgb_cpu(ImageView<const std::uint8_t> in, const ImageF& map_x, const ImageF& map_y, ImageU8* out);

}  // namespace depthcue::device
