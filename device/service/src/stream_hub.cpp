#include "depthcue/device/stream_hub.h"

#include <algorithm>

namespace depthcue::device {

void QueueAccounting::add(const OutputFrame* frame) {
  std::lock_guard<std::mutex> lock(mu_);
  if (++queued_[frame] > 1) return;
  const std::uint64_t now = bytes.fetch_add(frame->payload.size()) + frame->payload.size();
  if (now > max_bytes.load()) max_bytes.store(now);
}

void QueueAccounting::sub(const OutputFrame* frame) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = queued_.find(frame);
  if (it == queued_.end()) return;
  if (--it->second > 0) return;
  queued_.erase(it);
  bytes.fetch_sub(frame->payload.size());
}

Subscription::Subscription(std::uint32_t id, const protocol::SubscribeOptions& options, std::function<void()> wake,
                           std::function<void(protocol::StreamStateKind, const std::string&)> on_state,
                           std::shared_ptr<QueueAccounting> accounting)
    : id_(id),
      options_(options),
      wake_(std::move(wake)),
      on_state_(std::move(on_state)),
      accounting_(std::move(accounting)),
      queue_(static_cast<std::size_t>(options.queue_depth), OverflowPolicy::kDropOldest) {}

Subscription::~Subscription() { cancel(); }

OutputKey Subscription::key() const {
  OutputKey k;
  k.stream = options_.stream;
  k.codec = options_.codec;
  k.jpeg_quality = options_.codec == protocol::Codec::kJpeg ? options_.jpeg_quality : 0;
  if (options_.codec == protocol::Codec::kH264) {
    k.h264_bitrate_kbps = options_.h264_bitrate_kbps;
    k.h264_vbv_buffer_kbit = options_.h264_vbv_buffer_kbit;
    k.h264_refresh_frames = options_.h264_refresh_frames;
  }
  return k;
}

bool Subscription::wants_more() const {
  if (cancelled_.load()) return false;
  std::lock_guard<std::mutex> lock(mu_);
  return !(options_.max_frames > 0 && offered_ >= options_.max_frames);
}

bool Subscription::due(Clock::time_point now) const {
  if (cancelled_.load()) return false;
  std::lock_guard<std::mutex> lock(mu_);
  if (options_.max_frames > 0 && offered_ >= options_.max_frames) return false;
  if (options_.max_rate_fps > 0 && offered_any_) {
    // 5 % slack, so that a 10 fps limit on a 30 fps stream takes every third
    // frame despite jitter instead of every fourth.
    const auto interval = std::chrono::duration<double>(0.95 / options_.max_rate_fps);
    if (now - last_offer_ < interval) return false;
  }
  return true;
}

void Subscription::offer(const OutputFramePtr& frame, Clock::time_point now) {
  if (cancelled_.load()) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (options_.codec == protocol::Codec::kH264 && !have_keyframe_) {
      if (!frame->meta.keyframe) return;  // undecodable before it: not offered, not counted
      have_keyframe_ = true;
    }
    last_offer_ = now;
    offered_any_ = true;
    ++offered_;
  }
  auto r = queue_.push(frame);
  if (r.dropped) {  // first the frame that made room, so the high-water mark is exact
    accounting_->sub(r.dropped->get());
    accounting_->dropped.fetch_add(1);
  }
  if (r.accepted) accounting_->add(frame.get());
  if (wake_) wake_();
}

void Subscription::state_changed(protocol::StreamStateKind state, const std::string& reason) {
  if (!cancelled_.load() && on_state_) on_state_(state, reason);
}

void Subscription::drop_queued() {
  OutputFramePtr f;
  while (queue_.try_pop(&f)) {
    accounting_->sub(f.get());
    accounting_->dropped.fetch_add(1);
    dropped_at_stall_.fetch_add(1);
  }
}

bool Subscription::take(OutputFramePtr* frame) {
  if (!queue_.try_pop(frame)) return false;
  accounting_->sub(frame->get());
  return true;
}

void Subscription::sent(std::uint64_t bytes) {
  frames_sent_.fetch_add(1);
  bytes_sent_.fetch_add(bytes);
}

bool Subscription::finished() const {
  std::lock_guard<std::mutex> lock(mu_);
  return options_.max_frames > 0 && offered_ >= options_.max_frames && queue_.size() == 0;
}

