#include "depthcue/device/frame_loop.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#if defined(DEPTHCUE_WITH_CODEC)
#include "depthcue/codec/jpeg.h"
#endif
#if defined(DEPTHCUE_WITH_H264)
#include "depthcue/codec/h264.h"
#endif
#include "depthcue/device/calibration_fit.h"
#include "depthcue/device/content_hash.h"
#include "depthcue/stereo/metrics.h"

namespace depthcue::device {

using Clock = std::chrono::steady_clock;

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "raw disparity frames are sent as the host's float32: little-endian only");

struct FrameLoop::Encoders {
#if defined(DEPTHCUE_WITH_CODEC)
  codec::JpegEncoder jpeg;
#endif
#if defined(DEPTHCUE_WITH_H264)
  /// One x264 encoder per H.264 output some subscription wants (StreamHub caps
  /// their number), shared by every subscription of that output. An encoder
  /// whose output no subscription wants any more is closed after the frame.
  struct H264Output {
    OutputKey key;
    std::unique_ptr<codec::H264Encoder> encoder;
    codec::H264AccessUnit unit;
    bool used = false;
    int failed_w = 0, failed_h = 0;  ///< the size an encoder could not be made for (logged once)
  };
  std::vector<H264Output> h264;
  /// The encoder of `k` for frames of w x h (made, or made again at a new size:
  /// a new stream that starts with an IDR); null with a logged error.
  codec::H264Encoder* h264_for(const OutputKey& k, int w, int h, H264Output** slot) {
    auto it = std::find_if(h264.begin(), h264.end(), [&](const H264Output& o) { return o.key == k; });
    if (it == h264.end()) it = h264.insert(h264.end(), H264Output{k, nullptr, {}, false, 0, 0});
    it->used = true;
    *slot = &*it;
    if (it->encoder && it->encoder->settings().width == w && it->encoder->settings().height == h)
      return it->encoder.get();
    if (it->failed_w == w && it->failed_h == h) return nullptr;
    codec::H264EncoderSettings s;
    s.width = w;
    s.height = h;
    s.bitrate_kbps = k.h264_bitrate_kbps;
    s.vbv_buffer_kbit = k.h264_vbv_buffer_kbit;
    s.refresh_frames = k.h264_refresh_frames;
    Status st;
    it->encoder = codec::H264Encoder::create(s, &st);
    if (!it->encoder) {
      spdlog::error("H.264 encoder for {}x{} frames: {}; this output sends no frames at this size", w, h,
                    st.message());
      it->failed_w = w;
      it->failed_h = h;
    }
    return it->encoder.get();
  }
#endif
};

namespace {

std::uint32_t to_us(double ms) { return ms <= 0 ? 0u : static_cast<std::uint32_t>(ms * 1000.0 + 0.5); }
double ms_between(std::int64_t a_ns, std::int64_t b_ns) { return (b_ns - a_ns) / 1e6; }
double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

template <typename T>
void pack_rows(ImageView<const T> v, std::vector<std::uint8_t>& out) {
  const std::size_t row = sizeof(T) * static_cast<std::size_t>(v.width) * v.channels;
  out.resize(row * static_cast<std::size_t>(v.height));
  for (int y = 0; y < v.height; ++y) std::memcpy(out.data() + row * y, v.row(y), row);
}

bool same_installed(const std::optional<stereo::StereoCalibration>& a,
                    const std::optional<stereo::StereoCalibration>& b) {
  if (a.has_value() != b.has_value()) return false;
  return !a || device::same_calibration(*a, *b);
}

}  // namespace

FrameLoop::FrameLoop(std::unique_ptr<capture::FrameSource> source, ProcessorFactory processors, ConfigStore& config,
                     StreamHub& hub, StatisticsCollector& stats, EventSink events, FrameLoopOptions options)
    : source_(std::move(source)),
      factory_(std::move(processors)),
      config_(config),
      hub_(hub),
      stats_(stats),
      events_(std::move(events)),
      options_(options),
      info_(source_->info()),
      encoders_(std::make_unique<Encoders>()) {
  stats_.set_capture_source(source_.get(), info_.kind);  // its camera counters in the statistics
  // Buffers at the source's size, allocated once: a frame of that size never
  // allocates, and the GPU path pins them once.
  for (int i = 0; i < kFrames; ++i) {
    auto f = std::make_unique<capture::CapturedFrame>();
    if (info_.width > 0 && info_.height > 0) {
      f->left.resize(info_.width, info_.height, 3);
      if (info_.stereo) f->right.resize(info_.width, info_.height, 3);
      if (info_.ground_truth) f->ground_truth.resize(info_.width, info_.height, 1);
    }
    frame_store_.push_back(std::move(f));
  }
  for (int i = 0; i < kSlots; ++i) {
    auto s = std::make_unique<Slot>();
    if (info_.width > 0 && info_.height > 0) {
      s->result.enhanced.resize(info_.width, info_.height, 3);
      s->result.rectified_left.resize(info_.width, info_.height, 3);
      s->result.refined.resize(info_.width, info_.height, 1);
      s->result.matched.resize(info_.width, info_.height, 1);
    }
    slot_store_.push_back(std::move(s));
  }
  auto add = [this](const auto& img) {
    if (!img.empty())
      pin_list_.emplace_back(img.data(), static_cast<std::size_t>(img.stride()) * img.height() * sizeof(*img.data()));
  };
  for (const auto& f : frame_store_) {
    add(f->left);
    add(f->right);
    add(f->ground_truth);
  }
  for (const auto& s : slot_store_) {
    add(s->result.enhanced);
    add(s->result.rectified_left);
    add(s->result.refined);
    add(s->result.matched);
  }
}

