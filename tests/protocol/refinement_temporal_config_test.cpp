// The refinement (paper or fill median, with the fill median's window) and the
// device's temporal disparity filter in the protocol: they round trip through the
// Configuration message and the config file, an older peer's message or file
// without them means their defaults, the update helpers and text assignments name
// their paths, and out-of-range values are refused naming the field.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "depthcue/protocol/adapter.h"
#include "apply_update.h"

namespace depthcue::protocol {
namespace {

DeviceConfig non_default() {
  DeviceConfig c;
  c.params.refinement = Refinement::kPaper;
  c.params.fill_median = {3, 12.5f, 4.0f};
  c.temporal.enabled = false;
  c.temporal.filter.a_max = 0.5f;
  c.temporal.filter.tau_image = 400.0f;
  c.temporal.filter.tau_disparity = 9.0f;
  c.temporal.filter.max_hold_frames = 2;
  c.temporal.filter.confirm_frames = 4;
  return c;
}

void expect_same(const DeviceConfig& a, const DeviceConfig& b) {
  EXPECT_EQ(a.params.refinement, b.params.refinement);
  EXPECT_EQ(a.params.fill_median.radius, b.params.fill_median.radius);
  EXPECT_FLOAT_EQ(a.params.fill_median.sigma_color, b.params.fill_median.sigma_color);
  EXPECT_FLOAT_EQ(a.params.fill_median.sigma_space, b.params.fill_median.sigma_space);
  EXPECT_EQ(a.temporal.enabled, b.temporal.enabled);
  EXPECT_FLOAT_EQ(a.temporal.filter.a_max, b.temporal.filter.a_max);
  EXPECT_FLOAT_EQ(a.temporal.filter.tau_image, b.temporal.filter.tau_image);
  EXPECT_FLOAT_EQ(a.temporal.filter.tau_disparity, b.temporal.filter.tau_disparity);
  EXPECT_EQ(a.temporal.filter.max_hold_frames, b.temporal.filter.max_hold_frames);
  EXPECT_EQ(a.temporal.filter.confirm_frames, b.temporal.filter.confirm_frames);
  for (const auto& p : changed_paths(a, b))
    EXPECT_FALSE(p.rfind("refinement", 0) == 0 || p.rfind("temporal", 0) == 0) << p;
}

TEST(RefinementTemporalConfig, TheDefaultsAreTheCoresDefaults) {
  const DeviceConfig c;
  EXPECT_EQ(Refinement::kFillMedian, c.params.refinement);
  EXPECT_TRUE(c.temporal.enabled);
  std::string t;
  ASSERT_TRUE(get_value_text(c, "refinement.mode", &t).is_ok());
  EXPECT_EQ("fill_median", t);
  ASSERT_TRUE(get_value_text(c, "refinement.fill_median.radius_px", &t).is_ok());
  EXPECT_EQ(std::to_string(FillMedianParams{}.radius), t);
  ASSERT_TRUE(get_value_text(c, "temporal.enabled", &t).is_ok());
  EXPECT_EQ("on", t);
  ASSERT_TRUE(get_value_text(c, "temporal.a_max", &t).is_ok());
  EXPECT_EQ("0.9", t);
  ASSERT_TRUE(get_value_text(c, "temporal.confirm_frames", &t).is_ok());
  EXPECT_EQ(std::to_string(TemporalFilterParams{}.confirm_frames), t);
  // Every leaf is a configuration path (depthcue-ctl get/set, the update mask).
  const auto leaves = config_leaf_paths();
  for (const char* p : {"refinement.mode", "refinement.fill_median.radius_px", "refinement.fill_median.sigma_color_levels",
                        "refinement.fill_median.sigma_space_px", "temporal.enabled", "temporal.a_max",
                        "temporal.tau_image_levels2", "temporal.tau_disparity_px2", "temporal.max_hold_frames",
                        "temporal.confirm_frames"}) {
    EXPECT_NE(leaves.end(), std::find(leaves.begin(), leaves.end(), p)) << p;
    EXPECT_TRUE(is_config_path(p)) << p;
  }
  EXPECT_TRUE(validate(c).is_ok());
}

TEST(RefinementTemporalConfig, RoundTripThroughTheMessage) {
  const DeviceConfig c = non_default();
  v1::Configuration p;
  to_proto(c, &p);
  EXPECT_EQ(v1::REFINEMENT_MODE_PAPER, p.refinement().mode());
  EXPECT_EQ(3u, p.refinement().fill_median().radius_px());
  EXPECT_FALSE(p.temporal().enabled());
  EXPECT_EQ(4u, p.temporal().confirm_frames());
  // And through the bytes, as a peer receives it.
  v1::Configuration wire;
  ASSERT_TRUE(wire.ParseFromString(p.SerializeAsString()));
  DeviceConfig back;
  std::string field;
  ASSERT_TRUE(from_proto(wire, &back, &field).is_ok()) << field;
  expect_same(c, back);
  std::string t;
  ASSERT_TRUE(get_value_text(back, "refinement.mode", &t).is_ok());
  EXPECT_EQ("paper", t);
  ASSERT_TRUE(get_value_text(back, "temporal.enabled", &t).is_ok());
  EXPECT_EQ("off", t);
  ASSERT_TRUE(get_value_text(back, "temporal.tau_image_levels2", &t).is_ok());
  EXPECT_EQ("400", t);
}

TEST(RefinementTemporalConfig, RoundTripThroughTheConfigFile) {
  const DeviceConfig c = non_default();
  const std::string json = persisted_config_to_json(c, "2026-01-01T00:00:00Z");
  for (const char* key : {"\"refinement\"", "\"REFINEMENT_MODE_PAPER\"", "\"fill_median\"", "\"radius_px\": 3",
                          "\"temporal\"", "\"enabled\": false", "\"tau_disparity_px2\": 9", "\"confirm_frames\": 4"})
    EXPECT_NE(std::string::npos, json.find(key)) << key << " in\n" << json;
  DeviceConfig back;
  ASSERT_TRUE(persisted_config_from_json(json, &back).is_ok());
  expect_same(c, back);
}

TEST(RefinementTemporalConfig, AnOlderPeersMessageOrFileWithoutThemMeansTheDefaults) {
  v1::Configuration p;
  to_proto(non_default(), &p);
  p.clear_refinement();
  p.clear_temporal();
  DeviceConfig c;
  ASSERT_TRUE(from_proto(p, &c).is_ok());
  EXPECT_TRUE(validate(c).is_ok());
  expect_same(DeviceConfig{}, c);
  // A refinement group without its window: the window's defaults.
  to_proto(non_default(), &p);
  p.mutable_refinement()->clear_fill_median();
  ASSERT_TRUE(from_proto(p, &c).is_ok());
  EXPECT_EQ(Refinement::kPaper, c.params.refinement);
  EXPECT_EQ(FillMedianParams{}.radius, c.params.fill_median.radius);
  // A saved config file from before the groups.
  DeviceConfig f;
  ASSERT_TRUE(persisted_config_from_json(R"({"format_version":1,"config":{"focus":{"distance_m":3}}})", &f).is_ok());
  EXPECT_FLOAT_EQ(3.0f, f.params.focus_distance_m);
  expect_same(DeviceConfig{}, f);
  // Only some keys of the groups: the others keep their defaults.
  ASSERT_TRUE(persisted_config_from_json(R"({"format_version":1,"config":{"temporal":{"enabled":false},)"
                                         R"("refinement":{"mode":"REFINEMENT_MODE_PAPER"}}})",
                                         &f)
                  .is_ok());
  EXPECT_FALSE(f.temporal.enabled);
  EXPECT_FLOAT_EQ(TemporalFilterParams{}.a_max, f.temporal.filter.a_max);
  EXPECT_EQ(Refinement::kPaper, f.params.refinement);
  EXPECT_FLOAT_EQ(FillMedianParams{}.sigma_color, f.params.fill_median.sigma_color);
}

TEST(RefinementTemporalConfig, TheUpdateHelpersNameTheirPathsAndChangeOnlyThem) {
  const DeviceConfig cur;
  DeviceConfig next;
  std::string field;
  std::vector<std::string> changed;
  ASSERT_TRUE(apply(cur, ConfigUpdate().temporal(false), &next, &field, &changed).is_ok()) << field;
  EXPECT_FALSE(next.temporal.enabled);
  EXPECT_EQ(std::vector<std::string>{"temporal.enabled"}, changed);
  ASSERT_TRUE(apply(cur, ConfigUpdate().refinement(Refinement::kPaper), &next, &field, &changed).is_ok()) << field;
  EXPECT_EQ(Refinement::kPaper, next.params.refinement);
  EXPECT_EQ(std::vector<std::string>{"refinement.mode"}, changed);
  // With the window / the filter's parameters.
  ASSERT_TRUE(apply(cur, ConfigUpdate().refinement(Refinement::kFillMedian, FillMedianParams{4, 8.0f, 6.0f}), &next,
                    &field, &changed)
                  .is_ok());
  EXPECT_EQ(4, next.params.fill_median.radius);
  EXPECT_EQ(std::vector<std::string>{"refinement.fill_median.radius_px"}, changed);
  TemporalFilterParams tp;
  tp.a_max = 0.7f;
  tp.confirm_frames = 0;
  ASSERT_TRUE(apply(cur, ConfigUpdate().temporal_filter(tp), &next, &field, &changed).is_ok());
  EXPECT_TRUE(next.temporal.enabled);  // the switch was not named
  EXPECT_FLOAT_EQ(0.7f, next.temporal.filter.a_max);
  EXPECT_EQ((std::vector<std::string>{"temporal.a_max", "temporal.confirm_frames"}), changed);
  // Text assignments (depthcue-ctl set), enums by their short name.
  ConfigUpdate u;
  ASSERT_TRUE(parse_assignment("refinement.mode=paper", &u).is_ok());
  ASSERT_TRUE(parse_assignment("temporal.enabled=off", &u).is_ok());
  ASSERT_TRUE(parse_assignment("temporal.max_hold_frames=3", &u).is_ok());
  ASSERT_TRUE(parse_assignment("refinement.fill_median.sigma_space_px=2.5", &u).is_ok());
  ASSERT_TRUE(apply(cur, u, &next, &field, &changed).is_ok()) << field;
  EXPECT_EQ(Refinement::kPaper, next.params.refinement);
  EXPECT_FALSE(next.temporal.enabled);
  EXPECT_EQ(3, next.temporal.filter.max_hold_frames);
  EXPECT_FLOAT_EQ(2.5f, next.params.fill_median.sigma_space);
  EXPECT_EQ(4u, changed.size());
  // A group path replaces the group.
  DeviceConfig changed_cfg = non_default();
  ConfigUpdate g;
  g.values = changed_cfg;
  g.paths = {"temporal"};
  ASSERT_TRUE(apply(cur, g, &next, &field).is_ok());
  EXPECT_FALSE(next.temporal.enabled);
  EXPECT_EQ(4, next.temporal.filter.confirm_frames);
  EXPECT_EQ(Refinement::kFillMedian, next.params.refinement);  // not named
}

TEST(RefinementTemporalConfig, OutOfRangeValuesAreRefusedNamingTheField) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  struct Case {
    ConfigUpdate update;
    const char* field;
    const char* says;
  };
  auto fm = [](int r, float c, float s) { return ConfigUpdate().fill_median(FillMedianParams{r, c, s}); };
  auto tf = [](auto set) {
    TemporalFilterParams p;
    set(p);
    return ConfigUpdate().temporal_filter(p);
  };
  std::vector<Case> cases = {
      {fm(0, 8, 6), "refinement.fill_median.radius_px", "refinement.fill_median.radius_px = 0 is out of range [1, 8]"},
      {fm(9, 8, 6), "refinement.fill_median.radius_px", "refinement.fill_median.radius_px = 9 is out of range [1, 8]"},
      {fm(6, 0, 6), "refinement.fill_median.sigma_color_levels",
       "refinement.fill_median.sigma_color_levels = 0 is out of range (0, 255]"},
      {fm(6, 300, 6), "refinement.fill_median.sigma_color_levels", "= 300 is out of range (0, 255]"},
      {fm(6, 8, nan), "refinement.fill_median.sigma_space_px",
       "refinement.fill_median.sigma_space_px = nan is out of range (0, 100]"},
      {tf([](TemporalFilterParams& p) { p.a_max = 1.0f; }), "temporal.a_max",
       "temporal.a_max = 1 is out of range [0, 0.99]"},
      {tf([&](TemporalFilterParams& p) { p.a_max = nan; }), "temporal.a_max", "temporal.a_max = nan"},
      {tf([](TemporalFilterParams& p) { p.tau_image = 0.0f; }), "temporal.tau_image_levels2",
       "temporal.tau_image_levels2 = 0 is out of range (0, 65025]"},
      {tf([](TemporalFilterParams& p) { p.tau_disparity = -1.0f; }), "temporal.tau_disparity_px2",
       "temporal.tau_disparity_px2 = -1 is out of range (0, 1e6]"},
      {tf([](TemporalFilterParams& p) { p.max_hold_frames = 256; }), "temporal.max_hold_frames",
       "temporal.max_hold_frames = 256 is out of range [0, 255]"},
      {tf([](TemporalFilterParams& p) { p.confirm_frames = 1000; }), "temporal.confirm_frames",
       "temporal.confirm_frames = 1000 is out of range [0, 255]"},
  };
  const DeviceConfig cur;
  for (const auto& c : cases) {
    DeviceConfig next;
    next.params.levels = 7;  // sentinel: a refusal writes nothing
    std::string field;
    const Status s = apply(cur, c.update, &next, &field);
    EXPECT_EQ(StatusCode::kInvalidArgument, s.code()) << c.field;
    EXPECT_EQ(c.field, field);
    EXPECT_NE(std::string::npos, s.message().find(c.says)) << s.message();
    EXPECT_EQ(0u, s.message().find(c.field)) << s.message();
    EXPECT_EQ(7, next.params.levels);
  }
  // validate() itself names them too (the config file, the device's own checks).
  DeviceConfig bad;
  bad.temporal.filter.tau_disparity = 2e6f;
  std::string field;
  EXPECT_FALSE(validate(bad, &field).is_ok());
  EXPECT_EQ("temporal.tau_disparity_px2", field);
  // The same through text assignments, a uint32 beyond int range included (no wrap).
  for (const auto& [text, path] : std::vector<std::pair<std::string, std::string>>{
           {"refinement.fill_median.radius_px=9", "refinement.fill_median.radius_px"},
           {"refinement.fill_median.radius_px=4294967295", "refinement.fill_median.radius_px"},
           {"temporal.a_max=1.5", "temporal.a_max"},
           {"temporal.confirm_frames=4294967295", "temporal.confirm_frames"},
       }) {
    ConfigUpdate u;
    ASSERT_TRUE(parse_assignment(text, &u).is_ok()) << text;
    DeviceConfig next;
    const Status s = apply(cur, u, &next, &field);
    EXPECT_EQ(StatusCode::kInvalidArgument, s.code()) << text;
    EXPECT_EQ(path, field) << text;
    EXPECT_EQ(0u, s.message().find(path)) << s.message();
  }
  // Malformed text is refused before anything is sent.
  ConfigUpdate v;
  EXPECT_FALSE(parse_assignment("refinement.mode=median", &v).is_ok());
  EXPECT_FALSE(parse_assignment("temporal.enabled=maybe", &v).is_ok());
  EXPECT_FALSE(parse_assignment("temporal.max_hold_frames=-1", &v).is_ok());
  EXPECT_FALSE(parse_assignment("refinement.fill_median=3", &v).is_ok());  // a group
  // An unspecified mode from a peer is refused naming the field.
  v1::Configuration p;
  to_proto(cur, &p);
  p.mutable_refinement()->set_mode(v1::REFINEMENT_MODE_UNSPECIFIED);
  DeviceConfig c;
  const Status s = from_proto(p, &c, &field);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_EQ("refinement.mode", field);
  EXPECT_NE(std::string::npos, s.message().find("is not one of paper, fill_median")) << s.message();
}

}  // namespace
}  // namespace depthcue::protocol