void Subscription::cancel() {
  if (cancelled_.exchange(true)) return;
  OutputFramePtr f;
  while (queue_.try_pop(&f)) accounting_->sub(f.get());
  queue_.close();
}

protocol::SubscriptionStatistics Subscription::statistics() const {
  protocol::SubscriptionStatistics s;
  s.subscription_id = id_;
  s.stream = options_.stream;
  s.codec = options_.codec;
  s.frames_sent = frames_sent_.load();
  s.frames_dropped = dropped();
  s.bytes_sent = bytes_sent_.load();
  s.queued_frames = static_cast<std::uint32_t>(queue_.size());
  s.queue_depth = static_cast<std::uint32_t>(queue_.capacity());
  return s;
}

std::uint64_t Subscription::queued_bytes() const {
  std::uint64_t n = 0;
  queue_.for_each([&](const OutputFramePtr& f) { n += f->payload.size(); });
  return n;
}

StreamHub::StreamHub() : accounting_(std::make_shared<QueueAccounting>()) {}

namespace {
std::string describe_h264(const OutputKey& k) {
  return std::string(protocol::to_string(k.stream)) + " " + std::to_string(k.h264_bitrate_kbps) + " kbit/s, VBV " +
         std::to_string(k.h264_vbv_buffer_kbit) + " kbit, refresh " + std::to_string(k.h264_refresh_frames);
}
}  // namespace

Status StreamHub::reserve(const std::shared_ptr<Subscription>& s, int max_jpeg_outputs, int max_h264_outputs) {
  const OutputKey want = s->key();
  std::lock_guard<std::mutex> lock(mu_);
  if (want.codec == protocol::Codec::kH264) {
    std::vector<OutputKey> h264;
    auto note = [&](const std::shared_ptr<Subscription>& o) {
      const OutputKey k = o->key();
      if (k.codec == protocol::Codec::kH264 && std::find(h264.begin(), h264.end(), k) == h264.end()) h264.push_back(k);
    };
    for (const auto& o : subs_) note(o);
    for (const auto& o : reserved_) note(o);
    if (std::find(h264.begin(), h264.end(), want) == h264.end() &&
        static_cast<int>(h264.size()) >= max_h264_outputs) {
      std::string in_use;
      for (const auto& k : h264) in_use += (in_use.empty() ? "" : "; ") + describe_h264(k);
      return {StatusCode::kUnavailable,
              "subscribe.h264_bitrate_kbps = " + std::to_string(want.h264_bitrate_kbps) +
                  ": the device already runs " + std::to_string(h264.size()) + " H.264 encoders (at most " +
                  std::to_string(max_h264_outputs) + "); in use, which a subscription shares by asking the same: " +
                  in_use};
    }
  }
  if (want.codec == protocol::Codec::kJpeg) {
    std::vector<OutputKey> jpeg;
    auto note = [&](const std::shared_ptr<Subscription>& o) {
      const OutputKey k = o->key();
      if (k.codec == protocol::Codec::kJpeg && std::find(jpeg.begin(), jpeg.end(), k) == jpeg.end()) jpeg.push_back(k);
    };
    for (const auto& o : subs_) note(o);
    for (const auto& o : reserved_) note(o);
    if (std::find(jpeg.begin(), jpeg.end(), want) == jpeg.end() &&
        static_cast<int>(jpeg.size()) >= max_jpeg_outputs) {
      std::string in_use;
      for (const auto& k : jpeg)
        if (k.stream == want.stream) in_use += (in_use.empty() ? "" : ", ") + std::to_string(k.jpeg_quality);
      return {StatusCode::kUnavailable,
              "subscribe.jpeg_quality = " + std::to_string(want.jpeg_quality) + ": the device already encodes " +
                  std::to_string(jpeg.size()) + " distinct JPEG outputs (at most " + std::to_string(max_jpeg_outputs) +
                  ")" + (in_use.empty() ? "" : "; this stream's qualities in use, which a subscription shares: " + in_use)};
    }
  }
  reserved_.push_back(s);
  return Status::ok();
}

void StreamHub::add(const std::shared_ptr<Subscription>& s) {
  std::lock_guard<std::mutex> lock(mu_);
  reserved_.erase(std::remove(reserved_.begin(), reserved_.end(), s), reserved_.end());
  subs_.push_back(s);
  // Under the hub's lock, so a subscription is told of a stall exactly once: here,
  // or by the broadcast if it comes later.
  if (stalled_) {
    s->state_changed(protocol::StreamStateKind::kStalled, stall_reason_);
    offer_stale_locked(s, Subscription::Clock::now());
  }
}

