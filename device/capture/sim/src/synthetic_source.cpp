// The "synthetic" capture backend: the simulated street scene (device/sim) as a
// FrameSource, paced at its frame rate, with the scene's exact calibration and
// ground-truth disparity.
//
// With SourceOptions::unrectified (a build with OpenCV): the raw pair of an
// unrectified rig (sim::UnrectifiedStreetScene: lens distortion, a relative
// rotation, offset principal points), the calibration that undoes it written to
// SourceOptions::calibration_out (or a file in $TMPDIR named after the process),
// and the ground truth on the rectified left grid of that calibration at
// kDeviceRectifyAlpha (docs/SIMULATION.md, "Unrectified mode").
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "depthcue/capture/frame_source.h"
#include "depthcue/capture/paced_source.h"
#include "depthcue/sim/street_scene.h"
#if DEPTHCUE_SOURCES_WITH_UNRECTIFIED
#include "depthcue/sim/calibration_board.h"
#include "depthcue/sim/unrectified_scene.h"
#endif

namespace depthcue::capture {
namespace {

class SyntheticSource final : public PacedSource {
 public:
  SyntheticSource(const sim::StreetSceneConfig& c, bool still)
      : PacedSource("synthetic", "synthetic frame", c.fps, FramePacer::Lateness::kSkipMissed),
        scene_(std::make_unique<sim::StreetScene>(c)), still_(still) {}
#if DEPTHCUE_SOURCES_WITH_UNRECTIFIED
  /// The unrectified mode; writes the calibration to `calibration_path` (throws
  /// Error naming the path when it cannot). `remove_file`: delete it with the source.
  SyntheticSource(const sim::StreetSceneConfig& c, bool still, const std::string& calibration_path,
                  bool remove_file, bool board)
      : PacedSource("synthetic", "synthetic frame", c.fps, FramePacer::Lateness::kSkipMissed),
        raw_(std::make_unique<sim::UnrectifiedStreetScene>(c, raw_rig())), still_(still) {
    if (Status s = raw_->write_calibration(calibration_path); !s)
      throw Error(s.code(), "calibration_out: cannot write the calibration: " + s.message());
    calibration_file_ = calibration_path;
    remove_file_ = remove_file;
    if (board) board_poses_ = sim::calibration_poses(*raw_, board_, board_sequence_.poses);
  }
#endif
  ~SyntheticSource() override {
    if (prepare_.joinable()) prepare_.join();
    if (remove_file_) std::remove(calibration_file_.c_str());
  }

  /// The static street (a full ray cast of both views, the longest part of a first
  /// frame: docs/BENCHMARKS.md) is rendered on a thread of its own from here on, so
  /// that it overlaps the service's start instead of delaying the first picture;
  /// the first render waits for it (prepare() is thread-safe and idempotent).
  void prepare_in_background() {
    prepare_ = std::thread([this] {
#if DEPTHCUE_SOURCES_WITH_UNRECTIFIED
      if (raw_) {
        raw_->prepare();
        return;
      }
#endif
      scene_->prepare();
    });
  }

  SourceInfo info() const override {
    const sim::StreetSceneConfig& c = config();
    SourceInfo i;
    i.kind = "synthetic";
    char buf[200];
    std::snprintf(buf, sizeof buf, "synthetic street scene %dx%d @ %.3g fps, seed %llu%s%s%s", c.width, c.height,
                  c.fps, static_cast<unsigned long long>(c.seed), still_ ? ", still" : "",
                  c.box.enabled ? ", pushed box" : "",
                  unrectified() ? (has_board() ? ", unrectified (raw pair: distortion, rotation, offset), with a "
                                                 "calibration chessboard"
                                               : ", unrectified (raw pair: distortion, rotation, offset)")
                                : "");
    i.description = buf;
    i.width = c.width;
    i.height = c.height;
    i.nominal_fps = c.fps;
    i.stereo = true;
    i.ground_truth = true;
#if DEPTHCUE_SOURCES_WITH_UNRECTIFIED
    if (raw_) {
      i.rectified = false;
      i.calibration_file = calibration_file_;
      i.calibration = raw_->camera_model();  // the rectified pair's
      return i;
    }
#endif
    CameraModel cam;
    cam.focal_length_px = scene_->focal_length_px();
    cam.baseline_m = c.baseline_m;
    cam.calibrated = true;
    i.calibration = cam;
    return i;
  }

