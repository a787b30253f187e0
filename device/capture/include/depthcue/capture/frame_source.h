// depthcue: the capture interface of the device service (docs/DEVICE.md,
// "Capture backends").
//
// A FrameSource delivers stereo captures: the left image, the right image and,
// for simulated sources, the exact disparity of the left view. They are rectified
// unless SourceInfo::rectified says otherwise (then SourceInfo::calibration_file
// holds the calibration that rectifies them). The
// service's capture thread is its only caller (plus interrupt() from any thread).
// Backends: "synthetic" (the street scene), "replay:DIR" (stereo pairs from disk),
// "test-pattern" (a tiny moving pattern, for tests); the next ones are Aravis
// (GigE Vision) and V4L2, which implement this same interface.
//
// State machine (every call checks it and answers kFailedPrecondition when made
// in the wrong state):
//
//      construct            start()              next() ... next()
//   Created ------> Stopped --------> Streaming ---------------------+
//                      ^                  |  next() == kUnavailable   |
//                      |   stop()         v  (camera lost)            |
//                      +----------------- Lost                       |
//                      +------------------------------ stop() -------+
//
//   * start() opens the device and begins streaming. It may fail with
//     kUnavailable (device absent or busy); the service then retries with backoff.
//   * next() waits at most `timeout` for the next frame and fills `frame`,
//     reusing its buffers (a backend never allocates per frame once the sizes are
//     known). kTimeout: no frame in time (the service counts it towards "lost").
//     kUnavailable: the camera went away; the service calls stop(), says
//     "camera lost", and calls start() again until it works ("camera back").
//     kAborted: interrupt() was called.
//   * interrupt() wakes a next() blocked in another thread. Thread-safe.
//   * stop() ends streaming and releases the device (a GigE camera's control
//     privilege, a V4L2 device's buffers) so that another process can take it.
//   * statistics() reports a camera backend's stream and pairing counters
//     (CaptureStatistics); sources without any answer false. Thread-safe; the
//     counters are monotonic over the source's life, across stop()/start() (a
//     camera lost and back keeps counting up).
//
// Ownership: the caller owns CapturedFrame and its buffers; a backend writes into
// them. Zero-copy delivery (a backend lending its DMA buffers) is a later
// extension that keeps this interface: it would add a lend/return pair.
//
// Thread-safety: thread-bound (the capture thread), except interrupt(), info()
// and statistics().
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "depthcue/image.h"
#include "depthcue/params.h"
#include "depthcue/status.h"

