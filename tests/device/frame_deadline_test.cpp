// The device's per-frame deadline (the fail-safe view) as a client sees it, over
// real loopback sockets with the host SDK: a stalled enhancement makes the
// device send the plain picture in its place, marked with its reason, counted,
// in order, on every stream; without a deadline the same stall is waited for.
// And the content hash every header carries: the documented grid, exactly.
#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <thread>

#include "depthcue/device/content_hash.h"
#include "depthcue/device/service.h"
#include "depthcue/capture/test_pattern_source.h"
#include "depthcue/host/device.h"

namespace depthcue::testing {
namespace {

using std::chrono::milliseconds;

// --- the content hash --------------------------------------------------------------

std::uint64_t fnv1a(const std::vector<std::uint8_t>& bytes) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (std::uint8_t b : bytes) {
    h ^= b;
    h *= 0x100000001b3ull;
  }
  return h;
}

ImageU8 pattern(int w, int h) {
  ImageU8 img(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) img.at(x, y, c) = static_cast<std::uint8_t>((x * 7 + y * 13 + c * 101) & 0xff);
  return img;
}

TEST(ContentHash, IsFnv1aOfTheDocumentedGrid) {
  const int w = 200, h = 100;
  ImageU8 img = pattern(w, h);
  // The grid of docs/PROTOCOL.md: 64 x 48 cell centres, rows top to bottom, R G B.
  std::vector<std::uint8_t> sample;
  for (int j = 0; j < 48; ++j)
    for (int i = 0; i < 64; ++i)
      for (int c = 0; c < 3; ++c) sample.push_back(img.at((2 * i + 1) * w / 128, (2 * j + 1) * h / 96, c));
  EXPECT_EQ(fnv1a(sample), device::content_sample_hash(img.cview()));
  // A pixel off the grid does not count, one on it does.
  const std::uint64_t before = device::content_sample_hash(img.cview());
  img.at(0, 0, 0) ^= 0xff;  // the first grid point is (1, 1)
  EXPECT_EQ(before, device::content_sample_hash(img.cview()));
  img.at(1, 1, 2) ^= 0x01;
  EXPECT_NE(before, device::content_sample_hash(img.cview()));
  // Smaller than the grid: every pixel. Empty: the offset basis.
  ImageU8 small = pattern(10, 5);
  std::vector<std::uint8_t> all;
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 10; ++x)
      for (int c = 0; c < 3; ++c) all.push_back(small.at(x, y, c));
  EXPECT_EQ(fnv1a(all), device::content_sample_hash(small.cview()));
  EXPECT_EQ(0xcbf29ce484222325ull, device::content_sample_hash(ImageView<const std::uint8_t>()));
}

// --- the deadline ------------------------------------------------------------------

struct Loop {
  std::unique_ptr<device::Service> svc;
  std::unique_ptr<host::Device> dev;
  std::unique_ptr<host::Subscription> enhanced, raw;

  explicit Loop(milliseconds deadline) {
    device::ServiceOptions o;
    o.listen = "tcp://127.0.0.1:0";
    o.discovery_port = -1;
    o.backend = Backend::kCpu;
    o.stereo = "none";
    o.frame_loop.deadline = deadline;
    capture::TestPatternConfig tp;
    tp.width = 96;
    tp.height = 64;
    tp.fps = 30;
    Status s;
    svc = device::Service::create(o, std::make_unique<capture::TestPatternSource>(tp), &s);
    if (!svc) throw std::runtime_error(s.to_string());
    if (!(s = svc->start())) throw std::runtime_error(s.to_string());
    host::ConnectOptions co;
    co.client_name = "frame-deadline-test";
    dev = host::Device::connect(svc->endpoint().uri(), co, &s);
    if (!dev) throw std::runtime_error(s.to_string());
    protocol::SubscribeOptions so;
    so.codec = protocol::Codec::kRaw;
    so.queue_depth = 8;
    enhanced = dev->subscribe(so, &s, 64);
    if (!enhanced) throw std::runtime_error(s.to_string());
    so.stream = protocol::StreamKind::kRawLeft;
    raw = dev->subscribe(so, &s, 64);
    if (!raw) throw std::runtime_error(s.to_string());
  }
  ~Loop() {
    raw.reset();
    enhanced.reset();
    dev.reset();
    if (svc) svc->stop();
  }
  static host::Frame next(host::Subscription& sub) {
    host::Frame f;
    if (!sub.next(&f, milliseconds(20000))) throw std::runtime_error("no frame within 20 s");
    return f;
  }
  // Plain frames come until the processor has started (seconds in a sanitizer
  // build): bounded in time, not in frames.
  static host::Frame next_enhanced(host::Subscription& sub) {
    host::Frame f = next(sub);
    for (const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
         f.meta.plain && std::chrono::steady_clock::now() < end;)
      f = next(sub);
    return f;
  }
  host::Frame first_enhanced() {
    host::Frame f = next_enhanced(*enhanced);
    if (f.meta.plain) throw std::runtime_error("no enhanced frame");
    return f;
  }
};

