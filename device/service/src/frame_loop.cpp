#include "depthcue/device/frame_loop.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstring>

#if defined(DEPTHCUE_WITH_CODEC)
#include "depthcue/codec/jpeg.h"
#endif

namespace depthcue::device {

namespace proto = depthcue::protocol;
using Clock = std::chrono::steady_clock;

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "raw disparity frames are sent as the host's float32: little-endian only");

struct FrameLoop::Encoders {
#if defined(DEPTHCUE_WITH_CODEC)
  codec::JpegEncoder jpeg;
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

}  // namespace

FrameLoop::FrameLoop(std::unique_ptr<FrameSource> source, std::unique_ptr<DepthCuePipeline> pipeline,
                     std::unique_ptr<StereoStep> stereo, ConfigStore& config, StreamHub& hub,
                     StatisticsCollector& stats, EventSink events, FrameLoopOptions options)
    : source_(std::move(source)),
      pipeline_(std::move(pipeline)),
      stereo_(std::move(stereo)),
      config_(config),
      hub_(hub),
      stats_(stats),
      events_(std::move(events)),
      options_(options),
      info_(source_->info()),
      encoders_(std::make_unique<Encoders>()) {
  stats_.set_backend(pipeline_->name());
  stats_.set_capture_source(source_.get(), info_.kind);  // its camera counters in the statistics
}

FrameLoop::~FrameLoop() {
  stop();
  stats_.set_capture_source(nullptr, "");  // before source_ goes
}

void FrameLoop::emit(proto::Event e) {
  e.time_unix_ns = unix_now_ns();
  if (events_) events_(std::move(e));
}

Status FrameLoop::start() {
  stop_.store(false);
  for (int i = 0; i < 3; ++i) free_.push(std::make_unique<CapturedFrame>());
  Status s = source_->start();
  first_start_ok_ = s.is_ok();
  connected_.store(s.is_ok());
  stats_.set_camera_connected(s.is_ok());
  if (!s.is_ok()) spdlog::error("source {}: {} (retrying in the background)", info_.kind, s.message());
  capture_thread_ = std::thread([this] { capture_main(); });
  process_thread_ = std::thread([this] { process_main(); });
  return s;
}

void FrameLoop::stop() {
  if (stop_.exchange(true)) {
    if (capture_thread_.joinable()) capture_thread_.join();
    if (process_thread_.joinable()) process_thread_.join();
    return;
  }
  source_->interrupt();
  ready_.close();
  if (capture_thread_.joinable()) capture_thread_.join();
  if (process_thread_.joinable()) process_thread_.join();
  source_->stop();
}

bool FrameLoop::restart_source(std::chrono::milliseconds* backoff) {
  // Sleep in small steps so that stop() is prompt.
  const auto until = Clock::now() + *backoff;
  while (!stop_.load() && Clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(20));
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
    proto::Event e;
    e.kind = proto::Event::Kind::kCameraLost;
    e.text = lost_reason;
    emit(e);
  }
  while (!stop_.load()) {
    if (!connected_.load()) {
      if (!restart_source(&backoff)) continue;
      last_frame = Clock::now();
      connected_.store(true);  // provisionally: "back" is said at the first frame
    }
    std::unique_ptr<CapturedFrame> f;
    if (!free_.try_pop(&f)) f = std::make_unique<CapturedFrame>();
    Status s = source_->next(*f, std::chrono::milliseconds(200));
    if (stop_.load()) break;
    if (s.is_ok()) {
      last_frame = Clock::now();
      backoff = std::chrono::milliseconds(100);
      if (!was_connected) {
        was_connected = true;
        stats_.set_camera_connected(true);
        spdlog::info("camera back: {}", info_.description);
        proto::Event e;
        e.kind = proto::Event::Kind::kCameraBack;
        e.text = info_.description;
        emit(e);
        hub_.broadcast_state(proto::StreamStateKind::kResumed, "camera back");
      }
      stats_.frame_captured();
      auto r = ready_.push(std::move(f));
      if (r.dropped) {
        stats_.frames_dropped_before_processing(1);
        free_.push(std::move(*r.dropped));
      }
      continue;
    }
    free_.push(std::move(f));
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
      proto::Event e;
      e.kind = proto::Event::Kind::kCameraLost;
      e.text = reason;
      emit(e);
      hub_.broadcast_state(proto::StreamStateKind::kStalled, "camera lost: " + reason);
    }
  }
}

void FrameLoop::process_main() {
  while (!stop_.load()) {
    std::unique_ptr<CapturedFrame> f;
    if (!ready_.pop(&f, std::chrono::milliseconds(200))) continue;
    process_one(*f);
    free_.push(std::move(f));
  }
}

