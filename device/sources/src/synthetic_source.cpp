// The "synthetic" capture backend: the simulated street scene (device/sim) as a
// FrameSource, paced at its frame rate, with the scene's exact calibration and
// ground-truth disparity.
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <mutex>

#include "depthcue/device/frame_source.h"
#include "depthcue/sim/street_scene.h"

namespace depthcue::device {
namespace {

class SyntheticSource final : public FrameSource {
 public:
  SyntheticSource(const sim::StreetSceneConfig& c, bool still) : scene_(c), still_(still) {}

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
    index_ = 0;
    t0_ = std::chrono::steady_clock::now();
    std::lock_guard<std::mutex> lock(mu_);
    interrupted_ = false;
    return Status::ok();
  }

  void stop() override { started_ = false; }

  void interrupt() override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      interrupted_ = true;
    }
    cv_.notify_all();
  }

  Status next(CapturedFrame& f, std::chrono::milliseconds timeout) override {
    if (!started_) return {StatusCode::kFailedPrecondition, "synthetic source is not started"};
    using namespace std::chrono;
    const auto period = duration_cast<steady_clock::duration>(duration<double>(1.0 / scene_.config().fps));
    const auto now = steady_clock::now();
    // The scene runs on its own clock, like a camera: a late reader misses frames.
    const auto elapsed = static_cast<std::int64_t>((now - t0_) / period);
    if (elapsed > index_ + 1) index_ = elapsed;
    const auto due = t0_ + period * index_;
    {
      std::unique_lock<std::mutex> lock(mu_);
      if (due > now + timeout) {
        cv_.wait_until(lock, now + timeout, [&] { return interrupted_; });
        if (interrupted_) {
          interrupted_ = false;
          return {StatusCode::kAborted, "interrupted"};
        }
        return {StatusCode::kTimeout, "no synthetic frame due yet"};
      }
      cv_.wait_until(lock, due, [&] { return interrupted_; });
      if (interrupted_) {
        interrupted_ = false;
        return {StatusCode::kAborted, "interrupted"};
      }
    }
    f.capture_time_unix_ns = unix_now_ns();
    f.capture_steady_ns = steady_now_ns();
    const auto t = steady_clock::now();
    // Render straight into the caller's buffers (swapped in and out: no copy).
    frame_.left = std::move(f.left);
    frame_.right = std::move(f.right);
    frame_.ground_truth = std::move(f.ground_truth);
    scene_.render(still_ ? 0 : index_, frame_);
    f.left = std::move(frame_.left);
    f.right = std::move(frame_.right);
    f.ground_truth = std::move(frame_.ground_truth);
    f.source_ms = duration<double, std::milli>(steady_clock::now() - t).count();
    f.sequence = static_cast<std::uint64_t>(index_);
    ++index_;
    return Status::ok();
  }

 private:
  sim::StreetScene scene_;
  sim::StereoFrame frame_;
  bool still_;
  bool started_ = false;
  std::int64_t index_ = 0;
  std::chrono::steady_clock::time_point t0_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool interrupted_ = false;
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
