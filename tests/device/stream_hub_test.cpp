// The stream hub: per-subscription bounded queues (latest frame wins), memory
// accounting, rate limits, max_frames, cancellation.
#include "depthcue/device/stream_hub.h"

#include <gtest/gtest.h>

namespace depthcue::device {
namespace {

using Clock = Subscription::Clock;

OutputFramePtr frame(std::uint64_t seq, std::size_t bytes) {
  auto f = std::make_shared<OutputFrame>();
  f->meta.output_sequence = seq;
  f->payload.assign(bytes, 1);
  return f;
}

std::shared_ptr<Subscription> make_sub(StreamHub& hub, protocol::SubscribeOptions o, int* wakes = nullptr) {
  EXPECT_TRUE(protocol::normalise(&o).is_ok());
  auto s = std::make_shared<Subscription>(1, o, [wakes] { if (wakes) ++*wakes; }, nullptr, hub.accounting());
  hub.add(s);
  return s;
}

TEST(StreamHub, ASlowSubscriberKeepsOnlyTheLatestFrames) {
  StreamHub hub;
  protocol::SubscribeOptions o;
  o.queue_depth = 2;
  int wakes = 0;
  auto s = make_sub(hub, o, &wakes);
  const OutputKey k = s->key();
  const auto now = Clock::now();
  for (std::uint64_t i = 0; i < 5; ++i) hub.publish({{k, frame(i, 1000)}}, now);
  EXPECT_EQ(5, wakes);
  EXPECT_EQ(3u, s->dropped());
  EXPECT_EQ(2000u, hub.accounting()->bytes.load());
  EXPECT_EQ(2000u, hub.accounting()->max_bytes.load());
  EXPECT_EQ(3u, hub.accounting()->dropped.load());
  OutputFramePtr f;
  ASSERT_TRUE(s->take(&f));
  EXPECT_EQ(3u, f->meta.output_sequence);  // the oldest two of five... were dropped first
  ASSERT_TRUE(s->take(&f));
  EXPECT_EQ(4u, f->meta.output_sequence);
  EXPECT_FALSE(s->take(&f));
  EXPECT_EQ(0u, hub.accounting()->bytes.load());
  const auto st = s->statistics();
  EXPECT_EQ(3u, st.frames_dropped);
  EXPECT_EQ(2u, st.queue_depth);
}

TEST(StreamHub, SubscribersOfOneStreamShareOneEncodedFrame) {
  StreamHub hub;
  protocol::SubscribeOptions o;
  auto a = make_sub(hub, o);
  auto b = make_sub(hub, o);
  protocol::SubscribeOptions j;
  j.codec = protocol::Codec::kJpeg;
  j.jpeg_quality = 70;
  auto c = make_sub(hub, j);
  const auto keys = hub.wanted(Clock::now());
  ASSERT_EQ(2u, keys.size());  // raw once, JPEG q70 once
  const auto shared = frame(1, 10);
  hub.publish({{a->key(), shared}}, Clock::now());
  OutputFramePtr fa, fb, fc;
  ASSERT_TRUE(a->take(&fa));
  ASSERT_TRUE(b->take(&fb));
  EXPECT_EQ(fa.get(), fb.get());  // the same bytes, not a copy
  EXPECT_FALSE(c->take(&fc));     // another codec: not offered this output
}

TEST(StreamHub, RateLimitAndMaxFrames) {
  StreamHub hub;
  protocol::SubscribeOptions o;
  o.max_rate_fps = 10;
  o.queue_depth = 16;
  auto s = make_sub(hub, o);
  const auto t0 = Clock::now();
  int offered = 0;
  for (int i = 0; i < 30; ++i) {  // 30 frames at 30 fps of (virtual) time
    const auto t = t0 + std::chrono::microseconds(i * 33333);
    if (!hub.wanted(t).empty()) ++offered;
    hub.publish({{s->key(), frame(static_cast<std::uint64_t>(i), 1)}}, t);
  }
  EXPECT_EQ(10, offered);
  protocol::SubscribeOptions m;
  m.max_frames = 2;
  auto once = std::make_shared<Subscription>(2, [&] { protocol::normalise(&m); return m; }(), nullptr, nullptr,
                                             hub.accounting());
  for (int i = 0; i < 5; ++i)
    if (once->due(Clock::now())) once->offer(frame(static_cast<std::uint64_t>(i), 1), Clock::now());
  OutputFramePtr f;
  EXPECT_FALSE(once->finished());
  ASSERT_TRUE(once->take(&f));
  ASSERT_TRUE(once->take(&f));
  EXPECT_FALSE(once->take(&f));
  EXPECT_TRUE(once->finished());
}

TEST(StreamHub, CancelReleasesTheWaitingFrames) {
  StreamHub hub;
  protocol::SubscribeOptions o;
  o.queue_depth = 4;
  auto s = make_sub(hub, o);
  for (int i = 0; i < 4; ++i) hub.publish({{s->key(), frame(static_cast<std::uint64_t>(i), 500)}}, Clock::now());
  EXPECT_EQ(2000u, hub.accounting()->bytes.load());
  s->cancel();
  EXPECT_EQ(0u, hub.accounting()->bytes.load());
  EXPECT_FALSE(s->due(Clock::now()));
  hub.publish({{s->key(), frame(9, 500)}}, Clock::now());
  OutputFramePtr f;
  EXPECT_FALSE(s->take(&f));
  hub.remove(s.get());
  EXPECT_EQ(0u, hub.size());
}

// Camera lost: every subscription is offered a stale copy of its output's last
// frame once; one added during the stall gets it at once; a resume ends it.
TEST(StreamHub, StallOffersTheLastFrameMarkedStale) {
  StreamHub hub;
  protocol::SubscribeOptions o;
  o.queue_depth = 4;
  auto a = make_sub(hub, o);
  const OutputKey k = a->key();
  const auto now = Clock::now();
  hub.publish({{k, frame(7, 100)}}, now);
  OutputFramePtr f;
  ASSERT_TRUE(a->take(&f));
  EXPECT_FALSE(f->meta.stale);
  hub.broadcast_state(protocol::StreamStateKind::kStalled, "camera lost: test");
  EXPECT_TRUE(hub.stalled());
  ASSERT_TRUE(a->take(&f));
  EXPECT_TRUE(f->meta.stale);
  EXPECT_EQ(7u, f->meta.output_sequence);
  EXPECT_EQ(100u, f->payload.size());
  EXPECT_FALSE(a->take(&f)) << "one stale frame per stall";
  // A snapshot (max_frames 1) during the stall is answered and ends.
  protocol::SubscribeOptions snap = o;
  snap.max_frames = 1;
  auto b = make_sub(hub, snap);
  ASSERT_TRUE(b->take(&f));
  EXPECT_TRUE(f->meta.stale);
  EXPECT_TRUE(b->finished());
  // Another output has no last frame: nothing is offered (and nothing invented).
  protocol::SubscribeOptions d = o;
  d.stream = protocol::StreamKind::kDisparity;
  auto c = make_sub(hub, d);
  EXPECT_FALSE(c->take(&f));
  hub.broadcast_state(protocol::StreamStateKind::kResumed, "camera back");
  EXPECT_FALSE(hub.stalled());
  auto e = make_sub(hub, o);
  EXPECT_FALSE(e->take(&f)) << "no stale frame once resumed";
  hub.publish({{k, frame(8, 100)}}, now + std::chrono::seconds(1));
  ASSERT_TRUE(a->take(&f));
  EXPECT_FALSE(f->meta.stale);
  EXPECT_EQ(8u, f->meta.output_sequence);
}

// H.264: a subscription is offered nothing before its output's first keyframe
// (not counted against max_frames), then every frame; a stall offers no stale
// repeat (an access unit sent twice is no picture); subscriptions with other
// H.264 settings want another output.
TEST(StreamHub, H264StartsOnAKeyframeAndIsNeverRepeatedStale) {
  StreamHub hub;
  protocol::SubscribeOptions o;
  o.codec = protocol::Codec::kH264;
  o.queue_depth = 16;
  o.max_frames = 3;
  int stalls = 0;
  protocol::SubscribeOptions norm = o;
  ASSERT_TRUE(protocol::normalise(&norm).is_ok());
  auto a = std::make_shared<Subscription>(
      1, norm, [] {},
      [&](protocol::StreamStateKind st, const std::string&) { stalls += st == protocol::StreamStateKind::kStalled; },
      hub.accounting());
  hub.add(a);
  protocol::SubscribeOptions other = o;
  other.h264_bitrate_kbps = 5000;
  auto b = make_sub(hub, other);
  EXPECT_FALSE(a->key() == b->key());
  EXPECT_EQ(2u, hub.wanted(Clock::now()).size());
  const OutputKey k = a->key();
  auto at = [](std::uint64_t seq, bool key) {
    auto f = std::make_shared<OutputFrame>();
    f->meta.output_sequence = seq;
    f->meta.keyframe = key;
    f->payload.assign(50, 1);
    return OutputFramePtr(f);
  };
  const auto now = Clock::now();
  hub.publish({{k, at(0, false)}}, now);
  hub.publish({{k, at(1, false)}}, now);
  OutputFramePtr f;
  EXPECT_FALSE(a->take(&f)) << "nothing before a keyframe";
  EXPECT_TRUE(a->wants_more());
  hub.publish({{k, at(2, true)}}, now);
  hub.publish({{k, at(3, false)}}, now);
  ASSERT_TRUE(a->take(&f));
  EXPECT_EQ(2u, f->meta.output_sequence);
  ASSERT_TRUE(a->take(&f));
  EXPECT_EQ(3u, f->meta.output_sequence);
  hub.broadcast_state(protocol::StreamStateKind::kStalled, "camera lost: test");
  EXPECT_EQ(1, stalls);
  EXPECT_FALSE(a->take(&f)) << "no stale H.264 frame";
  hub.broadcast_state(protocol::StreamStateKind::kResumed, "camera back");
  hub.publish({{k, at(4, false)}}, now);
  ASSERT_TRUE(a->take(&f));
  EXPECT_EQ(4u, f->meta.output_sequence);
  EXPECT_FALSE(a->wants_more()) << "max_frames counts the frames from the keyframe on";
  EXPECT_FALSE(b->take(&f)) << "other settings: another output";
}

// Frames still queued at a stall would reach the client after the STALLED record
// (control goes first): they are dropped, counted, and the stale copy of the last
// one is all that follows.
TEST(StreamHub, AStallDropsTheFramesStillQueued) {
  StreamHub hub;
  protocol::SubscribeOptions o;
  o.queue_depth = 4;
  auto a = make_sub(hub, o);
  const OutputKey k = a->key();
  const auto now = Clock::now();
  for (std::uint64_t i = 0; i < 3; ++i) hub.publish({{k, frame(10 + i, 100)}}, now + std::chrono::seconds(i));
  EXPECT_EQ(300u, a->queued_bytes());
  hub.broadcast_state(protocol::StreamStateKind::kStalled, "camera lost: test");
  OutputFramePtr f;
  ASSERT_TRUE(a->take(&f));
  EXPECT_TRUE(f->meta.stale) << "no live frame after the stall";
  EXPECT_EQ(12u, f->meta.output_sequence) << "the stale copy repeats the last good frame";
  EXPECT_FALSE(a->take(&f));
  EXPECT_EQ(3u, a->dropped());
  EXPECT_EQ(3u, a->statistics().frames_dropped);
  EXPECT_EQ(0u, hub.accounting()->bytes.load());
}

// The hub keeps the last frame only of outputs a current subscription wants.
TEST(StreamHub, LastFramesOfOutputsNobodyWantsAreReleased) {
  StreamHub hub;
  protocol::SubscribeOptions raw;
  auto a = make_sub(hub, raw);
  protocol::SubscribeOptions jpeg;
  jpeg.codec = protocol::Codec::kJpeg;
  jpeg.jpeg_quality = 70;
  auto j = make_sub(hub, jpeg);
  const auto now = Clock::now();
  const auto jf = frame(1, 10);
  hub.publish({{a->key(), frame(1, 10)}, {j->key(), jf}}, now);
  EXPECT_GT(jf.use_count(), 1) << "kept (and queued)";
  OutputFramePtr f;
  ASSERT_TRUE(j->take(&f));
  f.reset();
  j->cancel();
  hub.remove(j.get());
  hub.publish({{a->key(), frame(2, 10)}}, now + std::chrono::seconds(1));
  EXPECT_EQ(jf.use_count(), 1) << "the JPEG frame nobody subscribes to any more is released";
  hub.broadcast_state(protocol::StreamStateKind::kStalled, "camera lost: test");
  auto j2 = make_sub(hub, jpeg);
  EXPECT_FALSE(j2->take(&f)) << "no stale frame of a released output";
}

}  // namespace
}  // namespace depthcue::device