 private:
  Status make(std::uint64_t index, CapturedFrame& f) override {
    const std::int64_t scene_index = still_ ? 0 : static_cast<std::int64_t>(index);
    // Render straight into the caller's buffers (swapped in and out: no copy).
#if DEPTHCUE_SOURCES_WITH_UNRECTIFIED
    if (raw_) {
      raw_frame_.left = std::move(f.left);
      raw_frame_.right = std::move(f.right);
      raw_frame_.ground_truth = std::move(f.ground_truth);
      raw_->render(scene_index, raw_frame_);
      if (has_board()) {
        // The board moves on whether or not the street does (--still freezes the street only).
        sim::BoardPose pose;
        double blur = 0;
        bool held = false;
        sim::board_in_frame(board_sequence_, board_poses_, static_cast<std::int64_t>(index), &pose, &blur, &held);
        (void)sim::draw_calibration_board(*raw_, board_, pose, blur, &raw_frame_);
      }
      f.left = std::move(raw_frame_.left);
      f.right = std::move(raw_frame_.right);
      f.ground_truth = std::move(raw_frame_.ground_truth);
    } else
#endif
    {
      frame_.left = std::move(f.left);
      frame_.right = std::move(f.right);
      frame_.ground_truth = std::move(f.ground_truth);
      scene_->render(scene_index, frame_);
      f.left = std::move(frame_.left);
      f.right = std::move(frame_.right);
      f.ground_truth = std::move(frame_.ground_truth);
    }
    return Status::ok();
  }

#if DEPTHCUE_SOURCES_WITH_UNRECTIFIED
  static sim::RawRigConfig raw_rig() {
    sim::RawRigConfig r;
    r.rectify_alpha = kDeviceRectifyAlpha;
    return r;
  }
  bool unrectified() const { return raw_ != nullptr; }
  bool has_board() const { return !board_poses_.empty(); }
  const sim::StreetSceneConfig& config() const { return raw_ ? raw_->config() : scene_->config(); }
  std::unique_ptr<sim::UnrectifiedStreetScene> raw_;
  sim::UnrectifiedFrame raw_frame_;
  sim::ChessboardConfig board_;
  sim::BoardSequence board_sequence_;
  std::vector<sim::BoardPose> board_poses_;  // empty: no board
#else
  bool unrectified() const { return false; }
  bool has_board() const { return false; }
  const sim::StreetSceneConfig& config() const { return scene_->config(); }
#endif
  std::unique_ptr<sim::StreetScene> scene_;
  sim::StereoFrame frame_;
  bool still_;
  std::thread prepare_;
  std::string calibration_file_;
  bool remove_file_ = false;
};

#if DEPTHCUE_SOURCES_WITH_UNRECTIFIED
// The default calibration file: $TMPDIR (or /tmp), named after the process id and
// the number of unrectified sources this process made (tests make several).
std::string default_calibration_path() {
  static std::atomic<int> count{0};
  const char* t = std::getenv("TMPDIR");
  return std::string(t && *t ? t : "/tmp") + "/depthcue-synthetic-calibration-" + std::to_string(::getpid()) + "-" +
         std::to_string(++count) + ".yml";
}
#endif

std::unique_ptr<FrameSource> make_synthetic(const std::string& arg, const SourceOptions& o, Status* st) {
  if (!arg.empty()) {
    *st = {StatusCode::kInvalidArgument,
           "synthetic takes no argument (got '" + arg + "'; use --size, --fps, --seed)"};
    return nullptr;
  }
#if !DEPTHCUE_SOURCES_WITH_UNRECTIFIED
  if (o.unrectified) {
    *st = {StatusCode::kUnavailable,
           "synthetic source: unrectified (--unrectified) needs OpenCV (depthcue_stereo_cv), which this build "
           "does not have"};
    return nullptr;
  }
#endif
  if (o.calibration_board && !o.unrectified) {
    *st = {StatusCode::kInvalidArgument,
           "synthetic source: calibration_board needs the unrectified mode (unrectified = true): a calibration "
           "is made from the raw pair"};
    return nullptr;
  }
  if (!o.unrectified && !o.calibration_out.empty()) {
    *st = {StatusCode::kInvalidArgument,
           "synthetic source: calibration_out is only written in the unrectified mode (unrectified = true)"};
    return nullptr;
  }
  sim::StreetSceneConfig c;
  c.width = o.width;
  c.height = o.height;
  c.fps = o.fps;
  c.seed = o.seed;
  c.box.enabled = o.pushed_box;
  if (Status v = sim::validate(c); !v.is_ok()) {
    *st = {v.code(), "synthetic source: " + v.message()};
    return nullptr;
  }
  try {
    std::unique_ptr<SyntheticSource> s;
#if DEPTHCUE_SOURCES_WITH_UNRECTIFIED
    if (o.unrectified) {
      const bool temp = o.calibration_out.empty();
      s = std::make_unique<SyntheticSource>(c, o.still, temp ? default_calibration_path() : o.calibration_out, temp,
                                            o.calibration_board);
    }
#endif
    if (!s) s = std::make_unique<SyntheticSource>(c, o.still);
    s->prepare_in_background();
    *st = Status::ok();
    return s;
  } catch (const Error& e) {
    *st = {e.code(), std::string("synthetic source: ") + e.what()};
    return nullptr;
  }
}

}  // namespace

DEPTHCUE_REGISTER_FRAME_SOURCE("synthetic",
                               "synthetic           the simulated street scene (--size, --fps, --seed, --still, "
                               "--unrectified, --pushed-box, --calibration-board)",
                               make_synthetic);

}  // namespace depthcue::capture
