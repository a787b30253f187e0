// The calibration in the configuration (round trips through the proto and the
// config file, partial updates, refusals naming the field, hostile strings),
// FrameMeta::plain, and the statistics fields of the GPU / calibration work.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "depthcue/protocol/adapter.h"
#include "apply_update.h"

namespace depthcue::protocol {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// An unrectified pair with distortion and a small rotation (R about y by 0.02 rad).
stereo::StereoCalibration raw_pair() {
  stereo::StereoCalibration c;
  c.width = 160;
  c.height = 120;
  c.left = {201.5, 200.25, 79.75, 60.125, {-0.125, 0.0625, 0.001, -0.002, 0.01}};
  c.right = {202.0, 201.0, 81.0, 59.5, {-0.1, 0.05, 0, 0, 0}};
  const double a = 0.02;
  c.rotation = {std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a)};
  c.translation_m = {-0.12, 0.001, -0.0005};
  c.rectified = false;
  c.source = "/etc/depthcue/rig.yml";
  return c;
}

void expect_same(const stereo::StereoCalibration& a, const stereo::StereoCalibration& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  for (const auto* pair : {&a.left, &a.right}) {
    const auto& x = *pair;
    const auto& y = pair == &a.left ? b.left : b.right;
    EXPECT_EQ(x.fx, y.fx);
    EXPECT_EQ(x.fy, y.fy);
    EXPECT_EQ(x.cx, y.cx);
    EXPECT_EQ(x.cy, y.cy);
    EXPECT_EQ(x.distortion, y.distortion);
  }
  EXPECT_EQ(a.rotation, b.rotation);
  EXPECT_EQ(a.translation_m, b.translation_m);
  EXPECT_EQ(a.rectified, b.rectified);
  EXPECT_EQ(a.source, b.source);
}

TEST(CalibrationConfig, RoundTripsThroughTheProtoExactly) {
  DeviceConfig c;
  c.calibration = raw_pair();
  v1::Configuration p;
  to_proto(c, &p);
  ASSERT_TRUE(p.has_calibration());
  EXPECT_EQ(9, p.calibration().rotation_size());
  // Through the wire bytes too.
  v1::Configuration wire;
  ASSERT_TRUE(wire.ParseFromString(p.SerializeAsString()));
  DeviceConfig back;
  std::string field;
  ASSERT_TRUE(from_proto(wire, &back, &field).is_ok()) << field;
  ASSERT_TRUE(back.calibration.has_value());
  expect_same(*c.calibration, *back.calibration);
  EXPECT_TRUE(changed_paths(c, back).empty());
  EXPECT_TRUE(validate(back).is_ok());
  // None installed: no message at all, and none back.
  to_proto(DeviceConfig{}, &p);
  EXPECT_FALSE(p.has_calibration());
  ASSERT_TRUE(from_proto(p, &back).is_ok());
  EXPECT_FALSE(back.calibration.has_value());
}

TEST(CalibrationConfig, IsOneLeafPathThatChangesAlone) {
  const auto leaves = config_leaf_paths();
  EXPECT_EQ(1, std::count(leaves.begin(), leaves.end(), "calibration"));
  for (const auto& l : leaves) EXPECT_NE(0u, l.rfind("calibration.", 0)) << l;
  DeviceConfig a, b;
  b.calibration = raw_pair();
  EXPECT_EQ(std::vector<std::string>{"calibration"}, changed_paths(a, b));
  DeviceConfig c = b;
  c.calibration->left.distortion[4] = 0.02;
  EXPECT_EQ(std::vector<std::string>{"calibration"}, changed_paths(b, c));
  EXPECT_TRUE(changed_paths(b, b).empty());
}

TEST(CalibrationConfig, PersistsInTheConfigFileAndReadsBack) {
  DeviceConfig c;
  c.params.focus_distance_m = 4.5f;
  c.calibration = raw_pair();
  const std::string saved_at = "1970-01-01T00:00:00Z";  // any timestamp: only the config is read back
  const std::string text = persisted_config_to_json(c, saved_at);
  const auto j = nlohmann::json::parse(text);
  ASSERT_TRUE(j["config"].contains("calibration")) << text;
  EXPECT_EQ(160, j["config"]["calibration"]["width"]);
  EXPECT_EQ(9u, j["config"]["calibration"]["rotation"].size());
  DeviceConfig back;
  ASSERT_TRUE(persisted_config_from_json(text, &back).is_ok());
  ASSERT_TRUE(back.calibration.has_value());
  expect_same(*c.calibration, *back.calibration);
  EXPECT_FLOAT_EQ(4.5f, back.params.focus_distance_m);
  // A file without the key has none (the defaults).
  ASSERT_TRUE(persisted_config_from_json(persisted_config_to_json(DeviceConfig{}, ""), &back).is_ok());
  EXPECT_FALSE(back.calibration.has_value());
  EXPECT_EQ(std::string::npos, persisted_config_to_json(DeviceConfig{}, "").find("calibration"));
}

