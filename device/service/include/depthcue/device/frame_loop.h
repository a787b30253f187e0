// depthcue: the device's frame loop: capture -> rectify -> stereo -> depth cues
// -> encode -> every subscriber (docs/DEVICE.md, "Frame loop").
//
// Four threads, each hand-over bounded:
//   capture thread    source.next() into a fixed pool of frame buffers (sized and,
//                     for the GPU path, pinned once); hands each frame to
//                     processing through a queue of depth 1 with the
//                     latest-frame-wins policy: when processing is busy the waiting
//                     frame is replaced and counted (frames_dropped_before_processing).
//                     The device runs at its own pace and never queues up latency.
//                     It also watches the camera: an error from next(), or no frame
//                     for `lost_after`, is "camera lost" (event, streams stalled); it
//                     then restarts the source with backoff (0.1 s doubling to 2 s)
//                     until a frame arrives: "camera back".
//   processing thread takes the current configuration snapshot once per frame (so a
//                     change is swapped in between frames), applies a changed
//                     calibration (new rectification maps), resolves the disparity
//                     source and the focus, and runs the FrameProcessor
//                     (frame_processor.h: the GPU-resident path or the host path).
//                     In focus mode nearest the focus of frame N is the one the
//                     tracker (nearest_focus.h) chose from frame N-1's refined map:
//                     one frame late, no wait inside a frame (the GPU path makes
//                     its map and its depth cues in one go); every frame then
//                     brings its refined map back for the next. Until the processor is
//                     ready (cold start), and while it is being rebuilt after a
//                     fault, it sends the plain picture instead: the rectified left
//                     image without depth cues, marked plain in its header.
//   encode thread     encodes each output some subscription wants, once, and
//                     publishes it. It works on frame N-1 while processing works on
//                     N and capture on N+1. Two output slots: processing waits for a
//                     free one, so at most one finished frame waits for the encoder.
//   init thread       makes the processor off the frame path (a CUDA context and
//                     buffers take longer than the first frame may wait), again after
//                     a fault (resetting the GPU first where the fault may have left
//                     its context unusable), with backoff while it fails.
//   fail-safe thread  watches the per-frame deadline (FrameLoopOptions::deadline,
//                     from the frame's exposure). When the enhancement of a frame
//                     is not done by then, it sends that frame's plain picture in
//                     its place (reason kDeadline; the late enhanced one is dropped)
//                     and, while the enhancement is still busy, every newer frame
//                     the camera delivers, also plain: a stalled pipeline never
//                     stops the picture. Processing takes frames again once the
//                     enhancement returns; output and capture order are kept (one
//                     lock assigns output_sequence as a job goes to the encoder, and
//                     processing takes no new frame while the fail-safe holds one).
//
// Every frame's header carries content_sample_hash (content_hash.h) of the
// camera's left image as captured, before any stage touches it.
//
// Thread-safety: start()/stop() from one controlling thread; the rest is internal.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "depthcue/device/config_store.h"
#include "depthcue/device/frame_processor.h"
#include "depthcue/capture/frame_source.h"
#include "depthcue/device/statistics.h"
#include "depthcue/device/stream_hub.h"
#include "depthcue/nearest_focus.h"
#include "depthcue/bounded_queue.h"

namespace depthcue::device {

/// depthcued's per-frame deadline: 150 ms after exposure leaves 50 ms of ISO
/// 16505's 200 ms for encoding, transport and display.
constexpr std::chrono::milliseconds kDefaultFrameDeadline{150};

/// Whether the frame loop's threads are turning, for a supervisor (the service
/// manager's watchdog, systemd_notifier.h). Each of the capture, processing,
/// encode and fail-safe threads stamps the steady clock at every turn of its loop,
/// waits with a timeout included (waiting for a frame, a slot or the camera is
/// progress); a thread inside one step (a source's next() that does not return, a
/// frame's enhancement that never ends, an encoder that hangs) stamps nothing.
struct FrameLoopProgress {
  bool running = false;                       ///< false before start() and after stop()
  std::chrono::nanoseconds stuck_for{0};      ///< the longest time one thread has been in one step
  const char* stuck_thread = "";              ///< that thread: "capture", "processing", "encode", "fail-safe"
  std::uint64_t frames_published = 0;         ///< frames handed to the stream hub since start()
  bool camera_connected = false;
  bool enhanced_ready = false;                ///< frames are enhanced (else plain pictures)
};

struct FrameLoopOptions {
  std::chrono::milliseconds lost_after{2000};  ///< no frame for this long = camera lost
  std::chrono::milliseconds max_backoff{2000};
  /// Every this many frames with a matcher and ground truth, the matcher's map is
  /// compared with the ground truth (Statistics::disparity_bad2_percent); 0 = never.
  int quality_every = 30;
  /// The per-frame deadline of the enhancement, from the frame's exposure: a
  /// frame whose depth cues are not done by then goes out as the plain picture
  /// (PlainReason::kDeadline, counted in Statistics::frames_deadline_missed),
  /// and the enhanced one, when it comes, is dropped. 0 = no deadline: the
  /// default of the library, so that an in-process service (the tests) keeps its
  /// enhanced frames on a slow machine; depthcued sets kDefaultFrameDeadline
  /// (--frame-deadline-ms).
  std::chrono::milliseconds deadline{0};
};

class FrameLoop {
 public:
  using EventSink = std::function<void(protocol::Event)>;
  /// `processors` makes the processor (on the init thread); its make may be null
  /// (no enhancement at all: every frame is plain).
  FrameLoop(std::unique_ptr<capture::FrameSource> source, ProcessorFactory processors, ConfigStore& config, StreamHub& hub,
            StatisticsCollector& stats, EventSink events, FrameLoopOptions options = {});
  ~FrameLoop();

