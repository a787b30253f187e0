// The "replay:DIR" capture backend: rectified stereo pairs from disk (the dataset
// folders; device/sim's ReplaySource reads them), paced at --fps, looping over
// the pairs in name order, with their ground truth where the dataset has one.
#include <chrono>
#include <cstdio>

#include "depthcue/capture/frame_source.h"
#include "depthcue/capture/paced_source.h"
#include "depthcue/sim/replay.h"

namespace depthcue::capture {
namespace {

class ReplayFrameSource final : public PacedSource {
 public:
  ReplayFrameSource(std::unique_ptr<sim::ReplaySource> r, double fps)
      : PacedSource("replay", "pair", fps, FramePacer::Lateness::kKeepEvery), replay_(std::move(r)), fps_(fps) {
    // Describe it by its first pair (a mixed folder changes size from pair to pair;
    // the frame loop reconfigures when it does).
    sim::StereoFrame first;
    if (replay_->read(0, first).is_ok()) {
      width_ = first.left.width();
      height_ = first.left.height();
    }
    for (const auto& p : replay_->pairs()) has_gt_ = has_gt_ || !p.ground_truth_path.empty();
  }

  SourceInfo info() const override {
    SourceInfo i;
    i.kind = "replay";
    char buf[512];
    std::snprintf(buf, sizeof buf, "replay of %zu stereo pair%s from %s @ %.3g fps%s", replay_->size(),
                  replay_->size() == 1 ? "" : "s", replay_->dir().c_str(), fps_,
                  has_gt_ ? ", with ground truth" : ", no ground truth");
    i.description = buf;
    i.width = width_;
    i.height = height_;
    i.nominal_fps = fps_;
    i.stereo = true;
    i.ground_truth = has_gt_;
    // Datasets carry no calibration this reader returns: the configuration's camera model applies.
    return i;
  }

 private:
  Status make(std::uint64_t index, CapturedFrame& f) override {
    frame_.left = std::move(f.left);
    frame_.right = std::move(f.right);
    frame_.ground_truth = std::move(f.ground_truth);
    Status s = replay_->read(static_cast<std::int64_t>(index), frame_);
    f.left = std::move(frame_.left);
    f.right = std::move(frame_.right);
    f.ground_truth = std::move(frame_.ground_truth);
    if (!s.is_ok()) return {StatusCode::kUnavailable, "replay: " + s.message()};  // e.g. a file removed meanwhile
    return Status::ok();
  }

  std::unique_ptr<sim::ReplaySource> replay_;
  sim::StereoFrame frame_;
  double fps_;
  int width_ = 0, height_ = 0;
  bool has_gt_ = false;
};

std::unique_ptr<FrameSource> make_replay(const std::string& dir, const SourceOptions& o, Status* st) {
  if (dir.empty()) {
    *st = {StatusCode::kInvalidArgument, "replay needs a folder: --source replay:DIR"};
    return nullptr;
  }
  if (o.unrectified) {
    *st = {StatusCode::kInvalidArgument,
           "replay: unrectified (--unrectified) is a mode of the synthetic source only; replay delivers its "
           "dataset's (rectified) pairs"};
    return nullptr;
  }
  if (!(o.fps > 0 && o.fps <= 1000)) {
    *st = {StatusCode::kInvalidArgument, "replay: --fps " + std::to_string(o.fps) + " is out of range (0, 1000]"};
    return nullptr;
  }
  Status s;
  std::unique_ptr<sim::ReplaySource> r = sim::ReplaySource::open(dir, &s, o.fps);
  if (r) s = r->verify();  // refuse a bad folder now, not at its first bad pair
  if (!s.is_ok()) {
    *st = s;  // the reader names the folder or file
    return nullptr;
  }
  *st = Status::ok();
  return std::make_unique<ReplayFrameSource>(std::move(r), o.fps);
}

}  // namespace

DEPTHCUE_REGISTER_FRAME_SOURCE("replay",
                               "replay:DIR          stereo pairs from a folder (Middlebury, KITTI, plain; --fps)",
                               make_replay);

}  // namespace depthcue::capture