OutputFramePtr StreamHub::stale_frame_locked(const OutputKey& key) {
  for (const auto& e : stale_)
    if (e.first == key) return e.second;
  if (key.codec == protocol::Codec::kH264) return nullptr;  // no repeat of an access unit (see the header)
  for (const auto& e : last_)
    if (e.first == key && e.second) {
      auto copy = std::make_shared<OutputFrame>(*e.second);
      copy->meta.stale = true;
      stale_.emplace_back(key, copy);
      return copy;
    }
  return nullptr;
}

void StreamHub::offer_stale_locked(const std::shared_ptr<Subscription>& s, Subscription::Clock::time_point now) {
  if (!s->wants_more()) return;
  if (OutputFramePtr f = stale_frame_locked(s->key())) s->offer(f, now);
}

void StreamHub::remove(const Subscription* s) {
  std::lock_guard<std::mutex> lock(mu_);
  subs_.erase(std::remove_if(subs_.begin(), subs_.end(), [&](const auto& p) { return p.get() == s; }), subs_.end());
  reserved_.erase(std::remove_if(reserved_.begin(), reserved_.end(), [&](const auto& p) { return p.get() == s; }),
                  reserved_.end());
}

std::vector<OutputKey> StreamHub::wanted(Subscription::Clock::time_point now) const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<OutputKey> keys;
  for (const auto& s : subs_) {
    if (!s->due(now)) continue;
    const OutputKey k = s->key();
    if (std::find(keys.begin(), keys.end(), k) == keys.end()) keys.push_back(k);
  }
  return keys;
}

void StreamHub::publish(const std::vector<std::pair<OutputKey, OutputFramePtr>>& outputs,
                        Subscription::Clock::time_point now) {
  std::lock_guard<std::mutex> lock(mu_);
  for (const auto& s : subs_) {
    if (!s->due(now)) continue;
    const OutputKey k = s->key();
    for (const auto& o : outputs)
      if (o.first == k && o.second) {
        s->offer(o.second, now);
        break;
      }
  }
  for (const auto& o : outputs) {
    if (!o.second) continue;
    auto it = std::find_if(last_.begin(), last_.end(), [&](const auto& e) { return e.first == o.first; });
    if (it == last_.end()) last_.push_back(o);
    else it->second = o.second;
  }
  // Keep the last frame only of outputs some subscription still wants (a client
  // trying many JPEG qualities must not leave a frame behind for each).
  last_.erase(std::remove_if(last_.begin(), last_.end(),
                             [&](const auto& e) {
                               return std::none_of(subs_.begin(), subs_.end(),
                                                   [&](const auto& s) { return s->key() == e.first; });
                             }),
              last_.end());
  // A frame published while stalled would be a camera that came back before the
  // kResumed broadcast; it is live, so the stall's stale copies are outdated.
  stale_.clear();
}

void StreamHub::broadcast_state(protocol::StreamStateKind state, const std::string& reason) {
  std::lock_guard<std::mutex> lock(mu_);
  if (state == protocol::StreamStateKind::kStalled)
    for (const auto& s : subs_) s->drop_queued();
  for (const auto& s : subs_) s->state_changed(state, reason);
  if (state == protocol::StreamStateKind::kStalled) {
    stalled_ = true;
    stall_reason_ = reason;
    stale_.clear();
    const auto now = Subscription::Clock::now();
    for (const auto& s : subs_) offer_stale_locked(s, now);
  } else if (state == protocol::StreamStateKind::kResumed) {
    stalled_ = false;
    stale_.clear();
  }
}

bool StreamHub::stalled() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stalled_;
}

std::size_t StreamHub::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return subs_.size();
}

void StreamHub::set_sent_listener(SentListener l) {
  std::lock_guard<std::mutex> lock(mu_);
  sent_ = std::move(l);
}

void StreamHub::frame_sent(const protocol::FrameMeta& meta) const {
  SentListener l;
  {
    std::lock_guard<std::mutex> lock(mu_);
    l = sent_;
  }
  if (l) l(meta);
}

}  // namespace depthcue::device
