// depthcue: the V4L2 stereo capture backend (target depthcue_capture_v4l2).
//
// Talks to the kernel's V4L2 API directly: VIDIOC_QUERYCAP, ENUM_FMT, S_FMT, S_PARM,
// REQBUFS + QUERYBUF + mmap streaming, and poll() with a timeout. One side-by-side node
// (both views in one frame, the left view in the left half) or two nodes paired by
// timestamp (depthcue/capture/stereo_pairer.h, shared with Aravis). YUYV and GREY frames are delivered as
// the driver wrote them (bit for bit); MJPEG frames are decoded with libjpeg-turbo.
//
// State machine (every call checks it; a call in the wrong state is
// kFailedPrecondition):
//
//               start()                 next() ... next()
//   Stopped ------------> Streaming ------------------------+
//      ^                      |  camera lost: next() =      |
//      |        stop()        v  kUnavailable               |
//      +------------------- Lost                            |
//      +------------------------------ stop() --------------+
//
// * start() opens the node(s) and starts streaming with the configured settings; it
//   is also how a lost camera is picked up again (stop(), then start() with the same
//   settings until it succeeds). Errors, each naming the node:
//     kNotFound         the node does not exist (or its device is gone)
//     kUnavailable      the node is busy (another process streams from it or holds
//                       its buffers), permission denied, too few buffers
//     kInvalidArgument  not a V4L2 video capture node, no mmap streaming, or it does
//                       not offer the configured format/size (the message names the
//                       format and lists what the node offers)
//   On error every node is closed again (nothing half open).
// * next() waits at most `timeout` for the next stereo frame. kTimeout: none in time.
//   kUnavailable: the camera was lost, because a node reported ENODEV/EIO (unplugged)
//   or a node delivered no frame for loss_timeout; the nodes are closed at once (so
//   the device is free for a reopen) and the state is Lost. kAborted: interrupt().
// * interrupt() wakes a next() waiting in another thread (and makes the next next()
//   return kAborted at once if none is waiting). Thread-safe.
// * stop() stops streaming, unmaps the buffers and closes the nodes.
//
// Timestamps are CLOCK_MONOTONIC nanoseconds (std::chrono::steady_clock on Linux),
// read from the buffer as TimestampSource says; a frame records where its came from.
//
// Thread-safety: thread-bound (one capture thread), except interrupt() and
// statistics(), which are thread-safe.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "depthcue/capture/stereo_pairer.h"
#include "depthcue/capture/v4l2/config.h"
#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::capture::v4l2 {

/// Where a frame's timestamp came from.
enum class TimestampOrigin {
  kBufferMonotonic = 0,  ///< the buffer's, flagged V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC
  kBufferUnflagged = 1,  ///< the buffer's, not flagged monotonic (TimestampSource::kAuto judged it so, or kBuffer)
  kDequeue = 2,          ///< CLOCK_MONOTONIC when the frame was dequeued
};
const char* to_string(TimestampOrigin origin);

/// The pixels of one view.
///   GREY:  1 channel, the driver's bytes.
///   YUYV:  2 channels per pixel, the driver's bytes in order (Y0 U0 Y1 V0 ...):
///          pixel x has Y at channel 0 and U (x even) or V (x odd) at channel 1.
///   MJPEG: the decoded JPEG, 3 channels RGB (or 1 grey, V4l2Config::mjpeg_channels).
struct V4l2View {
  ImageU8 image;
  std::int64_t timestamp_ns = 0;   ///< CLOCK_MONOTONIC
  TimestampOrigin timestamp_origin = TimestampOrigin::kDequeue;
  std::uint32_t driver_sequence = 0;  ///< v4l2_buffer.sequence of the node
  /// Frames of this node since start(), from 0, including the frames the driver
  /// skipped by its sequence numbers (where it numbers them: a gap = frames lost).
  std::uint64_t frame_number = 0;
};

struct V4l2StereoFrame {
  V4l2View left, right;
  PixelFormat format = PixelFormat::kYuyv;  ///< as configured (MJPEG: the views are decoded)
  std::uint64_t index = 0;  ///< 0, 1, 2 ... pairs delivered since construction
  std::int64_t skew_ns() const { return left.timestamp_ns - right.timestamp_ns; }
};

/// One node's share of the counters below.
struct V4l2NodeCounters {
  std::uint64_t dequeued = 0;       ///< buffers dequeued
  std::uint64_t sequence_gaps = 0;  ///< frames the driver skipped by its sequence numbers
  std::uint64_t driver_errors = 0;  ///< V4L2_BUF_FLAG_ERROR
  std::uint64_t short_frames = 0;
  std::uint64_t decode_errors = 0;
};

/// Frames a driver skipped between two buffers of one node by their v4l2_buffer.sequence
/// numbers (32 bits, compared modulo 2^32 so that the wrap is a step like any other):
/// a forward step of d > 1 is d - 1 skipped frames. A repeated number, a step back, or a
/// jump of 2^16 or more (a driver that restarted its count, or one that does not number
/// its frames, e.g. v4l2loopback fed by QBUF) counts none.
constexpr std::uint32_t skipped_frames(std::uint32_t previous, std::uint32_t current) {
  const std::uint32_t d = current - previous;
  return d > 1u && d < (1u << 16) ? d - 1u : 0u;
}

