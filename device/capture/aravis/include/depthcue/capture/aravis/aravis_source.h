// depthcue: the Aravis capture backend: stereo frames from GigE Vision and USB3
// Vision cameras (docs/CAPTURE.md, "Aravis").
//
// AravisStereoSource owns one capture thread that talks to the camera(s): it
// pops finished buffers, pairs left and right frames by timestamp (pair layout)
// or splits side-by-side frames, converts them to 8-bit RGB and hands the newest
// stereo frame over (latest frame wins: a frame the reader did not take in time
// is counted and replaced). In software-trigger mode it also paces the
// triggers. It watches every camera: one that sends no usable frame for
// loss_timeout_ms, or whose heartbeat says it lost control, makes the source
// "lost" (an event, a statistic, next_frame() answers kUnavailable); the thread
// then looks for the camera again every reconnect_interval_ms and, when it
// answers, writes the same settings again and streams on (an event; frames flow
// again) -- no restart of the source or the process.
//
// State machine:
//
//     create        start()                    camera lost
//   --------> Stopped ------> Streaming <-------------------> Lost
//                ^               |          camera back           |
//                |    stop()     v                                |
//                +---------------+---------------- stop() --------+
//
//   start() opens and configures every camera before it returns: kNotFound (no
//   such camera), kUnavailable (cannot be opened, control privilege held by
//   another client after privilege_wait_ms), kInvalidArgument (a setting the
//   camera refuses; the message names the aravis.* field).
//
// Timestamps: every frame carries the camera's own timestamps and the same
// instants on the host's CLOCK_MONOTONIC (DeviceClockMapper), which is also
// std::chrono::steady_clock here.
//
// Thread-safety: next_frame(), interrupt(), state(), statistics() are
// thread-safe; start() and stop() are called from one controlling thread. The
// event handler runs on the capture thread: it must return quickly and must not
// call start() or stop().
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "depthcue/capture/aravis/config.h"
#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::capture {

/// One stereo frame.
struct AravisStereoFrame {
  ImageU8 left;   ///< 8-bit RGB, 3 channels
  ImageU8 right;  ///< 8-bit RGB, 3 channels, the same size
  /// From 0 at start(), counted in camera frames (the left camera's frame ids):
  /// a gap is frames lost on the way (camera, network, no partner, not read in
  /// time). Keeps counting up across a reconnection.
  std::uint64_t sequence = 0;
  /// Capture instant on CLOCK_MONOTONIC, ns: pair: the mean of both views';
  /// side by side: the frame's.
  std::int64_t capture_mono_ns = 0;
  std::int64_t left_mono_ns = 0;   ///< each view's capture instant, CLOCK_MONOTONIC ns
  std::int64_t right_mono_ns = 0;
  std::uint64_t left_device_ns = 0;   ///< the cameras' own timestamps, ns (0 = the camera has no clock)
  std::uint64_t right_device_ns = 0;
  std::uint64_t left_frame_id = 0;    ///< the cameras' frame ids, unwrapped to 64 bits
  std::uint64_t right_frame_id = 0;
  std::int64_t arrival_mono_ns = 0;   ///< when the (later) view's first packet arrived, CLOCK_MONOTONIC ns
  double convert_ms = 0;              ///< time spent converting to RGB
};

enum class AravisState : int { kStopped = 0, kStreaming = 1, kLost = 2 };
const char* to_string(AravisState s);  ///< "stopped", "streaming", "lost"

struct AravisEvent {
  enum class Kind : int { kLost = 0, kBack = 1 };
  Kind kind = Kind::kLost;
  std::string message;          ///< lost: the reason; back: the camera(s)
  std::int64_t time_mono_ns = 0;
};

