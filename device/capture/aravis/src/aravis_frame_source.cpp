// The "aravis" capture backend of the device service: AravisStereoSource behind
// depthcue::capture::FrameSource (device/capture/include/depthcue/capture/frame_source.h).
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
//
// Statistics: AravisStereoSource counts from each start(); the service's
// stop()/start() cycle would reset them at every camera loss. This adapter adds
// every finished run's counters to a base at stop(), so that statistics() is
// monotonic over the FrameSource's life (a lost and returned camera keeps
// counting up), and reads the running source's on top while it streams.
#include <algorithm>
#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "depthcue/capture/aravis/aravis_source.h"
#include "depthcue/capture/aravis/config.h"
#include "depthcue/capture/frame_source.h"

namespace depthcue::capture {
namespace {

// a += b, counter by counter (camera by camera, by index: the layout is fixed).
void add(CaptureStatistics* a, const CaptureStatistics& b) {
  if (a->streams.size() < b.streams.size()) a->streams.resize(b.streams.size());
  for (std::size_t i = 0; i < b.streams.size(); ++i) {
    CaptureStreamStatistics& x = a->streams[i];
    const CaptureStreamStatistics& y = b.streams[i];
    x.role = y.role;
    if (!y.name.empty()) x.name = y.name;
    x.frames_received += y.frames_received;
    x.frames_failed += y.frames_failed;
    x.frames_missing += y.frames_missing;
    x.frames_underrun += y.frames_underrun;
    x.frames_rejected += y.frames_rejected;
    x.frames_unpaired += y.frames_unpaired;
    x.packets_missing += y.packets_missing;
    x.packets_resent += y.packets_resent;
    x.resend_requests += y.resend_requests;
  }
  a->pairs += b.pairs;
  a->unpaired_left += b.unpaired_left;
  a->unpaired_right += b.unpaired_right;
  a->out_of_order += b.out_of_order;
  a->max_pair_skew_us = std::max(a->max_pair_skew_us, b.max_pair_skew_us);
}

CaptureStatistics to_capture_statistics(const capture::AravisStatistics& a, bool pair) {
  CaptureStatistics s;
  for (const auto& c : a.cameras) {
    CaptureStreamStatistics st;
    st.role = c.role;
    st.name = c.device_id.empty() ? c.selector : c.device_id;
    st.frames_received = c.frames_completed;
    st.frames_failed = c.frames_failed;
    st.frames_missing = c.frame_ids_missing;
    st.frames_underrun = c.frames_underrun;
    st.frames_rejected = c.frames_rejected;
    st.frames_unpaired = c.frames_unpaired;
    st.packets_missing = c.packets_missing;
    st.packets_resent = c.packets_resent;
    st.resend_requests = c.resend_requests;
    s.streams.push_back(std::move(st));
  }
  s.pairs = a.frames_formed;
  if (pair && a.cameras.size() == 2) {
    s.unpaired_left = a.cameras[0].frames_unpaired;
    s.unpaired_right = a.cameras[1].frames_unpaired;
    s.max_pair_skew_us = a.max_pair_skew_us;
  }
  return s;
}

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
    if (st) {
      reported_losses_ = source_->losses();
      std::lock_guard<std::mutex> lock(stats_mu_);
      live_ = true;
    }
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
  void stop() override {
    source_->stop();  // its statistics now hold this run's final counts, until the next start()
    std::lock_guard<std::mutex> lock(stats_mu_);
    if (live_) add(&base_, to_capture_statistics(source_->statistics(), pair()));
    live_ = false;
  }

  bool statistics(CaptureStatistics* out) const override {
    std::lock_guard<std::mutex> lock(stats_mu_);
    CaptureStatistics s = base_;
    if (live_) add(&s, to_capture_statistics(source_->statistics(), pair()));
    if (s.streams.empty()) {  // never streamed: name the configured cameras
      const auto& c = source_->config();
      if (pair()) {
        s.streams.push_back({});
        s.streams.back().role = "left";
        s.streams.back().name = c.left;
        s.streams.push_back({});
        s.streams.back().role = "right";
        s.streams.back().name = c.right;
      } else {
        s.streams.push_back({});
        s.streams.back().role = "camera";
        s.streams.back().name = c.camera;
      }
    }
    *out = std::move(s);
    return true;
  }

 private:
  bool pair() const { return source_->config().layout == capture::AravisLayout::kPair; }

  std::unique_ptr<capture::AravisStereoSource> source_;
  capture::AravisStereoFrame capture_;
  std::uint64_t reported_losses_ = 0;
  mutable std::mutex stats_mu_;
  CaptureStatistics base_;  ///< the runs that ended (stop())
  bool live_ = false;       ///< a run is under way: add the source's own counters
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
  auto source = capture::AravisStereoSource::create(config, status);
  if (!source) return nullptr;
  return std::make_unique<AravisFrameSource>(std::move(source));
}

}  // namespace

DEPTHCUE_REGISTER_FRAME_SOURCE("aravis",
                               "aravis:camera=ID[,k=v]|left=ID,right=ID[,k=v]  GigE Vision / USB3 Vision camera(s) "
                               "through Aravis (docs/CAPTURE.md)",
                               make_aravis);

}  // namespace depthcue::capture