TEST(CalibrationConfig, ABadCalibrationInTheFileIsRefusedNamingTheField) {
  DeviceConfig c;
  c.calibration = raw_pair();
  auto j = nlohmann::json::parse(persisted_config_to_json(c, ""));
  DeviceConfig back;
  auto refused = [&](nlohmann::json file, const std::string& says) {
    Status s = persisted_config_from_json(file.dump(), &back);
    EXPECT_FALSE(s.is_ok()) << says;
    EXPECT_NE(std::string::npos, s.message().find(says)) << s.message();
  };
  auto missing = j;
  missing["config"]["calibration"].erase("rotation");
  refused(missing, "calibration.rotation has 0 values, must have 9");
  auto short_t = j;
  short_t["config"]["calibration"]["translation_m"] = {0.1, 0};
  refused(short_t, "calibration.translation_m has 2 values");
  auto no_size = j;
  no_size["config"]["calibration"].erase("width");
  refused(no_size, "calibration.width = 0 is out of range");
  auto nan_fx = j;
  nan_fx["config"]["calibration"]["left"]["fx"] = "NaN";  // protobuf JSON's spelling
  refused(nan_fx, "calibration.left.fx = nan");
  auto unknown = j;
  unknown["config"]["calibration"]["colour"] = 1;
  refused(unknown, "colour");
}

TEST(CalibrationConfig, AnUpdateInstallsReplacesAndClearsIt) {
  DeviceConfig cur, next;
  std::string field;
  std::vector<std::string> changed;
  ASSERT_TRUE(apply(cur, ConfigUpdate().calibration(raw_pair()), &next, &field, &changed).is_ok()) << field;
  ASSERT_TRUE(next.calibration.has_value());
  EXPECT_EQ(std::vector<std::string>{"calibration"}, changed);
  // Other settings ride along untouched, and an update of them keeps the calibration.
  DeviceConfig after_focus;
  ASSERT_TRUE(apply(next, ConfigUpdate().focus_distance_m(2), &after_focus, &field, &changed).is_ok());
  ASSERT_TRUE(after_focus.calibration.has_value());
  expect_same(*next.calibration, *after_focus.calibration);
  // An update naming it without a value removes it (and keeps it as the previous one).
  DeviceConfig cleared;
  ASSERT_TRUE(apply(after_focus, ConfigUpdate().calibration(std::nullopt), &cleared, &field, &changed).is_ok());
  EXPECT_FALSE(cleared.calibration.has_value());
  EXPECT_EQ((std::vector<std::string>{"calibration", "previous_calibration"}), changed);
  // A full replacement carries it.
  DeviceConfig full;
  ASSERT_TRUE(apply(DeviceConfig{}, ConfigUpdate().all(next), &full, &field, &changed).is_ok());
  EXPECT_TRUE(full.calibration.has_value());
}

