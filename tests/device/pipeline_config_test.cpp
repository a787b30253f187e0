// The refinement and the temporal disparity filter set over the protocol change
// what the device's frame loop runs, from the next frame on, without a restart:
// a depthcued (in process, the CPU pipeline, the reference matcher on the still
// test pattern) with a host-SDK client on the disparity stream. Every frame header
// lists the stages that made it ("temporal" for the filter, "fill_median" for the
// product's refinement), and the refined disparity changes with the refinement.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "depthcue/device/service.h"
#include "depthcue/capture/test_pattern_source.h"
#include "depthcue/host/device.h"

namespace depthcue::testing {
namespace {

using std::chrono::milliseconds;

class PipelineConfigService : public ::testing::Test {
 protected:
  void SetUp() override {
    device::ServiceOptions o;
    o.listen = "tcp://127.0.0.1:0";
    o.discovery_port = -1;
    o.backend = Backend::kCpu;
    o.stereo = "reference";  // the temporal filter runs on the matcher's map only
    capture::TestPatternConfig tp;
    tp.width = 160;
    tp.height = 120;
    tp.fps = 20;
    tp.still = true;  // identical frames: a change of the output can only come from the configuration
    Status s;
    svc_ = device::Service::create(o, std::make_unique<capture::TestPatternSource>(tp), &s);
    if (!svc_ && (s.code() == StatusCode::kUnavailable || s.code() == StatusCode::kNotFound))
      GTEST_SKIP() << "no reference matcher in this build: " << s.message();
    ASSERT_TRUE(svc_) << s.to_string();
    ASSERT_TRUE(svc_->start());
    dev_ = host::Device::connect(svc_->endpoint().uri(), host::ConnectOptions{}, &s);
    ASSERT_TRUE(dev_) << s.to_string();
    // Fewer levels and a search range the pattern needs (6 and 24 px): fast frames.
    ASSERT_TRUE(dev_->set({"decomposition.levels=2", "stereo.max_disparity_px=32", "stereo.source=matcher"}).is_ok());
    protocol::SubscribeOptions so;
    so.stream = protocol::StreamKind::kDisparity;
    so.codec = protocol::Codec::kRaw;
    so.queue_depth = 2;
    sub_ = dev_->subscribe(so, &s, 4);
    ASSERT_TRUE(sub_) << s.to_string();
  }
  void TearDown() override {
    sub_.reset();
    dev_.reset();
    if (svc_) svc_->stop();
  }

  std::uint64_t generation() {
    protocol::DeviceConfig c;
    std::uint64_t gen = 0;
    EXPECT_TRUE(dev_->get_config(&c, &gen).is_ok());
    return gen;
  }
  // The first enhanced frame made with configuration generation `gen` or later.
  host::Frame frame_of(std::uint64_t gen) {
    for (int i = 0; i < 2000; ++i) {
      host::Frame f;
      if (!sub_->next(&f, milliseconds(20000))) throw std::runtime_error("no frame within 20 s");
      if (f.meta.config_generation >= gen && !f.meta.plain) return f;
    }
    throw std::runtime_error("no frame of generation " + std::to_string(gen));
  }
  static ImageF disparity(const host::Frame& f) {
    ImageF d;
    EXPECT_TRUE(f.to_disparity(&d).is_ok());
    return d;
  }

