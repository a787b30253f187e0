// depthcue: the V4L2 backend behind the device service's FrameSource interface
// (depthcue/capture/frame_source.h), registered as "v4l2" (`--source v4l2:ARGUMENT`,
// ARGUMENT as parse_v4l2_argument() reads it; width, height and fps default to the
// service's --width, --height, --fps).
//
// Frames are converted to the 8-bit RGB that CapturedFrame carries: YUYV by BT.601
// limited range (pixel_conversion.h), GREY replicated, MJPEG decoded. Timestamps: the
// left view's CLOCK_MONOTONIC timestamp is capture_steady_ns; capture_time_unix_ns is
// the same instant on the system clock. `sequence` is the left view's frame_number
// (its node's frames since start(), with the frames the driver skipped), so a gap means
// frames the driver or the pairing dropped. Camera loss is next() == kUnavailable; the service's stop() + start()
// reopens the nodes with the same settings.
//
// Thread-safety: as FrameSource (thread-bound; interrupt(), info() and statistics()
// from any thread).
#pragma once

#include <memory>

#include "depthcue/capture/v4l2/stereo_capture.h"
#include "depthcue/capture/frame_source.h"

namespace depthcue::capture::v4l2 {

class V4l2FrameSource final : public capture::FrameSource {
 public:
  /// Throws Error(kInvalidArgument) on an invalid config.
  explicit V4l2FrameSource(V4l2Config config);
  capture::SourceInfo info() const override;
  Status start() override;
  Status next(capture::CapturedFrame& frame, std::chrono::milliseconds timeout) override;
  void interrupt() override;
  void stop() override;

  V4l2Statistics statistics() const { return capture_.statistics(); }
  /// The counters as the service reports them: one stream per node (role "camera"
  /// for a side-by-side node, else "left" and "right"), named by its path.
  bool statistics(capture::CaptureStatistics* out) const override;
  const V4l2StereoCapture& capture() const { return capture_; }

 private:
  V4l2StereoCapture capture_;
  V4l2StereoFrame raw_;
};

/// The factory registered as "v4l2" (exposed for tests).
std::unique_ptr<capture::FrameSource> make_v4l2_frame_source(const std::string& argument,
                                                            const capture::SourceOptions& options, Status* status);

}  // namespace depthcue::capture::v4l2
