// The "synthetic" capture backend: the simulated street scene (device/sim) as a
// FrameSource, paced at its frame rate, with the scene's exact calibration and
// ground-truth disparity.
#include <chrono>
#include <cstdio>

#include "depthcue/device/frame_pacer.h"
#include "depthcue/device/frame_source.h"
#include "depthcue/sim/street_scene.h"

namespace depthcue::device {
namespace {

class SyntheticSource final : public FrameSource {
 public:
  SyntheticSource(const sim::StreetSceneConfig& c, bool still)
      : scene_(c), still_(still), pacer_(c.fps, FramePacer::Lateness::kSkipMissed) {}

  SourceInfo info() const override {
    const auto& c = scene_.config();
    SourceInfo i;
    i.kind = "synthetic";
    char buf[200];
    std::snprintf(buf, sizeof buf, "synthetic street scene %dx%d @ %.3g fps, seed %llu%s", c.width, c.height,
                  c.fps, static_cast<unsigned long long>(c.seed), still_ ? ", still" : "");
    i.description = buf;
    i.width = c.width;
    i.height = c.height;
    i.nominal_fps = c.fps;
    i.stereo = true;
    i.ground_truth = true;
    CameraModel cam;
    cam.focal_length_px = scene_.focal_length_px();
    cam.baseline_m = c.baseline_m;
    cam.calibrated = true;
    i.calibration = cam;
    return i;
  }

  Status start() override {
    if (started_) return {StatusCode::kFailedPrecondition, "synthetic source is already started"};
    started_ = true;
    pacer_.start();
    return Status::ok();
  }

  void stop() override { started_ = false; }

  void interrupt() override { pacer_.interrupt(); }

  Status next(CapturedFrame& f, std::chrono::milliseconds timeout) override {
    if (!started_) return {StatusCode::kFailedPrecondition, "synthetic source is not started"};
    using namespace std::chrono;
    std::uint64_t index = 0;
    if (Status w = pacer_.wait(timeout, "synthetic frame", &index); !w) return w;
    f.capture_time_unix_ns = unix_now_ns();
    f.capture_steady_ns = steady_now_ns();
    const auto t = steady_clock::now();
    // Render straight into the caller's buffers (swapped in and out: no copy).
    frame_.left = std::move(f.left);
    frame_.right = std::move(f.right);
    frame_.ground_truth = std::move(f.ground_truth);
    scene_.render(still_ ? 0 : static_cast<std::int64_t>(index), frame_);
    f.left = std::move(frame_.left);
    f.right = std::move(frame_.right);
    f.ground_truth = std::move(frame_.ground_truth);
    f.source_ms = duration<double, std::milli>(steady_clock::now() - t).count();
    f.sequence = index;
    pacer_.advance();
    return Status::ok();
  }

 private:
  sim::StreetScene scene_;
  sim::StereoFrame frame_;
  bool still_;
  bool started_ = false;
  FramePacer pacer_;
};

std::unique_ptr<FrameSource> make_synthetic(const std::string& arg, const SourceOptions& o, Status* st) {
  if (!arg.empty()) {
    *st = {StatusCode::kInvalidArgument,
           "synthetic takes no argument (got '" + arg + "'; use --size, --fps, --seed)"};
    return nullptr;
  }
  sim::StreetSceneConfig c;
  c.width = o.width;
  c.height = o.height;
  c.fps = o.fps;
  c.seed = o.seed;
  if (Status v = sim::validate(c); !v.is_ok()) {
    *st = {v.code(), "synthetic source: " + v.message()};
    return nullptr;
  }
  try {
    auto s = std::make_unique<SyntheticSource>(c, o.still);
    *st = Status::ok();
    return s;
  } catch (const Error& e) {
    *st = {e.code(), std::string("synthetic source: ") + e.what()};
    return nullptr;
  }
}

}  // namespace

DEPTHCUE_REGISTER_FRAME_SOURCE("synthetic",
                               "synthetic           the simulated street scene (--size, --fps, --seed, --still)",
                               make_synthetic);

}  // namespace depthcue::device