/// Counters since construction (they survive stop()/start(): monotonic).
struct V4l2Statistics {
  std::uint64_t frames_left = 0;      ///< frames dequeued from the left (or side-by-side) node
  std::uint64_t frames_right = 0;     ///< frames dequeued from the right node
  std::uint64_t pairs = 0;            ///< stereo frames delivered by next()
  std::uint64_t unpaired_left = 0;    ///< left frames dropped without a right partner
  std::uint64_t unpaired_right = 0;
  std::uint64_t out_of_order = 0;     ///< frames whose timestamp went backwards (dropped)
  std::int64_t max_abs_skew_ns = 0;   ///< the largest |t_left - t_right| of a delivered pair
  std::uint64_t sequence_gaps = 0;    ///< frames the driver skipped (forward jumps in v4l2_buffer.sequence;
                                      ///< a driver whose numbers do not increase adds none)
  std::uint64_t driver_errors = 0;    ///< buffers flagged V4L2_BUF_FLAG_ERROR (dropped)
  std::uint64_t short_frames = 0;     ///< YUYV/GREY buffers with fewer bytes than a frame (dropped)
  std::uint64_t decode_errors = 0;    ///< MJPEG frames that did not decode to the set size (dropped)
  std::uint64_t timeouts = 0;         ///< next() calls that ended in kTimeout
  std::uint64_t losses = 0;           ///< times the camera was lost
  std::uint64_t recoveries = 0;       ///< start() successes after a loss
  std::string last_loss;              ///< why it was last lost ("" = never)
  std::string last_drop;              ///< why the last frame was dropped (error, short, decode; "" = none)
  V4l2NodeCounters node[2];           ///< per node: [0] left (or side by side), [1] right
};

/// What the driver settled on, after start().
struct V4l2NodeInfo {
  std::string path, driver, card, bus_info;
  std::uint32_t fourcc = 0;
  int width = 0, height = 0;       ///< of the node's frames (2 x view width side by side)
  std::uint32_t bytes_per_line = 0, size_image = 0;
  double fps = 0;                  ///< from VIDIOC_G_PARM; 0 = the driver does not say
  bool fps_settable = false;       ///< V4L2_CAP_TIMEPERFRAME
  int buffers = 0;                 ///< granted by VIDIOC_REQBUFS
  std::uint32_t timestamp_flags = 0;  ///< V4L2_BUF_FLAG_TIMESTAMP_* of the first frame
};

class V4l2Node;

class V4l2StereoCapture {
 public:
  enum class State { kStopped, kStreaming, kLost };

  /// Throws Error(kInvalidArgument) if validate(config) fails, Error(kInternal) if no
  /// eventfd can be made. Opens nothing.
  explicit V4l2StereoCapture(V4l2Config config);
  ~V4l2StereoCapture();
  V4l2StereoCapture(const V4l2StereoCapture&) = delete;
  V4l2StereoCapture& operator=(const V4l2StereoCapture&) = delete;

  Status start();
  /// Fills `frame`, reusing its images' memory across calls.
  Status next(V4l2StereoFrame& frame, std::chrono::milliseconds timeout);
  void interrupt();
  void stop();

  State state() const { return state_; }
  const V4l2Config& config() const { return config_; }
  /// The left (or side-by-side) node [0] and the right node [1]; valid after start().
  std::vector<V4l2NodeInfo> nodes() const;
  V4l2Statistics statistics() const;

 private:
  struct Slot;
  Status open_nodes();
  void close_nodes();
  Status lose(const std::string& reason);
  Status drain(int node, bool* got_pair, V4l2StereoFrame& frame);
  Status deliver_side_by_side(const std::uint8_t* data, std::uint32_t bytes, std::int64_t ns, TimestampOrigin origin,
                              std::uint32_t sequence, V4l2StereoFrame& frame, bool* ok);
  bool convert_into(const std::uint8_t* data, std::uint32_t bytes, ImageU8* out, int node);
  void recycle_dropped();
  void update_pairing_stats();

  V4l2Config config_;
  State state_ = State::kStopped;
  std::unique_ptr<V4l2Node> node_[2];
  int event_fd_ = -1;
  bool was_lost_ = false;
  std::chrono::steady_clock::time_point last_frame_[2];
  bool have_seq_[2] = {false, false};
  std::uint32_t last_seq_[2] = {0, 0};
  std::uint64_t frame_no_[2] = {0, 0};

  StereoPairer pairer_;
  std::vector<Slot> slots_[2];   ///< frames waiting for a partner, by pairer id
  std::vector<int> free_[2];     ///< free slot indices
  std::vector<StereoPairer::Pair> pairs_;
  std::vector<StereoPairer::Dropped> dropped_;
  ImageU8 decoded_;              ///< side by side MJPEG: the whole frame
  struct Decoder;
  std::unique_ptr<Decoder> decoder_;
  std::uint64_t next_index_ = 0;

  mutable std::mutex stats_mu_;
  V4l2Statistics stats_;
};

}  // namespace depthcue::capture::v4l2
