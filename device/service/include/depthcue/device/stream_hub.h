// depthcue: the hand-over from the frame loop to the clients' connections.
//
// The frame loop encodes each processed frame once per (stream, codec, quality)
// that some subscription wants, and offers the shared, immutable result to every
// matching subscription. Each subscription has its own bounded queue (depth 1-16,
// default 2) with the latest-frame-wins policy: a client that reads too slowly
// loses its oldest waiting frames, counted in its statistics and in the next frame
// header it receives; it never makes the device hold more memory, and it never
// delays another client, whose queue is its own.
//
// Memory bound: every queued entry is a reference to a frame shared by all
// subscribers; the device holds at most, per subscription, queue_depth frames
// plus the one its connection is sending, and the hub keeps the last frame of
// each output it published that a current subscription wants (one per distinct
// stream/codec/quality) for the camera-lost case below.
//
// Camera lost: broadcast_state(kStalled) tells every subscription, then offers it
// a copy of the last frame of its output marked stale (FrameMeta::stale); a
// subscription added while the camera is lost (a snapshot, say) gets it at once,
// so a snapshot is answered, and no client is left with a frozen picture that
// claims to be live. kResumed ends that state; the next published frame is live.
// H.264 outputs have no stale copy (an access unit sent twice is no picture to a
// decoder): their subscriptions are told kStalled only.
//
// H.264: a stream is only decodable from a keyframe on, so a new H.264
// subscription is offered nothing until its output's next keyframe (FrameMeta::
// keyframe); every frame after it is offered (no rate limit: normalise() refuses
// one).
// QueueAccounting::bytes sums the payload bytes of the frames waiting in any
// queue, each frame once (what the queues keep alive).
//
// Thread-safety: thread-safe. Lock order: hub, then a subscription's callbacks
// (which take their connection's lock); a connection never calls the hub while
// holding its own lock.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "depthcue/bounded_queue.h"
#include "depthcue/protocol/types.h"
#include "depthcue/status.h"

namespace depthcue::device {

/// An encoded frame, shared by every subscriber of its stream and codec. The
/// per-subscription fields of its meta (subscription id, drops, send time) are
/// filled by each connection when it sends.
struct OutputFrame {
  protocol::FrameMeta meta;
  std::vector<std::uint8_t> payload;
};
using OutputFramePtr = std::shared_ptr<const OutputFrame>;

/// What the frame loop produces for a set of subscriptions.
struct OutputKey {
  protocol::StreamKind stream = protocol::StreamKind::kEnhanced;
  protocol::Codec codec = protocol::Codec::kRaw;
  int jpeg_quality = 0;  ///< 0 unless JPEG
  /// H.264 only (0 otherwise): one encoder per distinct value of these.
  int h264_bitrate_kbps = 0;
  int h264_vbv_buffer_kbit = 0;
  int h264_refresh_frames = 0;
  bool operator==(const OutputKey& o) const {
    return stream == o.stream && codec == o.codec && jpeg_quality == o.jpeg_quality &&
           h264_bitrate_kbps == o.h264_bitrate_kbps && h264_vbv_buffer_kbit == o.h264_vbv_buffer_kbit &&
           h264_refresh_frames == o.h264_refresh_frames;
  }
};

/// The frames waiting in the subscriptions' queues: `bytes` counts each frame
/// once however many queues hold it (a frame shared by ten subscribers is kept
/// once), so it is the memory the queues keep alive.
struct QueueAccounting {
  std::atomic<std::uint64_t> bytes{0};
  std::atomic<std::uint64_t> max_bytes{0};
  std::atomic<std::uint64_t> dropped{0};
  /// `frame` entered a queue / left one.
  void add(const OutputFrame* frame);
  void sub(const OutputFrame* frame);

 private:
  std::mutex mu_;
  std::unordered_map<const OutputFrame*, int> queued_;  // frame -> the queues holding it
};

class Subscription {
 public:
  using Clock = std::chrono::steady_clock;
  /// `wake`: called (from the frame loop) when a frame was queued. `on_state`:
  /// called when the stream stalls or resumes (camera lost / back).
  Subscription(std::uint32_t id, const protocol::SubscribeOptions& options, std::function<void()> wake,
               std::function<void(protocol::StreamStateKind, const std::string&)> on_state,
               std::shared_ptr<QueueAccounting> accounting);
  ~Subscription();

  std::uint32_t id() const { return id_; }
  const protocol::SubscribeOptions& options() const { return options_; }
  OutputKey key() const;

