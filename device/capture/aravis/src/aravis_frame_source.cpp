// The "aravis" capture backend of the device service: AravisStereoSource behind
// depthcue::device::FrameSource (device/capture/include/depthcue/device/frame_source.h).
//
//   depthcued --source aravis:camera=ID[,key=value...]
//   depthcued --source aravis:left=ID,right=ID[,key=value...]
//
// The keys are parse_aravis_config()'s (docs/CAPTURE.md, "Aravis"). As for
// V4L2, the service's --width, --height (of one view) and --fps are the
// defaults and the keys override them; width=0, height=0 or fps=0 keep the
// camera's own.
//
// Mapping onto the FrameSource contract: a loss (AravisStereoSource went Lost)
// is answered once with kUnavailable, so that the service reports "camera lost"
// and runs its stop()/start() cycle; start() answers kUnavailable while the
// camera is absent or held by another client, which the service retries with
// its backoff. That cycle is the reconnection here: the source's own
// (AravisConfig::reconnect) is turned off, so that the two never race for the
// camera and stop() never waits for a reconnection attempt.
#include <chrono>
#include <memory>
#include <string>

#include "depthcue/capture/aravis/aravis_source.h"
#include "depthcue/capture/aravis/config.h"
#include "depthcue/device/frame_source.h"

namespace depthcue::device {
namespace {

class AravisFrameSource final : public FrameSource {
 public:
  explicit AravisFrameSource(std::unique_ptr<capture::AravisStereoSource> s) : source_(std::move(s)) {}

  SourceInfo info() const override {
    SourceInfo i;
    i.kind = "aravis";
    const std::string d = source_->description();
    const auto& c = source_->config();
    i.description = d.empty() ? capture::describe(c) : d;
    i.width = source_->width() > 0 ? source_->width() : c.width_px;
    i.height = source_->height() > 0 ? source_->height() : c.height_px;
    i.nominal_fps = source_->frame_rate_hz() > 0 ? source_->frame_rate_hz() : c.frame_rate_hz;
    i.stereo = true;
    i.ground_truth = false;
    i.is_test = false;
    return i;
  }

  Status start() override {
    Status st = source_->start();
    if (!st && st.code() == StatusCode::kNotFound) return {StatusCode::kUnavailable, st.message()};
    if (st) reported_losses_ = source_->losses();
    return st;
  }

  Status next(CapturedFrame& frame, std::chrono::milliseconds timeout) override {
    const std::uint64_t losses = source_->losses();
    if (losses != reported_losses_) {
      reported_losses_ = losses;
      return {StatusCode::kUnavailable, source_->statistics().last_loss_reason};  // the service says "camera lost"
    }
    Status st = source_->next_frame(&capture_, timeout);
    if (!st) {
      if (st.code() == StatusCode::kUnavailable) {  // a loss counted above, or one just now
        reported_losses_ = source_->losses();
        return {StatusCode::kUnavailable, source_->statistics().last_loss_reason};
      }
      return st;
    }
    std::swap(frame.left, capture_.left);
    std::swap(frame.right, capture_.right);
    frame.ground_truth.resize(0, 0, 1);
    frame.sequence = capture_.sequence;
    frame.capture_steady_ns = capture_.capture_mono_ns;  // steady_clock is CLOCK_MONOTONIC
    frame.capture_time_unix_ns = capture_.capture_mono_ns + (unix_now_ns() - steady_now_ns());
    frame.source_ms = capture_.convert_ms;
    return Status::ok();
  }

  void interrupt() override { source_->interrupt(); }
  void stop() override { source_->stop(); }

 private:
  std::unique_ptr<capture::AravisStereoSource> source_;
  capture::StereoCapture capture_;
  std::uint64_t reported_losses_ = 0;
};

std::unique_ptr<FrameSource> make_aravis(const std::string& arg, const SourceOptions& options, Status* status) {
  capture::AravisConfig defaults;
  defaults.width_px = options.width;
  defaults.height_px = options.height;
  defaults.frame_rate_hz = options.fps;
  capture::AravisConfig config;
  *status = capture::parse_aravis_config(arg, defaults, &config);
  if (!status->is_ok()) return nullptr;
  config.reconnect = false;  // the service's stop()/start() cycle reconnects
  std::unique_ptr<capture::AravisStereoSource> source;
  *status = capture::AravisStereoSource::create(config, &source);
  if (!status->is_ok()) return nullptr;
  return std::make_unique<AravisFrameSource>(std::move(source));
}

}  // namespace

DEPTHCUE_REGISTER_FRAME_SOURCE("aravis",
                               "aravis:camera=ID[,k=v]|left=ID,right=ID[,k=v]  GigE Vision / USB3 Vision camera(s) "
                               "through Aravis (docs/CAPTURE.md)",
                               make_aravis);

}  // namespace depthcue::device