TEST(FrameDeadline, AStalledEnhancementSendsThePlainPictureInItsPlace) {
  // A deadline the enhancement of this small picture meets even in a sanitizer
  // build on a busy machine (where it takes over 100 ms), far below the stall.
  Loop l(milliseconds(500));
  host::Frame f = l.first_enhanced();
  EXPECT_EQ(protocol::PlainReason::kNone, f.meta.plain_reason);
  // Each enhancement now waits 3 s before it starts: far past the deadline.
  l.svc->inject_delays(milliseconds(3000), milliseconds(0));
  std::map<std::uint64_t, std::uint64_t> hash_of;  // output_sequence -> content_hash, enhanced stream
  std::uint64_t last_out = f.meta.output_sequence, last_cap = f.meta.capture_sequence;
  int deadline_plain = 0;
  for (int i = 0; i < 400 && deadline_plain < 20; ++i) {
    f = Loop::next(*l.enhanced);
    EXPECT_GT(f.meta.output_sequence, last_out) << "in order";
    EXPECT_GT(f.meta.capture_sequence, last_cap) << "frames never go backwards";
    last_out = f.meta.output_sequence;
    last_cap = f.meta.capture_sequence;
    hash_of[f.meta.output_sequence] = f.meta.content_hash;
    if (f.meta.plain) {
      EXPECT_EQ(protocol::PlainReason::kDeadline, f.meta.plain_reason) << "frame " << f.meta.output_sequence;
      EXPECT_EQ(protocol::DisparitySource::kNone, f.meta.disparity_source);
      deadline_plain += f.meta.plain_reason == protocol::PlainReason::kDeadline;
    }
  }
  // The picture went on at the camera's pace while every enhancement was stuck.
  EXPECT_GE(deadline_plain, 20);
  // Every stream carries the camera picture's hash of the same frame (compared while
  // the raw stream's queue still holds frames of the stall).
  int compared = 0;
  host::Frame r;
  while (l.raw->next(&r, milliseconds(0))) {
    auto it = hash_of.find(r.meta.output_sequence);
    if (it == hash_of.end()) continue;
    EXPECT_EQ(it->second, r.meta.content_hash) << "frame " << r.meta.output_sequence;
    ++compared;
  }
  EXPECT_GT(compared, 0);
  l.svc->inject_delays(milliseconds(0), milliseconds(0));
  f = Loop::next_enhanced(*l.enhanced);
  EXPECT_FALSE(f.meta.plain) << "no enhanced frame after the stall";
  const protocol::Statistics st = l.svc->statistics();
  EXPECT_GE(st.frames_deadline_missed, 20u);
  EXPECT_GE(st.frames_plain, st.frames_deadline_missed);
  EXPECT_EQ(0u, st.frames_failed);
}

TEST(FrameDeadline, WithoutADeadlineASlowEnhancementIsWaitedFor) {
  Loop l(milliseconds(0));
  host::Frame f = l.first_enhanced();
  l.svc->inject_delays(milliseconds(300), milliseconds(0));
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(Loop::next(*l.enhanced).meta.plain) << "frame " << i;
  l.svc->inject_delays(milliseconds(0), milliseconds(0));
  EXPECT_EQ(0u, l.svc->statistics().frames_deadline_missed);
}

}  // namespace
}  // namespace depthcue::testing