void FrameLoop::process_one(CapturedFrame& f) {
  const auto t_start = Clock::now();
  const std::int64_t start_ns = steady_now_ns();
  const auto snap = config_.current();
  const proto::DeviceConfig& cfg = snap->config;
  const int w = f.left.width(), h = f.left.height();

  std::vector<proto::StageTiming> stages;
  stages.push_back({"capture", to_us(f.source_ms)});
  stages.push_back({"queue", to_us(ms_between(f.capture_steady_ns, start_ns) - f.source_ms)});

  if (w != configured_w_ || h != configured_h_) {
    Status s = pipeline_->configure(w, h);
    if (!s.is_ok()) {
      spdlog::error("pipeline configure {}x{}: {}", w, h, s.message());
      stats_.frame_failed();
      return;
    }
    configured_w_ = w;
    configured_h_ = h;
    enhanced_.resize(w, h, 3);
    refined_.resize(w, h, 1);
  }

  // Disparity: the matcher, the source's ground truth, or none.
  proto::DisparitySource want = cfg.stereo.source;
  const bool has_pair = !f.right.empty() && f.right.width() == w && f.right.height() == h;
  const bool has_gt = !f.ground_truth.empty() && f.ground_truth.width() == w && f.ground_truth.height() == h;
  if (want == proto::DisparitySource::kAuto)
    want = (stereo_ && has_pair) ? proto::DisparitySource::kMatcher
                                 : (has_gt ? proto::DisparitySource::kGroundTruth : proto::DisparitySource::kNone);
  proto::DisparitySource used = want;
  std::string note;
  if (used == proto::DisparitySource::kMatcher && !(stereo_ && has_pair)) {
    note = stereo_ ? "the source delivers no right image" : "this build has no stereo matcher";
    used = has_gt ? proto::DisparitySource::kGroundTruth : proto::DisparitySource::kNone;
  }
  if (used == proto::DisparitySource::kGroundTruth && !has_gt) {
    note = "the source has no ground truth";
    used = proto::DisparitySource::kNone;
  }
  if (note != last_disparity_note_) {
    if (!note.empty())
      spdlog::warn("disparity: {} wanted, but {}: using {}", proto::to_string(cfg.stereo.source), note,
                   proto::to_string(used));
    last_disparity_note_ = note;
  }
  ImageView<const float> disparity;
  const auto t_stereo = Clock::now();
  if (used == proto::DisparitySource::kMatcher) {
    Status s = stereo_->compute(f.left.cview(), f.right.cview(), cfg.stereo, matched_);
    if (!s.is_ok()) {
      spdlog::error("stereo {}: {}", stereo_->name(), s.message());
      stats_.frame_failed();
      return;
    }
    disparity = matched_.cview();
  } else if (used == proto::DisparitySource::kGroundTruth) {
    disparity = f.ground_truth.cview();
  } else {
    if (no_disparity_.width() != w || no_disparity_.height() != h) {
      no_disparity_.resize(w, h, 1);
      no_disparity_.fill(-1.0f);
    }
    disparity = no_disparity_.cview();
  }
  stages.push_back({"stereo", to_us(ms_since(t_stereo))});
  stats_.set_disparity_source(used);

  // Depth cues. The camera model is the source's when it has one.
  Params params = cfg.params;
  if (info_.calibration) params.camera = *info_.calibration;
  FrameTimings timings;
  FrameInput in{f.left.cview(), disparity};
  const auto now = Clock::now();
  const std::vector<OutputKey> wanted = hub_.wanted(now);
  bool want_refined = false;
  for (const auto& k : wanted) want_refined = want_refined || k.stream == proto::StreamKind::kDisparity;
  FrameOutput out{enhanced_.view(), want_refined ? refined_.view() : ImageView<float>{}};
  Status s = pipeline_->process(in, params, out, &timings);
  if (!s.is_ok()) {
    spdlog::error("pipeline {}: {}", pipeline_->name(), s.message());
    stats_.frame_failed();
    return;
  }
  for (int i = 0; i < timings.count; ++i) stages.push_back({timings.stages[i].name, to_us(timings.stages[i].ms)});

  // Encode each wanted output once.
  proto::FrameMeta base;
  base.capture_sequence = f.sequence;
  base.output_sequence = output_sequence_++;
  base.capture_time_unix_ns = f.capture_time_unix_ns;
  base.width_px = w;
  base.height_px = h;
  base.config_generation = snap->generation;
  base.disparity_source = used;
  base.stages = stages;
  std::vector<std::pair<OutputKey, OutputFramePtr>> outputs;
  double encode_ms_total = 0;
  for (const auto& k : wanted) {
    auto o = std::make_shared<OutputFrame>();
    o->meta = base;
    o->meta.stream = k.stream;
    o->meta.codec = k.codec;
    const auto t_enc = Clock::now();
    ImageView<const std::uint8_t> image =
        k.stream == proto::StreamKind::kRawLeft ? f.left.cview() : enhanced_.cview();
    const char* stage = "encode";
    if (k.stream == proto::StreamKind::kDisparity) {
      o->meta.pixel_format = proto::PixelFormat::kDisparityF32;
      o->meta.row_stride_bytes = static_cast<std::uint32_t>(w * 4);
      pack_rows<float>(refined_.cview(), o->payload);
      stage = "pack";
    } else if (k.codec == proto::Codec::kRaw) {
      o->meta.pixel_format = proto::PixelFormat::kRgb8;
      o->meta.row_stride_bytes = static_cast<std::uint32_t>(w * 3);
      pack_rows<std::uint8_t>(image, o->payload);
      stage = "pack";
    } else {
      o->meta.pixel_format = proto::PixelFormat::kRgb8;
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
  hub_.publish(outputs, now);
  stages.push_back({"encode", to_us(encode_ms_total)});
  const double latency = ms_between(f.capture_steady_ns, steady_now_ns());
  (void)t_start;
  stats_.frame_processed(stages, latency);
}

}  // namespace depthcue::device