FrameLoop::~FrameLoop() {
  stop();
  processor_.reset();  // before the buffers it pinned
  pending_.reset();
  stats_.set_capture_source(nullptr, "");  // before source_ goes
}

void FrameLoop::emit(protocol::Event e) {
  e.time_unix_ns = capture::unix_now_ns();
  if (events_) events_(std::move(e));
}

void FrameLoop::beat(Beat b) { beats_ns_[b].store(capture::steady_now_ns(), std::memory_order_relaxed); }

FrameLoopProgress FrameLoop::progress() const {
  static constexpr const char* kNames[kBeats] = {"capture", "processing", "encode", "fail-safe"};
  FrameLoopProgress p;
  p.running = running_.load();
  p.frames_published = frames_published_.load();
  p.camera_connected = connected_.load();
  p.enhanced_ready = ready_flag_.load();
  if (!p.running) return p;
  const std::int64_t now = capture::steady_now_ns();
  for (int i = 0; i < kBeats; ++i) {
    const std::chrono::nanoseconds since(now - beats_ns_[i].load(std::memory_order_relaxed));
    if (since > p.stuck_for) {
      p.stuck_for = since;
      p.stuck_thread = kNames[i];
    }
  }
  return p;
}

void FrameLoop::pin_buffers(FrameProcessor& p) {
  for (const auto& [data, bytes] : pin_list_) p.pin(data, bytes);
}

Status FrameLoop::start() {
  stop_.store(false);
  free_.clear();
  ready_.clear();
  free_slots_.clear();
  to_encode_.clear();
  for (auto& f : frame_store_) free_.push(f.get());
  for (auto& s : slot_store_) free_slots_.push(s.get());
  // The geometry of the first frames, so that the processor is prepared for them.
  apply_config(*config_.current(), info_.width, info_.height);
  {
    std::lock_guard<std::mutex> lock(proc_mu_);
    want_processor_ = static_cast<bool>(factory_.make);
    wanted_geometry_ = geometry_;
  }
  stats_.set_enhanced_ready(false);
  Status s = source_->start();
  first_start_ok_ = s.is_ok();
  connected_.store(s.is_ok());
  stats_.set_camera_connected(s.is_ok());
  if (!s.is_ok()) spdlog::error("source {}: {} (retrying in the background)", info_.kind, s.message());
  {
    std::lock_guard<std::mutex> lock(out_mu_);
    enhancing_ = nullptr;
    enhancing_taken_ = false;
    failsafe_busy_ = false;
  }
  for (int i = 0; i < kBeats; ++i) beat(static_cast<Beat>(i));
  frames_published_.store(0);
  running_.store(true);
  init_thread_ = std::thread([this] { init_main(); });
  failsafe_thread_ = std::thread([this] { failsafe_main(); });
  capture_thread_ = std::thread([this] { capture_main(); });
  process_thread_ = std::thread([this] { process_main(); });
  encode_thread_ = std::thread([this] { encode_main(); });
  return s;
}

void FrameLoop::stop() {
  const bool was_stopping = stop_.exchange(true);
  running_.store(false);
  if (!was_stopping) {
    source_->interrupt();
    ready_.close();
    to_encode_.close();
    free_slots_.close();
    free_.close();
    proc_cv_.notify_all();
    std::lock_guard<std::mutex> lock(out_mu_);
    out_cv_.notify_all();
  }
  for (std::thread* t : {&capture_thread_, &process_thread_, &encode_thread_, &init_thread_, &failsafe_thread_})
    if (t->joinable()) t->join();
  if (!was_stopping) source_->stop();
}

