// depthcue: the device's frame loop: capture -> (stereo) -> depth cues -> encode
// -> every subscriber (docs/DEVICE.md, "Frame loop").
//
// Two threads and one hand-over between them:
//   capture thread    source.next() into a pool of three frame buffers; hands
//                     each frame to processing through a queue of depth 1 with
//                     the latest-frame-wins policy: when processing is busy the
//                     waiting frame is replaced and counted
//                     (frames_dropped_before_processing). The device runs at its
//                     own pace and never queues up latency.
//                     It also watches the camera: an error from next(), or no
//                     frame for `lost_after`, is "camera lost" (event, streams
//                     stalled); it then restarts the source with backoff (0.1 s
//                     doubling to 2 s) until a frame arrives: "camera back".
//   processing thread takes the current configuration snapshot once per frame
//                     (so a change is swapped in between frames), gets the
//                     disparity (stereo matcher, or the source's ground truth,
//                     or none), runs the depth-cue pipeline, encodes each output
//                     some subscription wants, once, and publishes it.
//
// Thread-safety: start()/stop() from one controlling thread; the rest is internal.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "depthcue/device/config_store.h"
#include "depthcue/device/frame_source.h"
#include "depthcue/device/statistics.h"
#include "depthcue/device/stream_hub.h"
#include "depthcue/pipeline.h"
#include "depthcue/protocol/bounded_queue.h"

namespace depthcue::device {

/// The stereo step: disparity of the left view from a rectified pair.
/// Thread-bound (the processing thread).
class StereoStep {
 public:
  virtual ~StereoStep() = default;
  virtual const char* name() const = 0;
  /// Writes the left-view disparity in px (< 0 = missing) into `disparity`.
  virtual Status compute(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right,
                         const protocol::StereoSettings& settings, ImageF& disparity) = 0;
};

/// A depthcue_stereo backend ("opencv", "reference", "cuda") as a StereoStep;
/// null for "none" (status ok), or null with *status when it cannot be made
/// (unknown name, a backend this build or machine lacks).
std::unique_ptr<StereoStep> make_stereo_step(const std::string& backend, int max_disparity_px, Status* status);
/// True if this build contains sdk/stereo.
bool built_with_stereo();

struct FrameLoopOptions {
  std::chrono::milliseconds lost_after{2000};  ///< no frame for this long = camera lost
  std::chrono::milliseconds max_backoff{2000};
};

class FrameLoop {
 public:
  using EventSink = std::function<void(protocol::Event)>;
  /// `stereo` may be null (no matcher in this build).
  FrameLoop(std::unique_ptr<FrameSource> source, std::unique_ptr<DepthCuePipeline> pipeline,
            std::unique_ptr<StereoStep> stereo, ConfigStore& config, StreamHub& hub,
            StatisticsCollector& stats, EventSink events, FrameLoopOptions options = {});
  ~FrameLoop();

  /// Starts both threads. A source that does not start is retried in the
  /// background (the service still serves control requests); the returned status
  /// says whether the first start worked.
  Status start();
  /// Stops both threads and the source; returns when they are gone.
  void stop();

  const SourceInfo& source_info() const { return info_; }
  bool has_stereo() const { return stereo_ != nullptr; }
  bool camera_connected() const { return connected_.load(); }

 private:
  void capture_main();
  void process_main();
  void process_one(CapturedFrame& f);
  bool restart_source(std::chrono::milliseconds* backoff);
  void emit(protocol::Event e);

  std::unique_ptr<FrameSource> source_;
  std::unique_ptr<DepthCuePipeline> pipeline_;
  std::unique_ptr<StereoStep> stereo_;
  ConfigStore& config_;
  StreamHub& hub_;
  StatisticsCollector& stats_;
  EventSink events_;
  FrameLoopOptions options_;
  SourceInfo info_;

  protocol::BoundedQueue<std::unique_ptr<CapturedFrame>> ready_{1, protocol::OverflowPolicy::kDropOldest};
  protocol::BoundedQueue<std::unique_ptr<CapturedFrame>> free_{4, protocol::OverflowPolicy::kDropOldest};
  std::thread capture_thread_, process_thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> connected_{false};
  bool first_start_ok_ = false;

  // Processing-thread state (buffers reused across frames).
  int configured_w_ = 0, configured_h_ = 0;
  ImageU8 enhanced_;
  ImageF refined_;
  ImageF matched_;
  ImageF no_disparity_;
  std::uint64_t output_sequence_ = 0;
  std::string last_disparity_note_;
  struct Encoders;
  std::unique_ptr<Encoders> encoders_;
};

}  // namespace depthcue::device