  /// Starts the threads. A source that does not start is retried in the
  /// background (the service still serves control requests); the returned status
  /// says whether the first start worked.
  Status start();
  /// Stops every thread and the source; returns when they are gone.
  void stop();

  const capture::SourceInfo& source_info() const { return info_; }
  bool camera_connected() const { return connected_.load(); }
  /// True while the processor is ready (frames are enhanced).
  bool enhanced_ready() const { return ready_flag_.load(); }
  /// The threads' progress (thread-safe; see FrameLoopProgress).
  FrameLoopProgress progress() const;
  /// Tests: the processor's next frame fails as a device fault does.
  void inject_fault() { inject_fault_.store(true); }
  /// Tests: from the next frame on, every enhancement waits `enhancement` before
  /// it starts (a stalled pipeline) and every encoding `encode` (a slow encoder);
  /// 0 = none.
  void inject_delays(std::chrono::milliseconds enhancement, std::chrono::milliseconds encode) {
    inject_enhance_ms_.store(enhancement.count());
    inject_encode_ms_.store(encode.count());
  }

 private:
  struct Slot;
  /// A processed frame on its way to the encoder (it lives in its slot: no
  /// allocation per frame for it).
  struct Job {
    capture::CapturedFrame* frame = nullptr;
    Slot* slot = nullptr;
    bool plain = false;
    protocol::PlainReason plain_reason = protocol::PlainReason::kNone;
    std::int64_t capture_steady_ns = 0;  // the frame's exposure, for the device latency
    bool has_refined = false;
    bool has_rectified_left = false;
    bool has_matched = false;
    protocol::FrameMeta base;
    std::vector<OutputKey> wanted;
    std::chrono::steady_clock::time_point wanted_at;
  };
  /// One output slot: the processed images of a frame in flight, and its job.
  struct Slot {
    FrameResult result;
    Job job;
  };
  void capture_main();
  void process_main();
  void encode_main();
  void init_main();
  void failsafe_main();
  void process_one(capture::CapturedFrame* f);
  /// What the fail-safe needs to make a plain picture without the processing
  /// thread's state: a copy taken when an enhancement starts.
  struct PlainContext {
    std::shared_ptr<const stereo::RectificationMaps> maps;
    std::uint64_t generation = 0;
    protocol::FocusStatus focus;
  };
  /// The plain picture of `f` into slot->result.enhanced (remapped with `maps`
  /// where set), and into rectified_left when `want_left`; appends its stage.
  Status make_plain(const capture::CapturedFrame& f, const stereo::RectificationMaps* maps, Slot* slot, bool want_left,
                    std::vector<protocol::StageTiming>* stages);
  /// The fail-safe: the plain picture of `f` as a job of `slot`, published.
  void failsafe_publish(const capture::CapturedFrame& f, const PlainContext& ctx, Slot* slot);
  /// Numbers the job and hands it to the encoder (under out_mu_: in order).
  void publish_job(Job* job);
  /// Sleeps `ms` in small steps (returns early when stopping).
  void sleep_unless_stopping(std::int64_t ms);
  void apply_config(const ConfigSnapshot& snap, int width, int height);
  /// The frame's focus: by hand, or the nearest obstacle's (then *p is rewritten to
  /// focus by disparity there). Says where and why in *status; true in mode nearest.
  bool resolve_focus(Params* p, protocol::FocusStatus* status);
  void on_fault(const Status& s);
  bool restart_source(std::chrono::milliseconds* backoff);
  void emit(protocol::Event e);
  void pin_buffers(FrameProcessor& p);
  /// The threads whose turns progress() watches, and a turn of one.
  enum Beat { kCaptureBeat, kProcessBeat, kEncodeBeat, kFailsafeBeat, kBeats };
  void beat(Beat b);