  // --- frame-loop side ---
  /// Whether the next processed frame should be offered (rate limit, max_frames).
  /// An H.264 subscription waiting for its first keyframe is due (its output must
  /// be encoded), and offer() skips the frames before the keyframe.
  bool due(Clock::time_point now) const;
  /// Not cancelled and max_frames not reached (the rate limit aside).
  bool wants_more() const;
  void offer(const OutputFramePtr& frame, Clock::time_point now);
  void state_changed(protocol::StreamStateKind state, const std::string& reason);
  /// Drops the frames still queued, counted as dropped: at a stall they would reach
  /// the client after the STALLED record (control goes first), so they are not sent.
  void drop_queued();

  // --- connection side ---
  /// Takes the oldest waiting frame, if any.
  bool take(OutputFramePtr* frame);
  void sent(std::uint64_t bytes);
  /// max_frames were offered and none waits: the stream has ended.
  bool finished() const;
  /// Stops offers (unsubscribe); releases the waiting frames.
  void cancel();

  protocol::SubscriptionStatistics statistics() const;
  /// Payload bytes of the frames waiting in this queue now.
  std::uint64_t queued_bytes() const;
  std::uint64_t dropped() const { return queue_.dropped() + dropped_at_stall_.load(); }

 private:
  const std::uint32_t id_;
  const protocol::SubscribeOptions options_;
  std::function<void()> wake_;
  std::function<void(protocol::StreamStateKind, const std::string&)> on_state_;
  std::shared_ptr<QueueAccounting> accounting_;
  BoundedQueue<OutputFramePtr> queue_;
  mutable std::mutex mu_;
  Clock::time_point last_offer_{};
  bool offered_any_ = false;
  std::uint64_t offered_ = 0;
  bool have_keyframe_ = false;  ///< H.264: a keyframe was offered (the stream can be decoded)
  std::atomic<bool> cancelled_{false};
  std::atomic<std::uint64_t> dropped_at_stall_{0};
  std::atomic<std::uint64_t> frames_sent_{0};
  std::atomic<std::uint64_t> bytes_sent_{0};
};

class StreamHub {
 public:
  StreamHub();
  /// Holds a place for `s` before add() and checks the device-wide caps on
  /// distinct encodings: every JPEG (stream, quality) that some subscription
  /// wants costs one encode per frame, so a subscription that would need a new
  /// one beyond `max_jpeg_outputs` is refused (kUnavailable naming
  /// subscribe.jpeg_quality and the qualities in use, which it may share); the
  /// same for H.264 (stream, bitrate, VBV, refresh) beyond `max_h264_outputs`
  /// (an x264 encoder each, with its own buffers: the message names
  /// subscribe.h264_bitrate_kbps and the settings in use).
  Status reserve(const std::shared_ptr<Subscription>& s, int max_jpeg_outputs, int max_h264_outputs = 2);
  /// Adds a subscription (reserved or not); while the camera is lost it is told
  /// so (kStalled) and offered the stale copy of its output's last frame at once.
  void add(const std::shared_ptr<Subscription>& s);
  void remove(const Subscription* s);
  /// The distinct outputs that at least one due subscription wants now.
  std::vector<OutputKey> wanted(Subscription::Clock::time_point now) const;
  /// Offers each output to the due subscriptions that want it.
  void publish(const std::vector<std::pair<OutputKey, OutputFramePtr>>& outputs,
               Subscription::Clock::time_point now);
  /// Tells every subscription that its stream stalled or resumed; on a stall,
  /// then offers each the stale copy of its output's last frame (see above).
  void broadcast_state(protocol::StreamStateKind state, const std::string& reason);
  /// The camera is lost (between a kStalled and a kResumed broadcast).
  bool stalled() const;
  std::size_t size() const;
  const std::shared_ptr<QueueAccounting>& accounting() const { return accounting_; }
  /// Called by a transport when the last byte of a frame went to its client
  /// (any thread; the listener must be thread-safe and quick).
  using SentListener = std::function<void(const protocol::FrameMeta& meta)>;
  void set_sent_listener(SentListener l);
  void frame_sent(const protocol::FrameMeta& meta) const;

 private:
  /// The stale copy of key's last frame (made once per stall), or null. mu_ held.
  OutputFramePtr stale_frame_locked(const OutputKey& key);
  void offer_stale_locked(const std::shared_ptr<Subscription>& s, Subscription::Clock::time_point now);

  mutable std::mutex mu_;
  SentListener sent_;  // set before serving
  std::vector<std::shared_ptr<Subscription>> subs_;
  std::vector<std::shared_ptr<Subscription>> reserved_;  // reserve()d, not yet add()ed
  std::shared_ptr<QueueAccounting> accounting_;
  bool stalled_ = false;
  std::string stall_reason_;
  std::vector<std::pair<OutputKey, OutputFramePtr>> last_;   ///< the last published frame per output
  std::vector<std::pair<OutputKey, OutputFramePtr>> stale_;  ///< their stale copies, this stall
};

}  // namespace depthcue::device