// The device keeps the calibration an update replaced (previous_calibration),
// for a rollback; clients cannot set it; it persists and its refusals name it.
TEST(CalibrationConfig, AChangeKeepsThePreviousOneWhichClientsCannotSet) {
  DeviceConfig none, first, second, focus, cleared;
  std::string field;
  std::vector<std::string> changed;
  ASSERT_TRUE(apply(none, ConfigUpdate().calibration(raw_pair()), &first, &field, &changed).is_ok()) << field;
  EXPECT_FALSE(first.previous_calibration.has_value());  // nothing was installed before
  stereo::StereoCalibration other = raw_pair();
  other.left.fx = 250;
  other.source = "field";
  ASSERT_TRUE(apply(first, ConfigUpdate().calibration(other), &second, &field, &changed).is_ok()) << field;
  ASSERT_TRUE(second.previous_calibration.has_value());
  expect_same(raw_pair(), *second.previous_calibration);
  EXPECT_EQ((std::vector<std::string>{"calibration", "previous_calibration"}), changed);
  // Another change keeps both; installing the same one again changes nothing.
  ASSERT_TRUE(apply(second, ConfigUpdate().focus_distance_m(2), &focus, &field, &changed).is_ok());
  ASSERT_TRUE(focus.previous_calibration.has_value());
  expect_same(raw_pair(), *focus.previous_calibration);
  DeviceConfig same;
  ASSERT_TRUE(apply(second, ConfigUpdate().calibration(other), &same, &field, &changed).is_ok());
  EXPECT_TRUE(changed.empty());
  // Rolling back is installing the previous one: the replaced one becomes the previous.
  DeviceConfig back;
  ASSERT_TRUE(apply(second, ConfigUpdate().calibration(second.previous_calibration), &back, &field, &changed).is_ok());
  expect_same(raw_pair(), *back.calibration);
  expect_same(other, *back.previous_calibration);
  // Clearing keeps the cleared one.
  ASSERT_TRUE(apply(second, ConfigUpdate().calibration(std::nullopt), &cleared, &field, &changed).is_ok());
  EXPECT_FALSE(cleared.calibration.has_value());
  expect_same(other, *cleared.previous_calibration);
  // A client naming it is refused, naming it; so is a text assignment.
  v1::SetConfigRequest req;
  {
    DeviceConfig with;
    with.calibration = raw_pair();
    v1::Configuration pc;
    to_proto(with, &pc);
    *req.mutable_config()->mutable_previous_calibration() = pc.calibration();
  }
  req.mutable_update_mask()->add_paths("previous_calibration");
  DeviceConfig next;
  Status s = apply_update(second, req, &next, &changed, &field);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_EQ("previous_calibration", field);
  EXPECT_NE(std::string::npos, s.message().find("kept by the device")) << s.message();
  ConfigUpdate u;
  EXPECT_FALSE(parse_assignment("previous_calibration=none", &u).is_ok());
  std::string text;
  ASSERT_TRUE(get_value_text(first, "previous_calibration", &text).is_ok());
  EXPECT_EQ("none", text);
  // It persists, and a bad one names its own path.
  DeviceConfig read;
  ASSERT_TRUE(persisted_config_from_json(persisted_config_to_json(second, "1970-01-01T00:00:00Z"), &read).is_ok());
  ASSERT_TRUE(read.previous_calibration.has_value());
  expect_same(raw_pair(), *read.previous_calibration);
  DeviceConfig bad = second;
  bad.previous_calibration->left.fx = -1;
  field.clear();
  s = validate(bad, &field);
  EXPECT_EQ("previous_calibration.left.fx", field);
  EXPECT_EQ(0u, s.message().rfind("previous_calibration.left.fx", 0)) << s.message();
}

TEST(CalibrationConfig, AFieldInsideItCannotBeUpdatedAlone) {
  DeviceConfig cur, next;
  cur.calibration = raw_pair();
  v1::SetConfigRequest req;
  req.mutable_config()->mutable_calibration()->set_width(640);
  req.mutable_update_mask()->add_paths("calibration.width");
  std::string field;
  std::vector<std::string> changed;
  Status s = apply_update(cur, req, &next, &changed, &field);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_EQ("calibration.width", field);
  EXPECT_NE(std::string::npos, s.message().find("replaced whole")) << s.message();
  ConfigUpdate u;
  s = parse_assignment("calibration.left.fx=300", &u);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_NE(std::string::npos, s.message().find("calibration load")) << s.message();
  EXPECT_FALSE(parse_assignment("calibration=none", &u).is_ok());
}