/// Per camera; counters are summed over every connection since start().
struct AravisCameraStatistics {
  std::string role;        ///< "camera", "left" or "right"
  std::string selector;    ///< as configured
  std::string device_id;   ///< the camera's Aravis id (after the first connection)
  bool connected = false;
  // Aravis's stream counters:
  std::uint64_t frames_completed = 0;  ///< complete frames received
  std::uint64_t frames_failed = 0;     ///< incomplete frames (missing packets, timeout, size mismatch): never delivered
  std::uint64_t frames_underrun = 0;   ///< frames lost for want of a free buffer
  std::uint64_t packets_missing = 0;   ///< GVSP packets that never arrived
  std::uint64_t packets_resent = 0;    ///< GVSP packets that arrived after a resend request
  std::uint64_t resend_requests = 0;   ///< resend requests sent
  // The backend's:
  std::uint64_t frame_ids_missing = 0; ///< frames never received: gaps between complete frames' ids less
                                       ///< the incomplete frames between them (16-bit wrap handled)
  std::uint64_t frames_rejected = 0;   ///< complete but unusable: a repeated or older id, not an image,
                                       ///< not the configured format or size, fewer bytes than its size needs
  std::string last_reject_reason;      ///< why the latest rejected frame was (empty: none yet; kept after a recovery)
  std::uint64_t frame_id_restarts = 0; ///< the camera restarted its frame ids and was followed
  std::uint64_t frames_unpaired = 0;   ///< pair: dropped without a partner within the tolerance
  std::uint64_t triggers = 0;          ///< software triggers sent
  std::uint64_t privilege_retries = 0; ///< control privilege asked for again at open
  std::uint64_t clock_restarts = 0;    ///< device clock jumps (camera reset)
  bool packet_socket_disabled = false; ///< GigE Vision: the packet socket was off
  bool packet_resend = false;          ///< GigE Vision: resend requests on
  int packet_size_bytes = 0;
  int socket_buffer_bytes = 0;         ///< GigE Vision: receive buffer asked of the kernel
};

struct AravisStatistics {
  AravisState state = AravisState::kStopped;
  std::vector<AravisCameraStatistics> cameras;  ///< side by side: one; pair: left, right
  std::uint64_t frames_formed = 0;        ///< stereo frames made (paired or split)
  std::uint64_t frames_delivered = 0;     ///< taken by next_frame()
  std::uint64_t frames_overwritten = 0;   ///< replaced before next_frame() took them (latest wins)
  std::uint64_t losses = 0;               ///< times the source went Lost
  std::uint64_t recoveries = 0;           ///< times it came back
  std::string last_loss_reason;
  double last_recovery_ms = 0;            ///< loss to streaming again, of the latest recovery
  double last_pair_skew_us = 0;           ///< pair: |t_left - t_right| of the latest pair
  double max_pair_skew_us = 0;            ///< pair: the largest since start()
};

/// A camera Aravis can see.
struct AravisCameraInfo {
  std::string id, serial, address, physical_id, vendor, model, protocol;
};
/// Every camera on every interface (GigE Vision discovery takes about 1 s).
std::vector<AravisCameraInfo> list_aravis_cameras();

class AravisStereoSource {
 public:
  /// Validates `config`; nothing is opened. Null and *status kInvalidArgument naming
  /// the field when it is bad.
  static std::unique_ptr<AravisStereoSource> create(const AravisConfig& config, Status* status);
  ~AravisStereoSource();  ///< stop()
  AravisStereoSource(const AravisStereoSource&) = delete;
  AravisStereoSource& operator=(const AravisStereoSource&) = delete;

  /// Called on the capture thread for every loss and every recovery. Set before start().
  void set_event_handler(std::function<void(const AravisEvent&)> handler);

  Status start();
  /// Waits at most `timeout` for a stereo frame not delivered before and moves
  /// it into `out` (swapping buffers: no copy, no allocation once sizes settle).
  /// kTimeout: none yet; kUnavailable: the camera is lost (the message says why;
  /// frames come again once it is back); kAborted: interrupt(); kFailedPrecondition:
  /// not started.
  Status next_frame(AravisStereoFrame* out, std::chrono::milliseconds timeout);
  /// Wakes a next_frame() waiting in another thread (it returns kAborted).
  void interrupt();
  /// Stops streaming and gives every camera's control privilege back (waits up
  /// to 2 s for that; a camera that no longer answers is let go in the
  /// background). While a reconnection attempt is under way it first waits for
  /// that attempt's discovery and open (about 1 s, up to 2.5 s per camera that
  /// does not answer; privilege retries stop at once).
  void stop();

  AravisState state() const;
  AravisStatistics statistics() const;
  /// statistics().losses without copying the statistics (cheap, for every frame).
  std::uint64_t losses() const;
  const AravisConfig& config() const;
  /// After start(): the size of one view, the frame rate (0 = unknown) and one line.
  int width() const;
  int height() const;
  double frame_rate_hz() const;
  std::string description() const;

 private:
  explicit AravisStereoSource(const AravisConfig& config);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace depthcue::capture
