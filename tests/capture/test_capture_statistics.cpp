// The capture counters on their way to a client, without a camera: a
// FrameSource's statistics() into the service's StatisticsCollector (with the
// camera-lost / camera-back counts), and through the protocol adapter (every
// field survives to_proto / from_proto, as the host SDK receives it).
#include <gtest/gtest.h>

#include <mutex>

#include "depthcue/capture/frame_source.h"
#include "depthcue/device/statistics.h"
#include "depthcue/protocol/adapter.h"

namespace depthcue::device {
namespace {


class CountingSource final : public capture::FrameSource {
 public:
  capture::SourceInfo info() const override { return {}; }
  Status start() override { return Status::ok(); }
  Status next(capture::CapturedFrame&, std::chrono::milliseconds) override { return {StatusCode::kTimeout, "none"}; }
  void interrupt() override {}
  void stop() override {}
  bool statistics(capture::CaptureStatistics* out) const override {
    std::lock_guard<std::mutex> lock(mu);
    *out = stats;
    return true;
  }
  mutable std::mutex mu;
  capture::CaptureStatistics stats;
};

capture::CaptureStatistics sample() {
  capture::CaptureStatistics c;
  capture::CaptureStreamStatistics l, r;
  l.role = "left";
  l.name = "Aravis-Fake-LEFT01";
  l.frames_received = 101;
  l.frames_failed = 7;
  l.frames_missing = 3;
  l.frames_underrun = 2;
  l.frames_rejected = 1;
  l.frames_unpaired = 4;
  l.packets_missing = 55;
  l.packets_resent = 5;
  l.resend_requests = 9;
  r = l;
  r.role = "right";
  r.name = "Aravis-Fake-RIGHT01";
  r.frames_received = 99;
  r.frames_unpaired = 6;
  c.streams = {l, r};
  c.pairs = 95;
  c.unpaired_left = 4;
  c.unpaired_right = 6;
  c.out_of_order = 1;
  c.max_pair_skew_us = 250.5;
  return c;
}

TEST(CaptureStatistics, ASourceWithoutCountersReportsOnlyTheCameraEvents) {
  StatisticsCollector c;
  protocol::Statistics s;
  c.snapshot(&s);
  EXPECT_TRUE(s.capture.source_kind.empty());
  EXPECT_TRUE(s.capture.streams.empty());
  EXPECT_EQ(s.capture.camera_lost, 0u);

  class Silent final : public capture::FrameSource {
   public:
    capture::SourceInfo info() const override { return {}; }
    Status start() override { return Status::ok(); }
    Status next(capture::CapturedFrame&, std::chrono::milliseconds) override { return {StatusCode::kTimeout, "none"}; }
    void interrupt() override {}
    void stop() override {}
  } silent;  // the default statistics(): none
  c.set_capture_source(&silent, "synthetic");
  c.snapshot(&s);
  EXPECT_EQ(s.capture.source_kind, "synthetic");
  EXPECT_TRUE(s.capture.streams.empty());
  EXPECT_EQ(s.capture.pairs, 0u);
  c.set_capture_source(nullptr, "");
}

TEST(CaptureStatistics, TheSourcesCountersAppearInTheSnapshot) {
  StatisticsCollector c;
  CountingSource src;
  src.stats = sample();
  c.set_capture_source(&src, "aravis");
  protocol::Statistics s;
  c.snapshot(&s);
  EXPECT_EQ(s.capture.source_kind, "aravis");
  ASSERT_EQ(s.capture.streams.size(), 2u);
  const auto& l = s.capture.streams[0];
  EXPECT_EQ(l.role, "left");
  EXPECT_EQ(l.name, "Aravis-Fake-LEFT01");
  EXPECT_EQ(l.frames_received, 101u);
  EXPECT_EQ(l.frames_failed, 7u);
  EXPECT_EQ(l.frames_missing, 3u);
  EXPECT_EQ(l.frames_underrun, 2u);
  EXPECT_EQ(l.frames_rejected, 1u);
  EXPECT_EQ(l.frames_unpaired, 4u);
  EXPECT_EQ(l.packets_missing, 55u);
  EXPECT_EQ(l.packets_resent, 5u);
  EXPECT_EQ(l.resend_requests, 9u);
  EXPECT_EQ(s.capture.streams[1].role, "right");
  EXPECT_EQ(s.capture.streams[1].frames_unpaired, 6u);
  EXPECT_EQ(s.capture.pairs, 95u);
  EXPECT_EQ(s.capture.unpaired_left, 4u);
  EXPECT_EQ(s.capture.unpaired_right, 6u);
  EXPECT_EQ(s.capture.out_of_order, 1u);
  EXPECT_DOUBLE_EQ(s.capture.max_pair_skew_us, 250.5);
  // Read live: a later snapshot sees the source's new counts.
  {
    std::lock_guard<std::mutex> lock(src.mu);
    src.stats.streams[0].frames_received = 150;
  }
  c.snapshot(&s);
  EXPECT_EQ(s.capture.streams[0].frames_received, 150u);
  c.set_capture_source(nullptr, "");
  c.snapshot(&s);
  EXPECT_TRUE(s.capture.streams.empty());
}

TEST(CaptureStatistics, CameraEventsAreCountedOncePerChange) {
  StatisticsCollector c;
  protocol::Statistics s;
  // The source did not start: the frame loop says camera_lost ("did not start").
  c.set_camera_connected(false);
  c.snapshot(&s);
  EXPECT_EQ(s.capture.camera_lost, 1u);
  EXPECT_EQ(s.capture.camera_returned, 0u);
  c.set_camera_connected(false);  // no change, no event
  c.set_camera_connected(true);   // camera_back
  c.set_camera_connected(true);
  c.set_camera_connected(false);  // camera_lost
  c.set_camera_connected(true);   // camera_back
  c.snapshot(&s);
  EXPECT_EQ(s.capture.camera_lost, 2u);
  EXPECT_EQ(s.capture.camera_returned, 2u);
  EXPECT_TRUE(s.camera_connected);
}

TEST(CaptureStatistics, AFirstSuccessfulStartIsNotAReturn) {
  StatisticsCollector c;
  c.set_camera_connected(true);
  protocol::Statistics s;
  c.snapshot(&s);
  EXPECT_EQ(s.capture.camera_lost, 0u);
  EXPECT_EQ(s.capture.camera_returned, 0u);
}

TEST(CaptureStatistics, EveryFieldSurvivesTheProtocol) {
  StatisticsCollector c;
  CountingSource src;
  src.stats = sample();
  c.set_capture_source(&src, "v4l2");
  c.set_camera_connected(false);
  c.set_camera_connected(true);
  protocol::Statistics s;
  c.snapshot(&s);
  c.set_capture_source(nullptr, "");
  depthcue::v1::Statistics wire;
  protocol::to_proto(s, &wire);
  std::string bytes;
  ASSERT_TRUE(wire.SerializeToString(&bytes));
  depthcue::v1::Statistics parsed;
  ASSERT_TRUE(parsed.ParseFromString(bytes));
  protocol::Statistics back;
  protocol::from_proto(parsed, &back);
  const auto& a = s.capture;
  const auto& b = back.capture;
  EXPECT_EQ(b.source_kind, "v4l2");
  ASSERT_EQ(b.streams.size(), a.streams.size());
  for (std::size_t i = 0; i < a.streams.size(); ++i) {
    EXPECT_EQ(b.streams[i].role, a.streams[i].role);
    EXPECT_EQ(b.streams[i].name, a.streams[i].name);
    EXPECT_EQ(b.streams[i].frames_received, a.streams[i].frames_received);
    EXPECT_EQ(b.streams[i].frames_failed, a.streams[i].frames_failed);
    EXPECT_EQ(b.streams[i].frames_missing, a.streams[i].frames_missing);
    EXPECT_EQ(b.streams[i].frames_underrun, a.streams[i].frames_underrun);
    EXPECT_EQ(b.streams[i].frames_rejected, a.streams[i].frames_rejected);
    EXPECT_EQ(b.streams[i].frames_unpaired, a.streams[i].frames_unpaired);
    EXPECT_EQ(b.streams[i].packets_missing, a.streams[i].packets_missing);
    EXPECT_EQ(b.streams[i].packets_resent, a.streams[i].packets_resent);
    EXPECT_EQ(b.streams[i].resend_requests, a.streams[i].resend_requests);
  }
  EXPECT_EQ(b.pairs, 95u);
  EXPECT_EQ(b.unpaired_left, 4u);
  EXPECT_EQ(b.unpaired_right, 6u);
  EXPECT_EQ(b.out_of_order, 1u);
  EXPECT_DOUBLE_EQ(b.max_pair_skew_us, 250.5);
  EXPECT_EQ(b.camera_lost, 1u);
  EXPECT_EQ(b.camera_returned, 1u);
  // And the JSON that depthcue-ctl --json and the C API print names them.
  const std::string json = protocol::to_json(s);
  for (const char* key : {"\"capture\"", "\"packets_missing\"", "\"resend_requests\"", "\"unpaired_left\"", "\"camera_lost\"",
                          "\"camera_returned\""})
    EXPECT_NE(json.find(key), std::string::npos) << key << " not in " << json;
}

}  // namespace
}  // namespace depthcue::device