TEST(CalibrationConfig, RefusalsNameTheField) {
  struct Case {
    const char* field;
    void (*spoil)(stereo::StereoCalibration*);
  };
  const Case cases[] = {
      {"calibration.width", [](stereo::StereoCalibration* c) { c->width = 0; }},
      {"calibration.width", [](stereo::StereoCalibration* c) { c->width = -5; }},
      {"calibration.height", [](stereo::StereoCalibration* c) { c->height = 40000; }},
      {"calibration.left.fx", [](stereo::StereoCalibration* c) { c->left.fx = kNaN; }},
      {"calibration.left.fy", [](stereo::StereoCalibration* c) { c->left.fy = -1; }},
      {"calibration.right.cx", [](stereo::StereoCalibration* c) { c->right.cx = INFINITY; }},
      {"calibration.right.cy", [](stereo::StereoCalibration* c) { c->right.cy = kNaN; }},
      {"calibration.left.distortion", [](stereo::StereoCalibration* c) { c->left.distortion.resize(7); }},
      {"calibration.right.distortion", [](stereo::StereoCalibration* c) { c->right.distortion[2] = kNaN; }},
      {"calibration.rotation", [](stereo::StereoCalibration* c) { c->rotation.fill(0); }},  // singular
      {"calibration.rotation", [](stereo::StereoCalibration* c) { c->rotation[0] = kNaN; }},
      {"calibration.rotation", [](stereo::StereoCalibration* c) { c->rotation = {-1, 0, 0, 0, 1, 0, 0, 0, 1}; }},
      {"calibration.translation_m", [](stereo::StereoCalibration* c) { c->translation_m = {0, 0, 0}; }},
      {"calibration.translation_m", [](stereo::StereoCalibration* c) { c->translation_m[1] = -INFINITY; }},
      {"calibration.source", [](stereo::StereoCalibration* c) { c->source.assign(5000, 'x'); }},
  };
  for (const auto& k : cases) {
    DeviceConfig c;
    c.calibration = raw_pair();
    k.spoil(&*c.calibration);
    std::string field;
    Status s = validate(c, &field);
    EXPECT_EQ(StatusCode::kInvalidArgument, s.code()) << k.field;
    EXPECT_EQ(k.field, field) << s.message();
    EXPECT_EQ(0u, s.message().find(k.field)) << s.message();
  }
  // A calibration of 0x0 through the proto, and sizes beyond int.
  v1::Configuration p;
  to_proto(DeviceConfig{}, &p);
  auto* pc = p.mutable_calibration();
  DeviceConfig c;
  c.calibration = raw_pair();
  v1::Configuration good;
  to_proto(c, &good);
  *pc = good.calibration();
  pc->set_width(0);
  pc->set_height(0);
  DeviceConfig back;
  std::string field;
  ASSERT_TRUE(from_proto(p, &back, &field).is_ok());
  EXPECT_FALSE(validate(back, &field).is_ok());
  EXPECT_EQ("calibration.width", field);
  pc->set_width(0xFFFFFFFFu);
  pc->set_height(120);
  ASSERT_TRUE(from_proto(p, &back, &field).is_ok());
  EXPECT_FALSE(validate(back, &field).is_ok());
  EXPECT_EQ("calibration.width", field);
  pc->clear_rotation();
  for (int i = 0; i < 1000; ++i) pc->add_rotation(1);
  EXPECT_FALSE(from_proto(p, &back, &field).is_ok());
  EXPECT_EQ("calibration.rotation", field);
}

TEST(CalibrationConfig, ASourceThatIsNotUtf8StillMakesAMessageThatParses) {
  DeviceConfig c;
  c.calibration = raw_pair();
  // A Latin-1 byte, a stray byte, a cut-off two-byte sequence, then good UTF-8.
  c.calibration->source = std::string("/calib/r\xE9glage-\xFF\xC3(.yml") + "\xE2\x82\xAC ok";
  v1::Configuration p;
  to_proto(c, &p);
  v1::Configuration wire;
  ASSERT_TRUE(wire.ParseFromString(p.SerializeAsString()));  // proto3 strings must be UTF-8
  EXPECT_EQ("/calib/r?glage-?" "?(.yml\xE2\x82\xAC ok", wire.calibration().source());
  EXPECT_FALSE(to_json(c).empty());
  // Cut to the limit on a character boundary.
  c.calibration->source.assign(kMaxCalibrationSourceBytes - 1, 'a');
  c.calibration->source += "\xE2\x82\xAC";
  to_proto(c, &p);
  EXPECT_EQ(kMaxCalibrationSourceBytes - 1, p.calibration().source().size());
}

TEST(CalibrationConfig, GetValueTextSaysNoneOrGivesTheValue) {
  DeviceConfig c;
  std::string t;
  ASSERT_TRUE(get_value_text(c, "calibration", &t).is_ok());
  EXPECT_EQ("none", t);
  ASSERT_TRUE(get_value_text(c, "calibration.left.fx", &t).is_ok());
  EXPECT_EQ("none", t);
  c.calibration = raw_pair();
  ASSERT_TRUE(get_value_text(c, "calibration", &t).is_ok());
  const auto j = nlohmann::json::parse(t);
  EXPECT_EQ(120, j["height"]);
  EXPECT_EQ(false, j["rectified"]);
  ASSERT_TRUE(get_value_text(c, "calibration.left.fx", &t).is_ok());
  EXPECT_EQ("201.5", t);
  EXPECT_TRUE(is_config_path("calibration.right.distortion"));
}