  std::unique_ptr<device::Service> svc_;
  std::unique_ptr<host::Device> dev_;
  std::unique_ptr<host::Subscription> sub_;
};

TEST_F(PipelineConfigService, TemporalOffAndPaperRefinementChangeWhatTheFrameLoopRuns) {
  // The defaults: the matcher, the temporal filter, the fill median.
  host::Frame f = frame_of(generation());
  EXPECT_EQ(protocol::DisparitySource::kMatcher, f.meta.disparity_source);
  EXPECT_GE(f.stage_ms("stereo"), 0.0);
  EXPECT_GE(f.stage_ms("temporal"), 0.0) << "the filter is on by default";
  EXPECT_GE(f.stage_ms("fill_median"), 0.0) << "the fill median is the default refinement";

  // The filter off: the next frames skip it; the refinement is as it was.
  ASSERT_TRUE(dev_->set_temporal_filter(false).is_ok());
  f = frame_of(generation());
  EXPECT_LT(f.stage_ms("temporal"), 0.0);
  EXPECT_GE(f.stage_ms("stereo"), 0.0);
  EXPECT_GE(f.stage_ms("fill_median"), 0.0);
  const ImageF fill = disparity(f);
  int missing = 0;
  for (int y = 0; y < fill.height(); ++y)
    for (int x = 0; x < fill.width(); ++x) missing += !(fill.at(x, y) >= 0);
  EXPECT_EQ(0, missing) << "the fill median's map is dense";

  // The paper's refinement: no fill median, and another refined map of the same frames.
  ASSERT_TRUE(dev_->set_refinement(Refinement::kPaper).is_ok());
  f = frame_of(generation());
  EXPECT_LT(f.stage_ms("fill_median"), 0.0);
  EXPECT_LT(f.stage_ms("temporal"), 0.0);
  const ImageF paper = disparity(f);
  ASSERT_EQ(fill.width(), paper.width());
  int differ = 0;
  for (int y = 0; y < fill.height(); ++y)
    for (int x = 0; x < fill.width(); ++x) differ += !(std::fabs(fill.at(x, y) - paper.at(x, y)) <= 0.5f);
  EXPECT_GT(differ, 0) << "the paper's D_c is the coarsest level of the disparity decomposition";

  // The filter back on, with other parameters; then the fill median with another window.
  TemporalFilterParams tp;
  tp.a_max = 0.5f;
  tp.confirm_frames = 0;
  ASSERT_TRUE(dev_->set_temporal_filter(true, tp).is_ok());
  f = frame_of(generation());
  EXPECT_GE(f.stage_ms("temporal"), 0.0);
  ASSERT_TRUE(dev_->set_refinement(Refinement::kFillMedian, FillMedianParams{3, 10.0f, 4.0f}).is_ok());
  f = frame_of(generation());
  EXPECT_GE(f.stage_ms("fill_median"), 0.0);
  protocol::DeviceConfig c;
  ASSERT_TRUE(dev_->get_config(&c).is_ok());
  EXPECT_TRUE(c.temporal.enabled);
  EXPECT_FLOAT_EQ(0.5f, c.temporal.filter.a_max);
  EXPECT_EQ(0, c.temporal.filter.confirm_frames);
  EXPECT_EQ(Refinement::kFillMedian, c.params.refinement);
  EXPECT_EQ(3, c.params.fill_median.radius);
  // The statistics list the filter's stage too.
  const protocol::Statistics st = svc_->statistics();
  bool temporal_stage = false;
  for (const auto& s : st.stages) temporal_stage = temporal_stage || s.name == "temporal";
  EXPECT_TRUE(temporal_stage);
}

TEST_F(PipelineConfigService, OutOfRangeValuesAreRefusedNamingTheFieldAndChangeNothing) {
  const std::uint64_t gen = generation();
  Status s = dev_->set_refinement(Refinement::kFillMedian, FillMedianParams{9, 8.0f, 6.0f});
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_NE(std::string::npos, s.message().find("refinement.fill_median.radius_px = 9 is out of range [1, 8]"))
      << s.message();
  TemporalFilterParams tp;
  tp.a_max = 1.5f;
  s = dev_->set_temporal_filter(false, tp);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_NE(std::string::npos, s.message().find("temporal.a_max = 1.5 is out of range [0, 0.99]")) << s.message();
  s = dev_->set({"temporal.tau_image_levels2=0"});
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_NE(std::string::npos, s.message().find("temporal.tau_image_levels2 = 0")) << s.message();
  // Nothing of it was applied (not even the switch that came with the bad value).
  EXPECT_EQ(gen, generation());
  protocol::DeviceConfig c;
  ASSERT_TRUE(dev_->get_config(&c).is_ok());
  EXPECT_TRUE(c.temporal.enabled);
  EXPECT_EQ(FillMedianParams{}.radius, c.params.fill_median.radius);
  // The frames go on, still filtered.
  const host::Frame f = frame_of(gen);
  EXPECT_GE(f.stage_ms("temporal"), 0.0);
}

}  // namespace
}  // namespace depthcue::testing