  std::unique_ptr<capture::FrameSource> source_;
  ProcessorFactory factory_;
  ConfigStore& config_;
  StreamHub& hub_;
  StatisticsCollector& stats_;
  EventSink events_;
  FrameLoopOptions options_;
  capture::SourceInfo info_;

  // Frames: a fixed pool (capture 1, ready 1, processing 1, waiting for the encoder
  // 1, encoding 1), never reallocated at the source's size.
  // The fail-safe may hold one more frame while processing holds its own.
  static constexpr int kFrames = 6;
  std::vector<std::unique_ptr<capture::CapturedFrame>> frame_store_;
  BoundedQueue<capture::CapturedFrame*> free_{kFrames, OverflowPolicy::kRejectNew};
  BoundedQueue<capture::CapturedFrame*> ready_{1, OverflowPolicy::kDropOldest};
  // Output slots: processing fills one while the encoder drains another; the
  // fail-safe's plain pictures take the third.
  static constexpr int kSlots = 3;
  std::vector<std::unique_ptr<Slot>> slot_store_;
  // The pool's buffers as allocated (pointer, bytes), for pinning: read once here,
  // never from the Image objects while the capture thread writes them.
  std::vector<std::pair<const void*, std::size_t>> pin_list_;
  BoundedQueue<Slot*> free_slots_{kSlots, OverflowPolicy::kRejectNew};
  BoundedQueue<Job*> to_encode_{kSlots, OverflowPolicy::kRejectNew};

  std::thread capture_thread_, process_thread_, encode_thread_, init_thread_, failsafe_thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> connected_{false};
  std::atomic<bool> ready_flag_{false};
  std::atomic<bool> inject_fault_{false};
  std::atomic<std::int64_t> inject_enhance_ms_{0}, inject_encode_ms_{0};
  std::atomic<bool> init_failed_{false};  // the init thread's last attempt failed (plain reason kFault)
  std::atomic<bool> running_{false};      // between start() and stop()
  std::atomic<std::int64_t> beats_ns_[kBeats] = {};  // each thread's last turn, steady clock
  std::atomic<std::uint64_t> frames_published_{0};

  // The deadline: the frame processing is enhancing, watched by the fail-safe.
  std::mutex out_mu_;
  std::condition_variable out_cv_;
  capture::CapturedFrame* enhancing_ = nullptr;      // guarded by out_mu_; null: none
  std::chrono::steady_clock::time_point enhancing_deadline_{};  // guarded by out_mu_
  PlainContext enhancing_ctx_;              // guarded by out_mu_
  bool enhancing_taken_ = false;            // guarded by out_mu_: the fail-safe sent it plain
  bool failsafe_busy_ = false;              // guarded by out_mu_: it holds a frame or takes one
  std::uint64_t output_sequence_ = 0;       // guarded by out_mu_
  bool missing_deadline_ = false;           // guarded by out_mu_: a miss was logged, no frame made it since
  std::atomic<int> in_flight_{0};  // frames handed to processing and not yet published or dropped
  bool first_start_ok_ = false;

  // The processor: made by the init thread, handed to processing through pending_.
  std::mutex proc_mu_;
  std::condition_variable proc_cv_;
  std::unique_ptr<FrameProcessor> pending_;  // guarded by proc_mu_
  bool want_processor_ = false;              // guarded by proc_mu_: processing has none and wants one
  bool reset_gpu_first_ = false;             // guarded by proc_mu_
  FrameGeometry wanted_geometry_;            // guarded by proc_mu_: what the init thread prepares
  int init_failures_ = 0;                    // init thread only

  // Processing-thread state.
  std::unique_ptr<FrameProcessor> processor_;
  bool recovering_ = false;         // a fault happened; the next ready processor is a recovery
  std::uint64_t applied_generation_ = 0;
  std::optional<stereo::StereoCalibration> applied_calibration_;
  FrameGeometry geometry_;          // the current frames' geometry (size, maps, search range)
  CameraModel rectified_camera_;
  bool have_rectified_camera_ = false;
  ImageU8 plain_left_;              // the plain picture's rectified left image
  ImageF no_disparity_;
  protocol::FocusStatus last_focus_status_;  // the last frame's, for the fail-safe's frames
  std::uint64_t matched_frames_ = 0;
  std::string last_disparity_note_;
  std::string last_geometry_note_;
  // Focus mode nearest: the tracker, whether it is running, and the focus of the
  // last frame (where a switch to nearest starts from).
  NearestFocusTracker nearest_;
  bool nearest_on_ = false;
  float last_focus_m_ = 0;  // 0: no frame yet

  // Encode-thread state.
  struct Encoders;
  std::unique_ptr<Encoders> encoders_;
};

}  // namespace depthcue::device