TEST(FrameMetaPlain, TravelsThroughTheAdapter) {
  FrameMeta m;
  m.width_px = 4;
  m.height_px = 2;
  m.pixel_format = PixelFormat::kRgb8;
  m.row_stride_bytes = 12;
  m.payload_bytes = 24;
  m.plain = true;
  v1::FrameHeader p;
  to_proto(m, &p);
  EXPECT_TRUE(p.plain());
  FrameMeta back;
  ASSERT_TRUE(from_proto(p, &back, 1 << 20).is_ok());
  EXPECT_TRUE(back.plain);
  EXPECT_FALSE(back.stale);
  EXPECT_TRUE(nlohmann::json::parse(to_json(m))["plain"].get<bool>());
  m.plain = false;
  to_proto(m, &p);
  ASSERT_TRUE(from_proto(p, &back, 1 << 20).is_ok());
  EXPECT_FALSE(back.plain);
}

TEST(StatisticsFields, TravelsThroughTheAdapterAndJson) {
  Statistics s;
  s.frames_plain = 12;
  s.gpu_faults = 3;
  s.gpu_recoveries = 2;
  s.exposure_to_sent_p50_ms = 17.5;
  s.exposure_to_sent_p99_ms = 41.25;
  s.matcher = "cuda";
  s.disparity_bad2_percent = 4.75;
  s.rectifying = true;
  s.enhanced_ready = true;
  s.disparity_source = DisparitySource::kMatcher;
  s.stages = {{"capture", 1, 1, 1}, {"rectify", 0.5, 0.5, 0.75}};
  v1::Statistics p;
  to_proto(s, &p);
  v1::Statistics wire;
  ASSERT_TRUE(wire.ParseFromString(p.SerializeAsString()));
  Statistics back;
  from_proto(wire, &back);
  EXPECT_EQ(12u, back.frames_plain);
  EXPECT_EQ(3u, back.gpu_faults);
  EXPECT_EQ(2u, back.gpu_recoveries);
  EXPECT_EQ(17.5, back.exposure_to_sent_p50_ms);
  EXPECT_EQ(41.25, back.exposure_to_sent_p99_ms);
  EXPECT_EQ("cuda", back.matcher);
  EXPECT_EQ(4.75, back.disparity_bad2_percent);
  EXPECT_TRUE(back.rectifying);
  EXPECT_TRUE(back.enhanced_ready);
  // The JSON that `depthcue-ctl stats --json` prints: proto names, enum names.
  const auto j = nlohmann::json::parse(to_json(s));
  EXPECT_EQ("DISPARITY_SOURCE_MATCHER", j["disparity_source"]);
  EXPECT_EQ("rectify", j["stages"][1]["name"]);
  EXPECT_EQ("12", j["frames_plain"]);  // 64-bit integers are strings in protobuf JSON
  EXPECT_EQ(4.75, j["disparity_bad2_percent"]);
  EXPECT_EQ(true, j["rectifying"]);
  EXPECT_EQ(true, j["enhanced_ready"]);
  EXPECT_EQ("cuda", j["matcher"]);
  EXPECT_EQ(41.25, j["exposure_to_sent_p99_ms"]);

  // Unknown bad-2.0: -1 on the wire (and in the JSON); a device that sends none
  // (built before the field) reads as unknown too, never as 0 %.
  Statistics unknown;
  EXPECT_EQ(-1, unknown.disparity_bad2_percent);
  unknown.disparity_bad2_percent = std::nan("");
  to_proto(unknown, &p);
  EXPECT_EQ(-1, p.disparity_bad2_percent());
  EXPECT_EQ(-1, nlohmann::json::parse(to_json(Statistics{}))["disparity_bad2_percent"]);
  p.clear_disparity_bad2_percent();
  from_proto(p, &back);
  EXPECT_EQ(-1, back.disparity_bad2_percent);
  EXPECT_FALSE(back.enhanced_ready);
  EXPECT_EQ("", back.matcher);
}

}  // namespace
}  // namespace depthcue::protocol
