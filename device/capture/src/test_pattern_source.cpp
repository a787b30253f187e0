#include "depthcue/capture/test_pattern_source.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace depthcue::capture {
namespace {

constexpr float kBackgroundDisparity = 6.0f;
constexpr float kBoxDisparity = 24.0f;

// A deterministic texture: value noise on 4x4 cells plus stripes.
std::uint8_t texture(int u, int y, std::uint32_t salt) {
  std::uint32_t h = static_cast<std::uint32_t>(u >> 2) * 0x9E3779B1u ^ static_cast<std::uint32_t>(y >> 2) * 0x85EBCA77u ^ salt;
  h ^= h >> 15;
  h *= 0x2C1B3C6Du;
  h ^= h >> 12;
  const int stripes = ((u + y) / 7) % 2 ? 40 : 0;
  return static_cast<std::uint8_t>(60 + (h & 127) + stripes);
}

}  // namespace

TestPatternSource::TestPatternSource(const TestPatternConfig& c)
    : PacedSource("test-pattern", "test-pattern frame", c.fps > 0 ? c.fps : 1.0, FramePacer::Lateness::kSkipMissed),
      cfg_(c) {
  if (c.width < 16 || c.width > 8192)
    throw Error(StatusCode::kInvalidArgument, "test-pattern width = " + std::to_string(c.width) + " is out of range [16, 8192]");
  if (c.height < 16 || c.height > 8192)
    throw Error(StatusCode::kInvalidArgument, "test-pattern height = " + std::to_string(c.height) + " is out of range [16, 8192]");
  if (!(c.fps > 0 && c.fps <= 1000))
    throw Error(StatusCode::kInvalidArgument, "test-pattern fps = " + std::to_string(c.fps) + " is out of range (0, 1000]");
}

SourceInfo TestPatternSource::info() const {
  SourceInfo i;
  i.kind = "test-pattern";
  char buf[160];
  std::snprintf(buf, sizeof buf, "TEST SOURCE: moving pattern %dx%d @ %.3g fps%s%s", cfg_.width, cfg_.height, cfg_.fps,
                cfg_.still ? ", still" : "", cfg_.hang_after_frames >= 0 ? ", hangs after its first frames" : "");
  i.description = buf;
  i.width = cfg_.width;
  i.height = cfg_.height;
  i.nominal_fps = cfg_.fps;
  i.stereo = true;
  i.ground_truth = true;
  i.is_test = true;
  CameraModel cam;
  cam.focal_length_px = cfg_.focal_length_px;
  cam.baseline_m = cfg_.baseline_m;
  cam.calibrated = true;
  i.calibration = cam;
  return i;
}

void TestPatternSource::interrupted() {
  std::lock_guard<std::mutex> lock(hang_mu_);
  hang_woken_ = true;
  hang_cv_.notify_all();
}

Status TestPatternSource::make(std::uint64_t index, CapturedFrame& f) {
  if (cfg_.hang_after_frames >= 0 && made_ >= cfg_.hang_after_frames) {
    // The injected hang: no timeout, only interrupt() ends it.
    std::unique_lock<std::mutex> lock(hang_mu_);
    hang_cv_.wait(lock, [this] { return hang_woken_; });
    hang_woken_ = false;
    return {StatusCode::kAborted, "test-pattern: interrupted in its injected hang"};
  }
  ++made_;
  const int w = cfg_.width, h = cfg_.height;
  f.left.resize(w, h, 3);
  f.right.resize(w, h, 3);
  f.ground_truth.resize(w, h, 1);
  const int bw = w / 3, by0 = h / 4, by1 = h - h / 4;
  const int travel = w - bw - 1;
  const double phase = cfg_.still ? 0.25 : static_cast<double>(index % 120) / 120.0;
  const int bx = static_cast<int>(travel * (0.5 - 0.5 * std::cos(phase * 2 * 3.14159265358979)));
  const int dbg = static_cast<int>(kBackgroundDisparity), dbox = static_cast<int>(kBoxDisparity);
  for (int y = 0; y < h; ++y) {
    std::uint8_t* l = f.left.row(y);
    std::uint8_t* r = f.right.row(y);
    float* g = f.ground_truth.row(y);
    const bool box_row = y >= by0 && y < by1;
    for (int x = 0; x < w; ++x) {
      // Left view.
      if (box_row && x >= bx && x < bx + bw) {
        const std::uint8_t t = texture(x - bx, y, 0xB0Bu);
        l[3 * x] = static_cast<std::uint8_t>(std::min(255, t + 70));
        l[3 * x + 1] = static_cast<std::uint8_t>(t * 3 / 4);
        l[3 * x + 2] = static_cast<std::uint8_t>(t / 3);
        g[x] = kBoxDisparity;
      } else {
        const std::uint8_t t = texture(x, y, 0xBAC4u);
        l[3 * x] = static_cast<std::uint8_t>(t * 2 / 3);
        l[3 * x + 1] = static_cast<std::uint8_t>(t * 5 / 6);
        l[3 * x + 2] = t;
        g[x] = kBackgroundDisparity;
      }
      // Right view: what the right camera sees at x (left x = right x + d).
      const int ub = x + dbox;
      if (box_row && ub >= bx && ub < bx + bw) {
        const std::uint8_t t = texture(ub - bx, y, 0xB0Bu);
        r[3 * x] = static_cast<std::uint8_t>(std::min(255, t + 70));
        r[3 * x + 1] = static_cast<std::uint8_t>(t * 3 / 4);
        r[3 * x + 2] = static_cast<std::uint8_t>(t / 3);
      } else {
        const std::uint8_t t = texture(x + dbg, y, 0xBAC4u);
        r[3 * x] = static_cast<std::uint8_t>(t * 2 / 3);
        r[3 * x + 1] = static_cast<std::uint8_t>(t * 5 / 6);
        r[3 * x + 2] = t;
      }
    }
  }
  return Status::ok();
}

}  // namespace depthcue::capture