bool FrameLoop::restart_source(std::chrono::milliseconds* backoff) {
  // Sleep in small steps so that stop() is prompt.
  const auto until = Clock::now() + *backoff;
  while (!stop_.load() && Clock::now() < until) {
    beat(kCaptureBeat);  // waiting for the camera is a turn
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (stop_.load()) return false;
  *backoff = std::min(*backoff * 2, options_.max_backoff);
  source_->stop();
  Status s = source_->start();
  if (!s.is_ok()) {
    spdlog::warn("source {}: restart failed: {}", info_.kind, s.message());
    return false;
  }
  return true;
}

void FrameLoop::capture_main() {
  auto last_frame = Clock::now();
  std::chrono::milliseconds backoff(100);
  bool was_connected = connected_.load();
  std::string lost_reason = "the source did not start";
  if (!was_connected) {
    protocol::Event e;
    e.kind = protocol::Event::Kind::kCameraLost;
    e.text = lost_reason;
    emit(e);
  }
  while (!stop_.load()) {
    beat(kCaptureBeat);
    if (!connected_.load()) {
      if (!restart_source(&backoff)) continue;
      last_frame = Clock::now();
      connected_.store(true);  // provisionally: "back" is said at the first frame
    }
    // A buffer always comes back: the ready queue hands a replaced frame back at once.
    capture::CapturedFrame* f = nullptr;
    if (!free_.pop(&f, std::chrono::milliseconds(200))) continue;
    Status s = source_->next(*f, std::chrono::milliseconds(200));
    if (stop_.load()) {
      free_.push(f);
      break;
    }
    if (s.is_ok()) {
      last_frame = Clock::now();
      backoff = std::chrono::milliseconds(100);
      if (!was_connected) {
        was_connected = true;
        stats_.set_camera_connected(true);
        spdlog::info("camera back: {}", info_.description);
        protocol::Event e;
        e.kind = protocol::Event::Kind::kCameraBack;
        e.text = info_.description;
        emit(e);
        hub_.broadcast_state(protocol::StreamStateKind::kResumed, "camera back");
      }
      stats_.frame_captured();
      in_flight_.fetch_add(1);
      auto r = ready_.push(f);
      if (r.dropped) {
        in_flight_.fetch_sub(1);
        stats_.frames_dropped_before_processing(1);
        free_.push(*r.dropped);
      }
      continue;
    }
    free_.push(f);
    std::string reason;
    if (s.code() == StatusCode::kTimeout) {
      if (Clock::now() - last_frame < options_.lost_after) continue;
      reason = "no frame for " + std::to_string(options_.lost_after.count()) + " ms";
    } else if (s.code() == StatusCode::kAborted) {
      continue;
    } else {
      reason = s.message();
    }
    connected_.store(false);
    if (was_connected) {
      was_connected = false;
      stats_.set_camera_connected(false);
      spdlog::warn("camera lost: {}", reason);
      protocol::Event e;
      e.kind = protocol::Event::Kind::kCameraLost;
      e.text = reason;
      emit(e);
      // The frames still in flight are live: they go out before the streams are
      // told they stalled (and get the stale copy), never after.
      const auto until = Clock::now() + std::chrono::seconds(2);
      while (in_flight_.load() > 0 && !stop_.load() && Clock::now() < until) {
        beat(kCaptureBeat);
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
      hub_.broadcast_state(protocol::StreamStateKind::kStalled, "camera lost: " + reason);
    }
  }
}

void FrameLoop::init_main() {
  std::chrono::milliseconds backoff(100);
  while (!stop_.load()) {
    FrameGeometry g;
    bool reset = false;
    {
      std::unique_lock<std::mutex> lock(proc_mu_);
      proc_cv_.wait(lock, [this] { return stop_.load() || (want_processor_ && !pending_); });
      if (stop_.load()) return;
      g = wanted_geometry_;
      reset = reset_gpu_first_;
    }
    const auto t0 = Clock::now();
    Status s;
    if (reset && factory_.reset_gpu) {
      s = factory_.reset_gpu();
      if (!s) spdlog::error("GPU reset: {}", s.message());
    }
    std::unique_ptr<FrameProcessor> p;
    if (s) p = factory_.make(&s);
    if (p && g.width > 0) s = p->prepare(g);
    if (p && s) pin_buffers(*p);
    if (p && s && g.width > 0) {
      // One frame here, off the frame path: the first frame of a processor pays for
      // its warm-up (a CUDA graph's capture and instantiation, the kernels' first
      // launch, the matcher's and OpenMP's thread pools); the plain picture flows
      // meanwhile.
      capture::CapturedFrame warm;
      warm.left.resize(g.width, g.height, 3);
      warm.left.fill(128);
      warm.right.resize(g.width, g.height, 3);
      warm.right.fill(128);
      FrameWork w;
      w.frame = &warm;
      w.disparity = *p->matcher() ? protocol::DisparitySource::kMatcher : protocol::DisparitySource::kNone;
      w.max_disparity_px = g.max_disparity_px;
      FrameResult r;
      std::vector<protocol::StageTiming> st;
      s = p->process(w, &r, &st);
    }
    if (p && s) {
      spdlog::info("frame processor ready: {} ({} ms)", factory_.describe, static_cast<int>(ms_since(t0)));
      std::lock_guard<std::mutex> lock(proc_mu_);
      pending_ = std::move(p);
      want_processor_ = false;
      reset_gpu_first_ = false;
      init_failures_ = 0;
      init_failed_.store(false);
      backoff = std::chrono::milliseconds(100);
      continue;
    }
    p.reset();
    init_failed_.store(true);
    if (++init_failures_ == 1) {
      spdlog::error("frame processor ({}): {}: sending the plain picture, retrying", factory_.describe, s.message());
      protocol::Event e;
      e.kind = protocol::Event::Kind::kProcessingFault;
      e.text = "the depth-cue processing cannot start: " + s.message() + " (plain picture until it can)";
      emit(e);
    }
    {
      std::lock_guard<std::mutex> lock(proc_mu_);
      reset_gpu_first_ = reset_gpu_first_ || static_cast<bool>(factory_.reset_gpu);
    }
    const auto until = Clock::now() + backoff;
    while (!stop_.load() && Clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    backoff = std::min(backoff * 2, options_.max_backoff);
  }
}

void FrameLoop::process_main() {
  while (!stop_.load()) {
    beat(kProcessBeat);
    capture::CapturedFrame* f = nullptr;
    if (!ready_.pop(&f, std::chrono::milliseconds(200))) continue;
    process_one(f);
  }
}

void FrameLoop::apply_config(const ConfigSnapshot& snap, int width, int height) {
  const protocol::DeviceConfig& cfg = snap.config;
  FrameGeometry g = geometry_;
  g.width = width;
  g.height = height;
  g.max_disparity_px = cfg.stereo.max_disparity_px;
  const bool size_changed = width != geometry_.width || height != geometry_.height;
  if (size_changed || !same_installed(cfg.calibration, applied_calibration_)) {
    g.maps.reset();
    have_rectified_camera_ = false;
    std::string note;
    if (cfg.calibration) {
      const auto& c = *cfg.calibration;
      if (c.width != width || c.height != height) {
        note = "the calibration is for " + std::to_string(c.width) + "x" + std::to_string(c.height) +
               ", the camera delivers " + std::to_string(width) + "x" + std::to_string(height) +
               ": frames are not rectified";
      } else {
        const auto t = Clock::now();
        CameraModel cam;
        Status s = compute_device_maps(c, &g.maps, &cam);
        if (s) {
          rectified_camera_ = cam;
          have_rectified_camera_ = true;
          spdlog::info("calibration {}: {} ({} ms)", c.source.empty() ? "installed" : c.source,
                       g.maps ? "rectifying every frame" : "already rectified, no remap",
                       static_cast<int>(ms_since(t)));
        } else {
          note = "the calibration cannot be applied: " + s.message() + ": frames are not rectified";
        }
      }
    } else if (!info_.rectified) {
      note = "the source delivers raw frames and no calibration is installed: depth will be wrong "
             "(depthcue-ctl calibration load FILE)";
    }
    if (note != last_geometry_note_) {
      if (!note.empty()) spdlog::warn("rectify: {}", note);
      last_geometry_note_ = note;
    }
    applied_calibration_ = cfg.calibration;
  }
  applied_generation_ = snap.generation;
  geometry_ = g;
  stats_.set_rectifying(static_cast<bool>(geometry_.maps));
}

bool FrameLoop::resolve_focus(Params* p, protocol::FocusStatus* st) {
  const double fb = static_cast<double>(p->camera.focal_length_px) * p->camera.baseline_m;
  st->known = true;
  if (p->focus_mode != FocusMode::kNearest) {
    nearest_on_ = false;
    st->reason = FocusReason::kManual;
    st->distance_m = p->focus_mode == FocusMode::kDistance ? p->focus_distance_m
                                                            : static_cast<float>(fb / p->focus_disparity_px);
    st->disparity_px = static_cast<float>(fb / st->distance_m);
    st->obstacle_distance_m = 0;
    st->ground_found = false;
    last_focus_m_ = st->distance_m;
    return false;
  }
  if (!nearest_on_) {
    // From the focus in effect (no jump when the mode is switched on), or at start
    // from focus_distance_m.
    nearest_.reset(last_focus_m_ > 0 ? last_focus_m_ : p->focus_distance_m);
    nearest_on_ = true;
  }
  p->focus_mode = FocusMode::kDisparity;
  // Within validate()'s range whatever the camera (a focus at 10 km is ~0 px).
  p->focus_disparity_px = std::clamp(nearest_.focus_disparity_px(p->camera), 1e-4f, 1e4f);
  st->reason = nearest_.reason();
  st->distance_m = nearest_.focus_distance_m();
  st->disparity_px = p->focus_disparity_px;
  st->obstacle_distance_m = nearest_.obstacle_distance_m();
  st->ground_found = nearest_.last().ground.found;
  last_focus_m_ = st->distance_m;
  return true;
}

void FrameLoop::on_fault(const Status& s) {
  const bool gpu = processor_ && processor_->uses_gpu();
  spdlog::error("frame processor ({}): {}: falling back to the plain picture and re-initialising",
                processor_ ? processor_->kind() : "?", s.message());
  stats_.processing_fault(gpu);
  protocol::Event e;
  e.kind = protocol::Event::Kind::kProcessingFault;
  e.text = std::string(gpu ? "GPU fault: " : "processing fault: ") + s.message() +
           " (plain picture while the processing is re-initialised)";
  emit(e);
  // Every CUDA object of the processor goes before the GPU may be reset.
  processor_.reset();
  ready_flag_.store(false);
  stats_.set_enhanced_ready(false);
  recovering_ = true;
  std::lock_guard<std::mutex> lock(proc_mu_);
  want_processor_ = true;
  reset_gpu_first_ = gpu && static_cast<bool>(factory_.reset_gpu);
  wanted_geometry_ = geometry_;
  proc_cv_.notify_all();
}

void FrameLoop::process_one(capture::CapturedFrame* f) {
  const std::int64_t start_ns = capture::steady_now_ns();
  const auto snap = config_.current();
  const protocol::DeviceConfig& cfg = snap->config;
  const int w = f->left.width(), h = f->left.height();
  // The camera's picture as captured, before any stage touches it.
  const std::uint64_t content_hash = content_sample_hash(f->left.cview());

  std::vector<protocol::StageTiming> stages;
  stages.reserve(FrameTimings::kMaxStages + 8);
  stages.push_back({"capture", to_us(f->source_ms)});
  stages.push_back({"queue", to_us(ms_between(f->capture_steady_ns, start_ns) - f->source_ms)});

  if (snap->generation != applied_generation_ || w != geometry_.width || h != geometry_.height)
    apply_config(*snap, w, h);

  // An output slot: waits while the encoder still holds the others (back-pressure:
  // the capture queue then replaces frames, counted as dropped).
  Slot* slot = nullptr;
  while (!slot && !stop_.load()) {
    beat(kProcessBeat);  // waiting for the encoder (its own beat says whether it turns)
    free_slots_.pop(&slot, std::chrono::milliseconds(200));
  }
  if (!slot) {
    in_flight_.fetch_sub(1);
    free_.push(f);
    return;
  }

  // Take a processor the init thread has made.
  if (!processor_) {
    std::lock_guard<std::mutex> lock(proc_mu_);
    if (pending_) {
      processor_ = std::move(pending_);
    } else if (!want_processor_ && factory_.make) {
      want_processor_ = true;
      wanted_geometry_ = geometry_;
      proc_cv_.notify_all();
    }
  }

  // From here to the end of the enhancement the fail-safe watches the deadline.
  const auto exposure = f->capture_steady_ns > 0 ? Clock::time_point(std::chrono::nanoseconds(f->capture_steady_ns))
                                                 : Clock::time_point(std::chrono::nanoseconds(start_ns));
  const bool watched = processor_ && options_.deadline.count() > 0;
  if (watched) {
    std::lock_guard<std::mutex> lock(out_mu_);
    enhancing_ = f;
    enhancing_deadline_ = exposure + options_.deadline;
    enhancing_taken_ = false;
    enhancing_ctx_.maps = geometry_.maps;
    enhancing_ctx_.generation = snap->generation;
    enhancing_ctx_.focus = last_focus_status_;
    out_cv_.notify_all();
  }

  if (processor_ && processor_->geometry() != geometry_) {
    // A new calibration, size or search range: prepare now (one slow frame).
    if (Status s = processor_->prepare(geometry_); !s) on_fault(s);
  }
  if (processor_ && !ready_flag_.load()) {
    ready_flag_.store(true);
    stats_.set_enhanced_ready(true);
    stats_.set_backend(processor_->backend());
    stats_.set_matcher(processor_->matcher());
    if (recovering_) {
      recovering_ = false;
      stats_.processing_recovered();
      spdlog::info("frame processor back: enhanced frames again");
      protocol::Event e;
      e.kind = protocol::Event::Kind::kProcessingRecovered;
      e.text = std::string("enhanced frames again (") + processor_->kind() + " path re-initialised)";
      emit(e);
    }
  }

  // Disparity: the matcher, the source's ground truth, or none.
  const bool matcher = processor_ && *processor_->matcher() != '\0';
  protocol::DisparitySource want = cfg.stereo.source;
  const bool has_pair = !f->right.empty() && f->right.width() == w && f->right.height() == h;
  const bool has_gt = !f->ground_truth.empty() && f->ground_truth.width() == w && f->ground_truth.height() == h;
  if (want == protocol::DisparitySource::kAuto)
    want = (matcher && has_pair) ? protocol::DisparitySource::kMatcher
                                 : (has_gt ? protocol::DisparitySource::kGroundTruth : protocol::DisparitySource::kNone);
  protocol::DisparitySource used = want;
  std::string note;
  if (used == protocol::DisparitySource::kMatcher && processor_ && !(matcher && has_pair)) {
    note = matcher ? "the source delivers no right image" : "no stereo matcher is running";
    used = has_gt ? protocol::DisparitySource::kGroundTruth : protocol::DisparitySource::kNone;
  }
  if (used == protocol::DisparitySource::kGroundTruth && !has_gt) {
    note = "the source has no ground truth";
    used = protocol::DisparitySource::kNone;
  }
  if (note != last_disparity_note_) {
    if (!note.empty())
      spdlog::warn("disparity: {} wanted, but {}: using {}", protocol::to_string(cfg.stereo.source), note,
                   protocol::to_string(used));
    last_disparity_note_ = note;
  }

  const auto wanted_at = Clock::now();
  std::vector<OutputKey> wanted = hub_.wanted(wanted_at);
  bool want_refined = false, want_left = false;
  for (const auto& k : wanted) {
    want_refined = want_refined || k.stream == protocol::StreamKind::kDisparity;
    want_left = want_left || k.stream == protocol::StreamKind::kRawLeft;
  }
  Job* job = &slot->job;
  *job = Job();
  job->frame = f;
  job->slot = slot;
  job->wanted_at = wanted_at;
  job->capture_steady_ns = f->capture_steady_ns;

  // The camera model in effect and the focus (by hand, or the nearest obstacle's).
  Params params = cfg.params;
  if (have_rectified_camera_)
    params.camera = rectified_camera_;
  else if (info_.calibration)
    params.camera = *info_.calibration;
  protocol::FocusStatus focus;
  const bool nearest = resolve_focus(&params, &focus);

  bool enhanced = false;
  protocol::PlainReason reason = !factory_.make ? protocol::PlainReason::kNoProcessor
                              : (recovering_ || init_failed_.load()) ? protocol::PlainReason::kFault
                                                                     : protocol::PlainReason::kColdStart;
  if (processor_ && watched && Clock::now() >= exposure + options_.deadline) {
    // Already past the deadline before it starts (a long wait for the processor
    // or a slot): the plain picture at once.
    reason = protocol::PlainReason::kDeadline;
  } else if (processor_) {
    if (inject_fault_.exchange(false)) processor_->inject_fault();
    sleep_unless_stopping(inject_enhance_ms_.load());
    FrameWork work;
    work.frame = f;
    work.disparity = used;
    work.max_disparity_px = cfg.stereo.max_disparity_px;
    work.params = params;
    work.temporal = cfg.temporal.enabled;
    work.temporal_params = cfg.temporal.filter;
    // Mode nearest measures every frame's refined map (for the next frame's focus).
    work.want_refined = want_refined || nearest;
    work.want_rectified_left = want_left && geometry_.maps != nullptr;
    work.want_matched = used == protocol::DisparitySource::kMatcher && has_gt && options_.quality_every > 0 &&
                        matched_frames_++ % static_cast<std::uint64_t>(options_.quality_every) == 0;
    const std::size_t n = stages.size();
    Status s = processor_->process(work, &slot->result, &stages);
    if (s) {
      enhanced = true;
      job->has_refined = work.want_refined;
      if (nearest) {
        const auto t = Clock::now();
        nearest_.update(slot->result.refined.cview(), cfg.params, params.camera, f->capture_steady_ns);
        stages.push_back({"focus", to_us(ms_since(t))});
      }
      job->has_rectified_left = work.want_rectified_left;
      job->has_matched = work.want_matched;
    } else {
      stages.resize(n);
      on_fault(s);
      reason = protocol::PlainReason::kFault;
    }
  }
  last_focus_status_ = focus;
  if (watched) {
    // The enhancement is over: did the fail-safe send this frame in its place?
    std::unique_lock<std::mutex> lock(out_mu_);
    enhancing_ = nullptr;
    out_cv_.notify_all();
    // It may still be reading this frame (or hold a newer one): wait until it
    // lets go, so that the buffer is not reused under it and the order holds.
    out_cv_.wait(lock, [this] { return !failsafe_busy_; });
    if (enhancing_taken_) {
      enhancing_taken_ = false;
      lock.unlock();
      // Sent already (plain, and counted there): the late enhanced picture is dropped.
      free_slots_.push(slot);
      free_.push(f);
      return;
    }
  }
  if (!enhanced) {
    // The plain picture: the rectified left image (CPU remap), no depth cues.
    Status s = make_plain(*f, geometry_.maps.get(), slot, want_left && geometry_.maps != nullptr, &stages);
    if (!s) {
      spdlog::error("plain picture: {}", s.message());
      stats_.frame_failed();
      in_flight_.fetch_sub(1);
      free_slots_.push(slot);
      free_.push(f);
      return;
    }
    job->plain = true;
    job->plain_reason = reason;
    job->has_rectified_left = want_left && geometry_.maps != nullptr;
  }
  stats_.set_disparity_source(job->plain ? protocol::DisparitySource::kNone : used);
  stats_.set_focus(focus);

  protocol::FrameMeta& base = job->base;
  base.capture_sequence = f->sequence;
  base.capture_time_unix_ns = f->capture_time_unix_ns;
  base.width_px = w;
  base.height_px = h;
  base.config_generation = snap->generation;
  base.disparity_source = job->plain ? protocol::DisparitySource::kNone : used;
  base.plain = job->plain;
  base.plain_reason = job->plain_reason;
  base.content_hash = content_hash;
  base.focus = focus;
  base.stages = std::move(stages);
  job->wanted = std::move(wanted);
  publish_job(job);
}

Status FrameLoop::make_plain(const capture::CapturedFrame& f, const stereo::RectificationMaps* maps, Slot* slot,
                             bool want_left, std::vector<protocol::StageTiming>* stages) {
  const auto t = Clock::now();
  const int w = f.left.width(), h = f.left.height();
  ImageU8& out = slot->result.enhanced;
  if (maps) {
    if (Status s = remap_rgb_cpu(f.left.cview(), maps->left_x, maps->left_y, &out); !s) return s;
  } else {
    out.resize(w, h, 3);
    for (int y = 0; y < h; ++y) std::memcpy(out.row(y), f.left.row(y), static_cast<std::size_t>(w) * 3);
  }
  stages->push_back({"rectify", to_us(ms_since(t))});
  if (want_left) {
    ImageU8& l = slot->result.rectified_left;
    l.resize(w, h, 3);
    for (int y = 0; y < h; ++y) std::memcpy(l.row(y), out.row(y), static_cast<std::size_t>(w) * 3);
  }
  return Status::ok();
}

void FrameLoop::publish_job(Job* job) {
  std::lock_guard<std::mutex> lock(out_mu_);
  if (job->plain_reason == protocol::PlainReason::kDeadline) {
    if (!missing_deadline_)
      spdlog::warn("frame {}: the enhancement missed its deadline ({} ms after exposure): plain picture",
                   job->base.capture_sequence, static_cast<long long>(options_.deadline.count()));
    missing_deadline_ = true;
  } else if (!job->plain && missing_deadline_) {
    spdlog::info("frame {}: enhanced within the deadline again", job->base.capture_sequence);
    missing_deadline_ = false;
  }
  job->base.output_sequence = output_sequence_++;
  if (!to_encode_.push(job).accepted) {
    // Only when stopping (the queue is closed): it holds as many jobs as there are slots.
    if (!stop_.load()) spdlog::error("frame loop: the encoder queue refused a frame");
    in_flight_.fetch_sub(1);
    // The job lives in its slot: once the slot is back, the fail-safe or the
    // processing thread may take it and overwrite the job, so its frame is read first.
    capture::CapturedFrame* const frame = job->frame;
    free_slots_.push(job->slot);
    if (frame) free_.push(frame);
  }
}

namespace {
// The raw left and right views side by side (RGB8 both; a grey view is spread
// over the three channels).
void side_by_side(ImageView<const std::uint8_t> l, ImageView<const std::uint8_t> r, ImageU8* out) {
  const int w = l.width, h = l.height;
  out->resize(w + r.width, std::max(h, r.height), 3);
  for (int y = 0; y < out->height(); ++y) {
    std::uint8_t* row = out->row(y);
    for (int half = 0; half < 2; ++half) {
      const auto& v = half == 0 ? l : r;
      std::uint8_t* dst = row + static_cast<std::ptrdiff_t>(half == 0 ? 0 : w) * 3;
      if (y >= v.height) {
        std::memset(dst, 0, static_cast<std::size_t>(v.width) * 3);
        continue;
      }
      const std::uint8_t* src = v.row(y);
      if (v.channels == 3) {
        std::memcpy(dst, src, static_cast<std::size_t>(v.width) * 3);
      } else {
        for (int x = 0; x < v.width; ++x) dst[3 * x] = dst[3 * x + 1] = dst[3 * x + 2] = src[x * v.channels];
      }
    }
  }
}
}  // namespace

void FrameLoop::failsafe_publish(const capture::CapturedFrame& f, const PlainContext& ctx, Slot* slot) {
  const std::int64_t start_ns = capture::steady_now_ns();
  const auto wanted_at = Clock::now();
  std::vector<OutputKey> wanted = hub_.wanted(wanted_at);
  bool want_left = false;
  for (const auto& k : wanted) want_left = want_left || k.stream == protocol::StreamKind::kRawLeft;
  std::vector<protocol::StageTiming> stages;
  stages.push_back({"capture", to_us(f.source_ms)});
  stages.push_back({"queue", to_us(ms_between(f.capture_steady_ns, start_ns) - f.source_ms)});
  Status s = make_plain(f, ctx.maps.get(), slot, want_left, &stages);
  // The raw pair from this frame, copied now: the frame goes back before encoding.
  bool want_pair = false;
  for (const auto& k : wanted) want_pair = want_pair || k.stream == protocol::StreamKind::kRawPair;
  if (want_pair && !f.right.empty())
    side_by_side(f.left.cview(), f.right.cview(), &slot->result.raw_pair);
  else
    slot->result.raw_pair.resize(0, 0, 3);
  if (!s) {
    spdlog::error("plain picture: {}", s.message());
    stats_.frame_failed();
    in_flight_.fetch_sub(1);
    free_slots_.push(slot);
    return;
  }
  Job* job = &slot->job;
  *job = Job();
  job->frame = nullptr;  // the pictures are copies: the frame goes back at once
  job->slot = slot;
  job->wanted_at = wanted_at;
  job->capture_steady_ns = f.capture_steady_ns;
  job->plain = true;
  job->plain_reason = protocol::PlainReason::kDeadline;
  job->has_rectified_left = want_left;  // the raw stream is the plain picture (rectified where the maps are)
  stats_.set_disparity_source(protocol::DisparitySource::kNone);
  protocol::FrameMeta& base = job->base;
  base.capture_sequence = f.sequence;
  base.capture_time_unix_ns = f.capture_time_unix_ns;
  base.width_px = f.left.width();
  base.height_px = f.left.height();
  base.config_generation = ctx.generation;
  base.disparity_source = protocol::DisparitySource::kNone;
  base.plain = true;
  base.plain_reason = protocol::PlainReason::kDeadline;
  base.content_hash = content_sample_hash(f.left.cview());
  base.focus = ctx.focus;
  base.stages = std::move(stages);
  job->wanted = std::move(wanted);
  publish_job(job);
}

void FrameLoop::failsafe_main() {
  std::unique_lock<std::mutex> lock(out_mu_);
  while (!stop_.load()) {
    beat(kFailsafeBeat);
    if (!enhancing_ || enhancing_taken_) {
      out_cv_.wait_for(lock, std::chrono::milliseconds(200));
      continue;
    }
    if (Clock::now() < enhancing_deadline_) {
      // In steps of at most 200 ms: every turn is a beat, however long the deadline.
      out_cv_.wait_until(lock, std::min(enhancing_deadline_, Clock::now() + std::chrono::milliseconds(200)));
      continue;
    }
    // Past the deadline and still enhancing: this frame goes out plain.
    capture::CapturedFrame* const late = enhancing_;
    const PlainContext ctx = enhancing_ctx_;
    auto still_late = [&] { return enhancing_ == late && !stop_.load(); };
    Slot* slot = nullptr;
    while (!slot && still_late()) {
      beat(kFailsafeBeat);
      lock.unlock();
      free_slots_.pop(&slot, std::chrono::milliseconds(20));
      lock.lock();
    }
    if (!slot) continue;
    if (!still_late() || enhancing_taken_) {
      free_slots_.push(slot);
      continue;
    }
    enhancing_taken_ = true;
    failsafe_busy_ = true;
    lock.unlock();
    failsafe_publish(*late, ctx, slot);
    lock.lock();
    failsafe_busy_ = false;
    out_cv_.notify_all();
    // While the enhancement is still busy, every newer frame goes out plain too.
    while (still_late()) {
      beat(kFailsafeBeat);
      slot = nullptr;
      lock.unlock();
      free_slots_.pop(&slot, std::chrono::milliseconds(20));
      lock.lock();
      if (!slot) continue;
      if (!still_late()) {
        free_slots_.push(slot);
        break;
      }
      failsafe_busy_ = true;
      lock.unlock();
      capture::CapturedFrame* f = nullptr;
      if (ready_.pop(&f, std::chrono::milliseconds(20))) {
        failsafe_publish(*f, ctx, slot);
        free_.push(f);
      } else {
        free_slots_.push(slot);
      }
      lock.lock();
      failsafe_busy_ = false;
      out_cv_.notify_all();
    }
  }
}

void FrameLoop::sleep_unless_stopping(std::int64_t ms) {
  const auto until = Clock::now() + std::chrono::milliseconds(ms);
  while (ms > 0 && !stop_.load() && Clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(5));
}

void FrameLoop::encode_main() {
  ImageU8 raw_pair;  // the raw pair's side-by-side picture, reused (resized only when the size changes)
  while (true) {
    beat(kEncodeBeat);
    Job* job = nullptr;
    if (!to_encode_.pop(&job, std::chrono::milliseconds(200))) {
      if (stop_.load()) return;
      continue;
    }
    sleep_unless_stopping(inject_encode_ms_.load());
    FrameResult& r = job->slot->result;
    const int w = job->base.width_px, h = job->base.height_px;
    std::vector<std::pair<OutputKey, OutputFramePtr>> outputs;
    double encode_ms_total = 0;
    for (const auto& k : job->wanted) {
      if (k.stream == protocol::StreamKind::kDisparity && !job->has_refined) continue;  // plain: no disparity
      // The raw pair: from the captured frame, or the fail-safe path's copy.
      const bool pair_from_frame = job->frame && !job->frame->right.empty();
      if (k.stream == protocol::StreamKind::kRawPair && !pair_from_frame && r.raw_pair.width() == 0) continue;
      auto o = std::make_shared<OutputFrame>();
      o->meta = job->base;
      o->meta.stream = k.stream;
      o->meta.codec = k.codec;
      const auto t_enc = Clock::now();
      ImageView<const std::uint8_t> image = r.enhanced.cview();
      if (k.stream == protocol::StreamKind::kRawLeft)
        image = job->has_rectified_left || !job->frame ? r.rectified_left.cview() : job->frame->left.cview();
      if (k.stream == protocol::StreamKind::kRawPair) {
        if (pair_from_frame) side_by_side(job->frame->left.cview(), job->frame->right.cview(), &raw_pair);
        image = pair_from_frame ? raw_pair.cview() : r.raw_pair.cview();
        o->meta.width_px = static_cast<std::uint32_t>(image.width);
      }
      const char* stage = "encode";
      if (k.stream == protocol::StreamKind::kDisparity) {
        o->meta.pixel_format = protocol::PixelFormat::kDisparityF32;
        o->meta.row_stride_bytes = static_cast<std::uint32_t>(w * 4);
        pack_rows<float>(r.refined.cview(), o->payload);
        stage = "pack";
      } else if (k.codec == protocol::Codec::kRaw) {
        o->meta.pixel_format = protocol::PixelFormat::kRgb8;
        o->meta.row_stride_bytes = static_cast<std::uint32_t>(image.width * 3);
        pack_rows<std::uint8_t>(image, o->payload);
        stage = "pack";
      } else if (k.codec == protocol::Codec::kH264) {
        o->meta.pixel_format = protocol::PixelFormat::kRgb8;
        o->meta.row_stride_bytes = 0;
#if defined(DEPTHCUE_WITH_H264)
        Encoders::H264Output* slot = nullptr;
        codec::H264Encoder* enc = encoders_->h264_for(k, image.width, image.height, &slot);
        if (enc == nullptr) continue;
        // output_sequence rises by one per published frame: the access unit's pts.
        Status e = enc->encode(image, static_cast<std::int64_t>(job->base.output_sequence), &slot->unit);
        if (!e.is_ok()) {
          spdlog::error("H.264 encode: {}", e.message());
          slot->encoder.reset();  // a fresh stream (IDR) on the next frame
          continue;
        }
        o->payload = std::move(slot->unit.bytes);
        o->meta.keyframe = slot->unit.keyframe;
#else
        continue;  // not offered: capabilities list no H.264 in this build
#endif
      } else {
        o->meta.pixel_format = protocol::PixelFormat::kRgb8;
        o->meta.row_stride_bytes = 0;
#if defined(DEPTHCUE_WITH_CODEC)
        Status e = encoders_->jpeg.encode(image, k.jpeg_quality, o->payload);
        if (!e.is_ok()) {
          spdlog::error("JPEG encode: {}", e.message());
          continue;
        }
#else
        continue;  // not offered: capabilities list no JPEG in this build
#endif
      }
      const double enc_ms = ms_since(t_enc);
      encode_ms_total += enc_ms;
      o->meta.stages.push_back({stage, to_us(enc_ms)});
      o->meta.payload_bytes = static_cast<std::uint32_t>(o->payload.size());
      outputs.emplace_back(k, std::move(o));
    }
    (void)h;
#if defined(DEPTHCUE_WITH_H264)
    // Close the encoders of outputs nobody wanted this frame (their streams
    // broke off: a later subscriber starts on a fresh one).
    auto& h264 = encoders_->h264;
    h264.erase(std::remove_if(h264.begin(), h264.end(), [](const Encoders::H264Output& e) { return !e.used; }),
               h264.end());
    for (auto& e : h264) e.used = false;
#endif
    hub_.publish(outputs, job->wanted_at);
    frames_published_.fetch_add(1);
    if (job->has_matched && job->frame) {
      // The matcher's bad-2.0 over every pixel with ground truth (a rejected pixel is bad).
      const double bad = stereo::bad_rate(r.matched, job->frame->ground_truth, 2.0f);
      stats_.set_disparity_quality(bad < 0 ? -1.0 : 100.0 * bad);
    }
    std::vector<protocol::StageTiming> stages = std::move(job->base.stages);
    stages.push_back({"encode", to_us(encode_ms_total)});
    const double latency = ms_between(job->capture_steady_ns, capture::steady_now_ns());
    stats_.frame_processed(stages, latency, job->plain);
    if (job->plain_reason == protocol::PlainReason::kDeadline) stats_.frame_deadline_missed();
    in_flight_.fetch_sub(1);
    // The job lives in its slot: once the slot is back, the fail-safe or the
    // processing thread may take it and overwrite the job, so its frame is read first.
    capture::CapturedFrame* const frame = job->frame;
    free_slots_.push(job->slot);
    if (frame) free_.push(frame);
  }
}

}  // namespace depthcue::device
