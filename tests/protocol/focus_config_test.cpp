// Focus mode nearest in the protocol: the mode, the ROI and the follower's
// settings round trip, what an older peer's message (no ROI) means, refusals of a
// bad ROI naming the field, and where a frame is focused and why in the frame
// header and the statistics.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "depthcue/protocol/adapter.h"
#include "apply_update.h"

namespace depthcue::protocol {
namespace {

TEST(FocusConfig, NearestModeRoiAndSettingsRoundTrip) {
  DeviceConfig c;
  c.params.focus_mode = FocusMode::kNearest;
  c.params.focus_roi = {0.1f, 0.4f, 0.8f, 0.6f};
  c.params.focus_nearest = {97.5f, 0.25f, 0.5f, 0.05f, 4.0f};
  v1::Configuration p;
  to_proto(c, &p);
  EXPECT_EQ(v1::FOCUS_MODE_NEAREST, p.focus().mode());
  DeviceConfig back;
  ASSERT_TRUE(from_proto(p, &back).is_ok());
  EXPECT_EQ(FocusMode::kNearest, back.params.focus_mode);
  EXPECT_FLOAT_EQ(0.1f, back.params.focus_roi.x);
  EXPECT_FLOAT_EQ(0.6f, back.params.focus_roi.h);
  EXPECT_FLOAT_EQ(97.5f, back.params.focus_nearest.percentile);
  EXPECT_FLOAT_EQ(0.25f, back.params.focus_nearest.ground_height_m);
  EXPECT_FLOAT_EQ(4.0f, back.params.focus_nearest.max_speed_dioptres_per_s);
  EXPECT_TRUE(changed_paths(c, back).empty());
  std::string t;
  ASSERT_TRUE(get_value_text(c, "focus.mode", &t).is_ok());
  EXPECT_EQ("nearest", t);
  ASSERT_TRUE(get_value_text(c, "focus.roi.w", &t).is_ok());
  EXPECT_EQ("0.8", t);
}

TEST(FocusConfig, AnOlderPeersFocusWithoutRoiMeansTheDefaults) {
  v1::Configuration p;
  to_proto(DeviceConfig{}, &p);
  p.mutable_focus()->clear_roi();
  p.mutable_focus()->clear_nearest();
  DeviceConfig c;
  ASSERT_TRUE(from_proto(p, &c).is_ok());
  EXPECT_TRUE(validate(c).is_ok());
  EXPECT_FLOAT_EQ(FocusRoi{}.w, c.params.focus_roi.w);
  EXPECT_FLOAT_EQ(NearestFocus{}.percentile, c.params.focus_nearest.percentile);
  // A saved config file from before the mode: its focus group has no roi either.
  DeviceConfig f;
  ASSERT_TRUE(persisted_config_from_json(R"({"format_version":1,"config":{"focus":{"mode":"FOCUS_MODE_DISTANCE",)"
                                         R"("distance_m":3,"disparity_px":20}}})",
                                         &f)
                  .is_ok());
  EXPECT_FLOAT_EQ(3.0f, f.params.focus_distance_m);
  EXPECT_FLOAT_EQ(FocusRoi{}.x, f.params.focus_roi.x);
  // And it saves and reads back with them.
  f.params.focus_mode = FocusMode::kNearest;
  f.params.focus_roi.x = 0.125f;
  DeviceConfig again;
  ASSERT_TRUE(persisted_config_from_json(persisted_config_to_json(f, ""), &again).is_ok());
  EXPECT_EQ(FocusMode::kNearest, again.params.focus_mode);
  EXPECT_FLOAT_EQ(0.125f, again.params.focus_roi.x);
}

TEST(FocusConfig, TheUpdateHelpersNameTheirPaths) {
  const DeviceConfig cur;
  DeviceConfig next;
  std::string field;
  ConfigUpdate u;
  u.focus_nearest(FocusRoi{0.2f, 0.3f, 0.6f, 0.7f});
  ASSERT_TRUE(apply(cur, u, &next, &field).is_ok()) << field;
  EXPECT_EQ(FocusMode::kNearest, next.params.focus_mode);
  EXPECT_FLOAT_EQ(0.2f, next.params.focus_roi.x);
  EXPECT_FLOAT_EQ(0.7f, next.params.focus_roi.h);
  // Without a ROI only the mode changes.
  DeviceConfig moved = cur;
  moved.params.focus_roi = {0.0f, 0.0f, 1.0f, 1.0f};
  ASSERT_TRUE(apply(moved, ConfigUpdate().focus_nearest(), &next, &field).is_ok());
  EXPECT_FLOAT_EQ(1.0f, next.params.focus_roi.w);
  NearestFocus s;
  s.hysteresis = 0.1f;
  ASSERT_TRUE(apply(cur, ConfigUpdate().nearest_focus(s), &next, &field).is_ok());
  EXPECT_FLOAT_EQ(0.1f, next.params.focus_nearest.hysteresis);
  EXPECT_EQ(FocusMode::kDistance, next.params.focus_mode);  // the mode was not named
}

TEST(FocusConfig, ABadRoiIsRefusedNamingTheField) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  struct Case {
    FocusRoi roi;
    const char* field;
    const char* says;
  } cases[] = {
      {{-0.1f, 0.5f, 0.5f, 0.5f}, "focus.roi.x", "focus.roi.x = -0.1 is out of range [0, 1]"},
      {{0.25f, 1.2f, 0.5f, 0.5f}, "focus.roi.y", "focus.roi.y = 1.2 is out of range [0, 1]"},
      {{0.25f, 0.5f, 0.0f, 0.5f}, "focus.roi.w", "focus.roi.w = 0 is out of range (0, 1]"},
      {{0.25f, 0.5f, 0.5f, 0.0f}, "focus.roi.h", "focus.roi.h = 0 is out of range (0, 1]"},
      {{0.25f, 0.5f, nan, 0.5f}, "focus.roi.w", "focus.roi.w = nan is out of range (0, 1]"},
      {{nan, 0.5f, 0.5f, 0.5f}, "focus.roi.x", "focus.roi.x = nan"},
      {{0.6f, 0.5f, 0.5f, 0.5f}, "focus.roi.w", "focus.roi.w = 0.5 is out of range (0, 0.4]: x + w must not exceed 1"},
      {{0.25f, 0.5f, 0.5f, 0.75f}, "focus.roi.h", "y + h must not exceed 1"},
  };
  const DeviceConfig cur;
  for (const auto& c : cases) {
    DeviceConfig next;
    next.params.levels = 7;  // sentinel: a refusal writes nothing
    std::string field;
    const Status s = apply(cur, ConfigUpdate().focus_nearest(c.roi), &next, &field);
    EXPECT_EQ(StatusCode::kInvalidArgument, s.code()) << c.field;
    EXPECT_EQ(c.field, field);
    EXPECT_NE(std::string::npos, s.message().find(c.says)) << s.message();
    EXPECT_EQ(0u, s.message().find(c.field)) << s.message();
    EXPECT_EQ(7, next.params.levels);
  }
  // The same through text assignments (depthcue-ctl set).
  ConfigUpdate u;
  ASSERT_TRUE(parse_assignment("focus.roi.x=0.9", &u).is_ok());
  DeviceConfig next;
  std::string field;
  EXPECT_FALSE(apply(cur, u, &next, &field).is_ok());
  EXPECT_EQ("focus.roi.w", field);
  ConfigUpdate v;
  ASSERT_TRUE(parse_assignment("focus.nearest.percentile=101", &v).is_ok());
  const Status s = apply(cur, v, &next, &field);
  EXPECT_EQ("focus.nearest.percentile", field);
  EXPECT_NE(std::string::npos, s.message().find("focus.nearest.percentile = 101 is out of range [50, 100]"))
      << s.message();
  EXPECT_FALSE(parse_assignment("focus.roi=0.1", &v).is_ok());  // a group
  EXPECT_FALSE(parse_assignment("focus.mode=closest", &v).is_ok());
}

TEST(FocusStatusWire, TheFrameHeaderSaysWhereAndWhy) {
  FrameMeta m;
  m.width_px = 4;
  m.height_px = 2;
  m.row_stride_bytes = 12;
  m.payload_bytes = 24;
  m.focus.known = true;
  m.focus.reason = FocusReason::kRateLimited;
  m.focus.distance_m = 3.5f;
  m.focus.disparity_px = 24.0f;
  m.focus.obstacle_distance_m = 2.0f;
  m.focus.ground_found = true;
  v1::FrameHeader p;
  to_proto(m, &p);
  EXPECT_EQ(v1::FOCUS_REASON_RATE_LIMITED, p.focus().reason());
  FrameMeta back;
  ASSERT_TRUE(from_proto(p, &back, 1 << 20).is_ok());
  EXPECT_TRUE(back.focus.known);
  EXPECT_EQ(FocusReason::kRateLimited, back.focus.reason);
  EXPECT_FLOAT_EQ(3.5f, back.focus.distance_m);
  EXPECT_FLOAT_EQ(24.0f, back.focus.disparity_px);
  EXPECT_FLOAT_EQ(2.0f, back.focus.obstacle_distance_m);
  EXPECT_TRUE(back.focus.ground_found);
  EXPECT_NE(std::string::npos, back.focus.describe().find("maximum focus speed")) << back.focus.describe();
  // A device built before focus reports sends none; a newer one a reason unknown here.
  p.clear_focus();
  ASSERT_TRUE(from_proto(p, &back, 1 << 20).is_ok());
  EXPECT_FALSE(back.focus.known);
  EXPECT_EQ("unknown", back.focus.describe());
  p.mutable_focus()->set_reason(static_cast<v1::FocusReason>(42));
  ASSERT_TRUE(from_proto(p, &back, 1 << 20).is_ok());
  EXPECT_FALSE(back.focus.known);
}

TEST(FocusStatusWire, TheStatisticsSayItToo) {
  Statistics s;
  s.focus.known = true;
  s.focus.reason = FocusReason::kNoObstacle;
  s.focus.distance_m = 6.0f;
  v1::Statistics p;
  to_proto(s, &p);
  Statistics back;
  from_proto(p, &back);
  EXPECT_TRUE(back.focus.known);
  EXPECT_EQ(FocusReason::kNoObstacle, back.focus.reason);
  EXPECT_FLOAT_EQ(6.0f, back.focus.distance_m);
  EXPECT_NE(std::string::npos, to_json(back).find("FOCUS_REASON_NO_OBSTACLE")) << to_json(back);
}

}  // namespace
}  // namespace depthcue::protocol