namespace depthcue::capture {

/// One stereo capture.
struct CapturedFrame {
  ImageU8 left;          ///< 8-bit sRGB, 3 channels (always present)
  ImageU8 right;         ///< 8-bit sRGB, 3 channels, same size; empty (0 x 0) for a mono source
  ImageF ground_truth;   ///< left-view disparity in px, < 0 = missing; empty when the source has none
  /// The source's frame number, from 0 at start(); a gap means frames the source
  /// itself lost (e.g. the camera dropped them).
  std::uint64_t sequence = 0;
  std::int64_t capture_time_unix_ns = 0;   ///< system clock at exposure (or arrival, if the camera has no clock)
  std::int64_t capture_steady_ns = 0;      ///< the same instant on the steady clock (for latencies)
  double source_ms = 0;  ///< time the backend spent producing it (render, transfer, conversion)
};

/// What a source is; constant between start() and stop().
struct SourceInfo {
  std::string kind;          ///< "synthetic", "replay", "test-pattern", later "aravis", "v4l2"
  std::string description;   ///< one line, e.g. "synthetic street scene 1280x720 @ 30 fps, seed 1"
  int width = 0;             ///< px of the frames it delivers
  int height = 0;
  double nominal_fps = 0;    ///< its pace; 0 = unknown
  bool stereo = true;        ///< delivers right images
  bool ground_truth = false; ///< delivers ground-truth disparity
  bool is_test = false;      ///< a test pattern, not a camera or a scene
  /// The rectified focal length and baseline, when the source knows them (the
  /// simulated scene does; a camera does after calibration). For an unrectified
  /// source: the camera model of the pair that compute_rectification(calibration
  /// file, kDeviceRectifyAlpha) produces.
  std::optional<CameraModel> calibration;
  /// True: the frames are rectified (rows aligned, no distortion). False: raw
  /// frames that need the calibration in calibration_file (the synthetic source's
  /// unrectified mode; later a raw camera); ground_truth is then on the RECTIFIED
  /// left grid of compute_rectification(calibration, kDeviceRectifyAlpha), not on
  /// the raw left image's grid.
  bool rectified = true;
  /// A calibration file the source wrote that undoes its own geometry (OpenCV
  /// YAML, readable by stereo::read_calibration_file); empty when it wrote none.
  std::string calibration_file;
};

/// The free scaling the device rectifies with: OpenCV's alpha 0 (only valid
/// pixels, no black borders). Sources that deliver ground truth for raw frames
/// put it on the grid this alpha gives.
constexpr double kDeviceRectifyAlpha = 0.0;

/// One camera's (or V4L2 node's) stream counters since the source was made.
struct CaptureStreamStatistics {
  std::string role;                    ///< "left", "right", or "camera" (both views in one frame)
  std::string name;                    ///< the camera's id (Aravis) or the node's path (V4L2)
  std::uint64_t frames_received = 0;   ///< Aravis: complete frames; V4L2: buffers dequeued
  std::uint64_t frames_failed = 0;     ///< never delivered: Aravis: incomplete (missing packets, timeout);
                                       ///< V4L2: flagged V4L2_BUF_FLAG_ERROR, short, MJPEG not decodable
  std::uint64_t frames_missing = 0;    ///< never arrived at all: gaps in the frame ids (Aravis, 16-bit wrap
                                       ///< handled) or in the driver's sequence numbers (V4L2)
  std::uint64_t frames_underrun = 0;   ///< Aravis: lost for want of a free buffer
  std::uint64_t frames_rejected = 0;   ///< Aravis: complete but unusable (stale id, not an image, not the configured format or size, short)
  std::uint64_t frames_unpaired = 0;   ///< two cameras: dropped without a partner within the tolerance
  std::uint64_t packets_missing = 0;   ///< GigE Vision: stream packets that never arrived
  std::uint64_t packets_resent = 0;    ///< GigE Vision: packets that arrived after a resend request
  std::uint64_t resend_requests = 0;   ///< GigE Vision: resend requests sent
};

/// A camera backend's counters (FrameSource::statistics()).
struct CaptureStatistics {
  std::vector<CaptureStreamStatistics> streams;  ///< one per camera or node, in order left, right
  std::uint64_t pairs = 0;                       ///< stereo frames formed (paired, or split side by side)
  std::uint64_t unpaired_left = 0;               ///< two cameras: left frames dropped without a partner
  std::uint64_t unpaired_right = 0;
  std::uint64_t out_of_order = 0;                ///< of those, frames whose timestamp went backwards
  double max_pair_skew_us = 0;                   ///< the largest |t_left - t_right| of a pair
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual SourceInfo info() const = 0;
  virtual Status start() = 0;
  virtual Status next(CapturedFrame& frame, std::chrono::milliseconds timeout) = 0;
  virtual void interrupt() = 0;
  virtual void stop() = 0;
  /// Fills `out` and answers true where the backend counts (cameras); false
  /// (out untouched) for the simulated and test sources. Thread-safe.
  virtual bool statistics(CaptureStatistics* out) const {
    (void)out;
    return false;
  }
};

/// The options every backend reads from the service's command line; each uses
/// the ones that apply to it (docs/DEVICE.md lists which).
struct SourceOptions {
  int width = 1280;          ///< px (synthetic, test-pattern)
  int height = 720;
  double fps = 30.0;         ///< pace (synthetic, test-pattern, replay)
  std::uint64_t seed = 1;    ///< scene seed (synthetic)
  bool still = false;        ///< synthetic, test-pattern: freeze the motion (every frame identical)
  /// synthetic: deliver the raw (unrectified) pair of a rig with lens distortion,
  /// a small relative rotation and a vertical offset, and write the calibration
  /// that undoes it (docs/SIMULATION.md). Needs OpenCV; other sources refuse it.
  bool unrectified = false;
  /// synthetic with unrectified: where to write that calibration (OpenCV YAML);
  /// empty = a file in $TMPDIR (or /tmp) named after the process id.
  std::string calibration_out;
  /// synthetic: a box slides into the lower middle of the picture and is pushed
  /// towards the camera (sim::PushedBoxConfig's defaults; docs/SIMULATION.md): the
  /// nearest obstacle of the focus mode nearest's test.
  bool pushed_box = false;
  /// synthetic with unrectified: a 9 x 6 chessboard (40 mm squares) held in front
  /// of the rig, at a new pose every 14 frames (held still for 10, blurred while
  /// it moves for 4: sim::BoardSequence), for a field calibration's views
  /// (docs/FIELD.md). The ground truth does not know the board.
  bool calibration_board = false;
};

/// "KIND" or "KIND:ARGUMENT" (e.g. "replay:/data/kitti2015/training").
struct SourceSpec {
  std::string kind;
  std::string argument;
};
Status parse_source_spec(const std::string& text, SourceSpec* out);

using FrameSourceFactory = std::function<std::unique_ptr<FrameSource>(
    const std::string& argument, const SourceOptions& options, Status* status)>;

/// The backends this build has. A backend registers itself once, at static
/// initialisation (DEPTHCUE_REGISTER_FRAME_SOURCE), so the service picks one by
/// name at run time and a build without it simply does not list it.
///
/// Thread-safety: thread-safe.
class FrameSourceRegistry {
 public:
  static FrameSourceRegistry& instance();
  /// `usage` is one line for --help, e.g. "replay:DIR  stereo pairs from a folder".
  void add(const std::string& kind, const std::string& usage, FrameSourceFactory factory);
  /// Creates the source a spec names. Unknown kinds are kNotFound listing the known ones.
  std::unique_ptr<FrameSource> create(const std::string& spec, const SourceOptions& options,
                                      Status* status) const;
  std::vector<std::string> kinds() const;
  std::vector<std::string> usages() const;

 private:
  FrameSourceRegistry();
  struct Entry {
    std::string kind, usage;
    FrameSourceFactory factory;
  };
  mutable std::mutex mu_;
  std::vector<Entry> entries_;
};

struct FrameSourceRegistrar {
  FrameSourceRegistrar(const char* kind, const char* usage, FrameSourceFactory factory) {
    FrameSourceRegistry::instance().add(kind, usage, std::move(factory));
  }
};

#define DEPTHCUE_FRAME_SOURCE_CAT2(a, b) a##b
#define DEPTHCUE_FRAME_SOURCE_CAT(a, b) DEPTHCUE_FRAME_SOURCE_CAT2(a, b)
/// Registers a backend from its own .cpp file (linked as an object library, so the
/// registration is never dropped by the linker).
#define DEPTHCUE_REGISTER_FRAME_SOURCE(kind, usage, factory)                                  \
  static const ::depthcue::capture::FrameSourceRegistrar DEPTHCUE_FRAME_SOURCE_CAT(            \
      depthcue_frame_source_registrar_, __LINE__)(kind, usage, factory)

/// Helpers for backends: the clocks the frame's timestamps use.
std::int64_t unix_now_ns();
std::int64_t steady_now_ns();

}  // namespace depthcue::capture
