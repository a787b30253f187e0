#include "depthcue/protocol/adapter.h"

#include <gtest/gtest.h>
#include <google/protobuf/descriptor.h>

#include <cmath>
#include <limits>

#include "apply_update.h"

namespace depthcue::protocol {
namespace {

TEST(Adapter, DefaultConfigurationRoundTripsExactly) {
  DeviceConfig c;
  v1::Configuration p;
  to_proto(c, &p);
  DeviceConfig back;
  ASSERT_TRUE(from_proto(p, &back).is_ok());
  EXPECT_TRUE(changed_paths(c, back).empty());
  EXPECT_TRUE(validate(back).is_ok());
}

TEST(Adapter, EveryParamsFieldHasItsOwnPath) {
  // Setting any one leaf to another valid value changes exactly that leaf: the
  // mapping loses no field and maps no two fields onto one.
  const DeviceConfig base;
  const std::vector<std::string> leaves = config_leaf_paths();
  EXPECT_GE(leaves.size(), 22u);
  for (const auto& path : leaves) {
    // The calibration is one value, installed whole (CalibrationConfig tests).
    if (path == "calibration" || path == "previous_calibration") continue;
    std::string value;
    if (path == "focus.mode") value = "disparity";
    else if (path == "stereo.source") value = "ground_truth";
    else if (path == "stereo.max_disparity_px") value = "64";
    else if (path == "decomposition.levels") value = "3";
    else if (path == "refinement.mode") value = "paper";
    else if (path == "refinement.fill_median.radius_px") value = "4";
    else if (path == "temporal.max_hold_frames" || path == "temporal.confirm_frames") value = "3";
    else if (path == "contrast.gamma") value = "0.5,0.25";
    else if (path.size() > 8 && path.substr(path.size() - 8) == ".enabled") value = "off";
    else if (path == "camera.calibrated") value = "on";
    else {
      std::string current;
      ASSERT_TRUE(get_value_text(base, path, &current).is_ok());
      value = current == "0.75" ? "0.625" : "0.75";  // any valid value other than the default
    }
    ConfigUpdate u;
    ASSERT_TRUE(parse_assignment(path + "=" + value, &u).is_ok()) << path;
    EXPECT_EQ(std::vector<std::string>{path}, changed_paths(base, u.values)) << path;
  }
}

TEST(Adapter, PartialUpdateChangesOnlyTheNamedFields) {
  DeviceConfig cur;
  ConfigUpdate u;
  u.focus_distance_m(3.0f);
  u.values.params.aperture_mm = 99.0f;  // not named: must not change
  DeviceConfig next;
  std::string field;
  std::vector<std::string> changed;
  ASSERT_TRUE(apply(cur, u, &next, &field, &changed).is_ok());
  EXPECT_FLOAT_EQ(3.0f, next.params.focus_distance_m);
  EXPECT_FLOAT_EQ(cur.params.aperture_mm, next.params.aperture_mm);
  EXPECT_EQ(std::vector<std::string>{"focus.distance_m"}, changed);  // mode was distance already
}

TEST(Adapter, InvalidValuesAreRefusedNamingTheField) {
  const DeviceConfig cur;
  struct Case {
    std::string assignment;
    std::string field;
  } cases[] = {
      {"focus.distance_m=nan", "focus.distance_m"},
      {"focus.distance_m=-2", "focus.distance_m"},
      {"dof.aperture_mm=-1", "dof.aperture_mm"},
      {"decomposition.levels=0", "decomposition.levels"},
      {"decomposition.levels=99", "decomposition.levels"},
      {"contrast.gamma=1,2,17", "contrast.gamma"},
      {"desat.xi=0", "desat.xi"},
      {"usm.rho_l_per_px=inf", "usm.rho_l_per_px"},
      {"stereo.max_disparity_px=100", "stereo.max_disparity_px"},
      {"camera.baseline_m=0", "camera.baseline_m"},
  };
  for (const auto& c : cases) {
    ConfigUpdate u;
    ASSERT_TRUE(parse_assignment(c.assignment, &u).is_ok()) << c.assignment;
    DeviceConfig next;
    next.params.levels = 7;  // sentinel: must stay untouched on failure
    std::string field;
    Status s = apply(cur, u, &next, &field);
    EXPECT_EQ(StatusCode::kInvalidArgument, s.code()) << c.assignment;
    EXPECT_EQ(c.field, field) << c.assignment;
    EXPECT_EQ(0u, s.message().find(c.field)) << s.message();
    EXPECT_EQ(7, next.params.levels) << "a refused update wrote its result";
  }
}

TEST(Adapter, UnknownPathsAndEmptyMasksAreRefused) {
  const DeviceConfig cur;
  DeviceConfig next;
  std::string field;
  ConfigUpdate u;
  u.effect("sparkle", true);  // no such effect
  Status s = apply(cur, u, &next, &field);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_EQ("sparkle.enabled", field);
  EXPECT_NE(std::string::npos, s.message().find("not a configuration field")) << s.message();

  ConfigUpdate empty;
  s = apply(cur, empty, &next, &field);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_EQ("set_config.update_mask", field);
}

TEST(Adapter, UnknownEnumNumbersAndTooManyGainsAreRefused) {
  v1::Configuration p;
  to_proto(DeviceConfig{}, &p);
  p.mutable_focus()->set_mode(static_cast<v1::FocusMode>(7));
  DeviceConfig c;
  std::string field;
  EXPECT_EQ(StatusCode::kInvalidArgument, from_proto(p, &c, &field).code());
  EXPECT_EQ("focus.mode", field);
  to_proto(DeviceConfig{}, &p);
  for (int i = 0; i < 9; ++i) p.mutable_contrast()->add_gamma(1.0f);
  EXPECT_EQ(StatusCode::kInvalidArgument, from_proto(p, &c, &field).code());
  EXPECT_EQ("contrast.gamma", field);
  to_proto(DeviceConfig{}, &p);
  p.mutable_stereo()->set_source(v1::DISPARITY_SOURCE_NONE);  // reported, never settable
  EXPECT_EQ(StatusCode::kInvalidArgument, from_proto(p, &c, &field).code());
}

TEST(Adapter, FewerGainsLeaveTheRestNeutral) {
  ConfigUpdate u;
  ASSERT_TRUE(parse_assignment("contrast.gamma=2,3", &u).is_ok());
  EXPECT_FLOAT_EQ(2.0f, u.values.params.gamma[0]);
  EXPECT_FLOAT_EQ(3.0f, u.values.params.gamma[1]);
  for (int i = 2; i < kMaxLevels; ++i) EXPECT_FLOAT_EQ(1.0f, u.values.params.gamma[i]);
}

TEST(Adapter, ParseAssignmentReadsEveryFieldType) {
  ConfigUpdate u;
  ASSERT_TRUE(parse_assignment("focus.mode=disparity", &u).is_ok());
  ASSERT_TRUE(parse_assignment("focus.disparity_px=12.5", &u).is_ok());
  ASSERT_TRUE(parse_assignment("dof.enabled=off", &u).is_ok());
  ASSERT_TRUE(parse_assignment("decomposition.levels=4", &u).is_ok());
  ASSERT_TRUE(parse_assignment("stereo.source=GROUND_TRUTH", &u).is_ok());
  EXPECT_EQ(FocusMode::kDisparity, u.values.params.focus_mode);
  EXPECT_FLOAT_EQ(12.5f, u.values.params.focus_disparity_px);
  EXPECT_FALSE(u.values.params.effects.dof);
  EXPECT_EQ(4, u.values.params.levels);
  EXPECT_EQ(DisparitySource::kGroundTruth, u.values.stereo.source);
  EXPECT_EQ(5u, u.paths.size());
  ASSERT_TRUE(parse_assignment("focus.distance_m=nan", &u).is_ok());  // the device judges it
  EXPECT_TRUE(std::isnan(u.values.params.focus_distance_m));
}

TEST(Adapter, ParseAssignmentErrorsNameThePathAndText) {
  ConfigUpdate u;
  Status s = parse_assignment("focus.distance_m=three", &u);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_NE(std::string::npos, s.message().find("focus.distance_m = 'three' is not a number")) << s.message();
  s = parse_assignment("decomposition.levels=-1", &u);
  EXPECT_NE(std::string::npos, s.message().find("non-negative integer")) << s.message();
  s = parse_assignment("dof.enabled=maybe", &u);
  EXPECT_NE(std::string::npos, s.message().find("on or off")) << s.message();
  s = parse_assignment("focus.mode=sideways", &u);
  EXPECT_NE(std::string::npos, s.message().find("distance, disparity")) << s.message();
  s = parse_assignment("focus=3", &u);
  EXPECT_NE(std::string::npos, s.message().find("is a group")) << s.message();
  s = parse_assignment("nothing.here=3", &u);
  EXPECT_NE(std::string::npos, s.message().find("not a configuration field")) << s.message();
  s = parse_assignment("no_equals_sign", &u);
  EXPECT_NE(std::string::npos, s.message().find("KEY=VALUE")) << s.message();
  EXPECT_TRUE(u.paths.empty());
}

// A path with an empty part names no field. "." resolved to no field at all and
// get_value_text / parse_assignment took the last of none (undefined behaviour;
// found by the assignment fuzz target); "focus..distance_m" named focus.distance_m.
TEST(Adapter, PathsWithAnEmptyPartNameNothing) {
  const DeviceConfig c;
  for (const char* path : {".", "..", "focus.", ".focus", "focus..distance_m", ".focus.distance_m"}) {
    EXPECT_FALSE(is_config_path(path)) << path;
    std::string t;
    EXPECT_EQ(StatusCode::kNotFound, get_value_text(c, path, &t).code()) << path;
    ConfigUpdate u;
    const Status s = parse_assignment(std::string(path) + "=6", &u);
    EXPECT_EQ(StatusCode::kInvalidArgument, s.code()) << path;
    EXPECT_NE(std::string::npos, s.message().find("not a configuration field")) << s.message();
    EXPECT_TRUE(u.paths.empty()) << path;
    // Nor does the device take it in an update mask.
    v1::SetConfigRequest req;
    to_proto(c, req.mutable_config());
    req.mutable_update_mask()->add_paths(path);
    DeviceConfig next;
    std::vector<std::string> changed;
    std::string field;
    EXPECT_EQ(StatusCode::kInvalidArgument, apply_update(c, req, &next, &changed, &field).code()) << path;
  }
  EXPECT_TRUE(is_config_path("focus.distance_m"));
  EXPECT_TRUE(is_config_path("focus"));
}

TEST(Adapter, GetValueTextOfLeavesGroupsAndAll) {
  DeviceConfig c;
  c.params.focus_distance_m = 2.5f;
  c.params.effects.dof = true;
  c.params.focus_mode = FocusMode::kDistance;
  std::string t;
  ASSERT_TRUE(get_value_text(c, "focus.distance_m", &t).is_ok());
  EXPECT_EQ("2.5", t);
  ASSERT_TRUE(get_value_text(c, "dof.enabled", &t).is_ok());
  EXPECT_EQ("on", t);
  ASSERT_TRUE(get_value_text(c, "focus.mode", &t).is_ok());
  EXPECT_EQ("distance", t);
  c.params.gamma[0] = 2.5f;
  for (int i = 1; i < kMaxLevels; ++i) c.params.gamma[i] = 1.0f;
  c.params.gamma[2] = 0.125f;
  ASSERT_TRUE(get_value_text(c, "contrast.gamma", &t).is_ok());
  EXPECT_EQ("2.5,1,0.125,1,1,1,1,1", t);
  ASSERT_TRUE(get_value_text(c, "focus", &t).is_ok());
  EXPECT_NE(std::string::npos, t.find("\"distance_m\":2.5")) << t;
  ASSERT_TRUE(get_value_text(c, "", &t).is_ok());
  EXPECT_NE(std::string::npos, t.find("\"decomposition\"")) << t;
  EXPECT_EQ(StatusCode::kNotFound, get_value_text(c, "focus.nope", &t).code());
}

TEST(Adapter, PersistedConfigRoundTripsAndMissingKeysTakeDefaults) {
  DeviceConfig c;
  c.params.focus_distance_m = 7.25f;
  c.params.effects.desaturation = false;
  const std::string json = persisted_config_to_json(c, "2024-01-01T00:00:00Z");
  DeviceConfig back;
  ASSERT_TRUE(persisted_config_from_json(json, &back).is_ok());
  EXPECT_TRUE(changed_paths(c, back).empty());

  ASSERT_TRUE(persisted_config_from_json(R"({"format_version":1,"config":{"focus":{"distance_m":9}}})", &back).is_ok());
  EXPECT_FLOAT_EQ(9.0f, back.params.focus_distance_m);
  EXPECT_EQ(DeviceConfig{}.params.levels, back.params.levels);
  EXPECT_TRUE(back.params.effects.dof);
}

TEST(Adapter, PersistedConfigErrors) {
  DeviceConfig out;
  EXPECT_EQ(StatusCode::kBadFormat, persisted_config_from_json("{\"format_version\":1,", &out).code());
  EXPECT_EQ(StatusCode::kBadFormat, persisted_config_from_json("[]", &out).code());
  EXPECT_EQ(StatusCode::kBadFormat, persisted_config_from_json("", &out).code());
  Status s = persisted_config_from_json(R"({"config":{"focus":{"colour":1}}})", &out);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_NE(std::string::npos, s.message().find("colour")) << s.message();
  s = persisted_config_from_json(R"({"config":{"dof":{"aperture_mm":-5}}})", &out);
  EXPECT_EQ(StatusCode::kInvalidArgument, s.code());
  EXPECT_NE(std::string::npos, s.message().find("dof.aperture_mm")) << s.message();
  s = persisted_config_from_json(R"({"format_version":2})", &out);
  EXPECT_NE(std::string::npos, s.message().find("format_version 2")) << s.message();
}

// A config file nested far deeper than any configuration is refused, and the
// process survives it: the merge with the defaults recursed once per level, so
// this 900 kB file (the store reads up to 1 MiB) overflowed the stack.
TEST(Adapter, PersistedConfigNestedTooDeepIsRefused) {
  constexpr int kLevels = 150000;
  std::string objects;
  for (int i = 0; i < kLevels; ++i) objects += "{\"a\":";
  objects += "1" + std::string(kLevels, '}');
  DeviceConfig out;
  Status s = persisted_config_from_json(objects, &out);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_NE(std::string::npos, s.message().find("nested more than 32 levels")) << s.message();
  // Arrays, inside a key the file may have.
  const std::string arrays = "{\"config\":{\"contrast\":{\"gamma\":" + std::string(kLevels, '[') + "1" +
                             std::string(kLevels, ']') + "}}}";
  s = persisted_config_from_json(arrays, &out);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_NE(std::string::npos, s.message().find("nested")) << s.message();
  // At the limit it is the schema that refuses the file, not the depth.
  std::string at_limit;
  for (int i = 0; i < 31; ++i) at_limit += "{\"a\":";
  at_limit += "1" + std::string(31, '}');
  s = persisted_config_from_json(at_limit, &out);
  EXPECT_EQ(StatusCode::kBadFormat, s.code());
  EXPECT_EQ(std::string::npos, s.message().find("nested")) << s.message();
}

TEST(Adapter, FrameMetaRoundTripAndChecks) {
  FrameMeta m;
  m.subscription_id = 3;
  m.stream = StreamKind::kDisparity;
  m.capture_sequence = 77;
  m.output_sequence = 70;
  m.width_px = 32;
  m.height_px = 8;
  m.pixel_format = PixelFormat::kDisparityF32;
  m.codec = Codec::kRaw;
  m.row_stride_bytes = 128;
  m.payload_bytes = 1024;
  m.config_generation = 5;
  m.disparity_source = DisparitySource::kGroundTruth;
  m.stages = {{"capture", 1200}, {"stereo", 3}};
  v1::FrameHeader p;
  to_proto(m, &p);
  FrameMeta back;
  ASSERT_TRUE(from_proto(p, &back, 1 << 20).is_ok());
  EXPECT_EQ(m.capture_sequence, back.capture_sequence);
  EXPECT_EQ(m.config_generation, back.config_generation);
  ASSERT_EQ(2u, back.stages.size());
  EXPECT_EQ("stereo", back.stages[1].name);
  EXPECT_EQ(DisparitySource::kGroundTruth, back.disparity_source);

  p.set_payload_bytes(1000);  // does not match stride * height
  EXPECT_EQ(StatusCode::kBadFormat, from_proto(p, &back, 1 << 20).code());
  p.set_payload_bytes(1024);
  EXPECT_EQ(StatusCode::kBadFormat, from_proto(p, &back, 1000).code());  // over the limit
  p.set_width_px(0);
  EXPECT_EQ(StatusCode::kBadFormat, from_proto(p, &back, 1 << 20).code());
  to_proto(m, &p);
  p.set_codec(static_cast<v1::Codec>(9));
  EXPECT_EQ(StatusCode::kBadFormat, from_proto(p, &back, 1 << 20).code());
}

// H.264: the defaults resolved, the fields through the wire both ways, refusals
// that name the field and the value as sent, and the fields ignored (0) with
// another codec.
TEST(Adapter, SubscribeOptionsH264) {
  v1::SubscribeRequest r;
  r.set_stream(v1::STREAM_KIND_ENHANCED);
  r.set_codec(v1::CODEC_H264);
  SubscribeOptions o;
  std::string field;
  ASSERT_TRUE(from_proto(r, &o, &field).is_ok());
  EXPECT_EQ(Codec::kH264, o.codec);
  EXPECT_EQ(kDefaultH264BitrateKbps, o.h264_bitrate_kbps);
  EXPECT_EQ(kDefaultH264BitrateKbps / 15, o.h264_vbv_buffer_kbit);
  EXPECT_EQ(kDefaultH264RefreshFrames, o.h264_refresh_frames);
  o.h264_bitrate_kbps = 8000;
  o.h264_vbv_buffer_kbit = 300;
  o.h264_refresh_frames = 12;
  v1::SubscribeRequest back;
  to_proto(o, &back);
  SubscribeOptions again;
  ASSERT_TRUE(from_proto(back, &again, &field).is_ok());
  EXPECT_EQ(8000, again.h264_bitrate_kbps);
  EXPECT_EQ(300, again.h264_vbv_buffer_kbit);
  EXPECT_EQ(12, again.h264_refresh_frames);

  r.set_h264_refresh_frames(4294967295u);
  EXPECT_EQ(StatusCode::kInvalidArgument, from_proto(r, &o, &field).code());
  EXPECT_EQ("subscribe.h264_refresh_frames", field);
  Status st = from_proto(r, &o, &field);
  EXPECT_NE(std::string::npos, st.message().find("= 4294967295 is out of range [2, 300]")) << st.message();
  r.set_h264_refresh_frames(0);
  r.set_h264_vbv_buffer_kbit(9);
  EXPECT_EQ(StatusCode::kInvalidArgument, from_proto(r, &o, &field).code());
  EXPECT_EQ("subscribe.h264_vbv_buffer_kbit", field);
  r.set_h264_vbv_buffer_kbit(0);
  r.set_max_rate_fps(15);
  EXPECT_EQ(StatusCode::kInvalidArgument, from_proto(r, &o, &field).code());
  EXPECT_EQ("subscribe.max_rate_fps", field);
  r.set_max_rate_fps(0);
  r.set_stream(v1::STREAM_KIND_DISPARITY);
  EXPECT_EQ(StatusCode::kInvalidArgument, from_proto(r, &o, &field).code());
  EXPECT_EQ("subscribe.codec", field);

  // JPEG: the H.264 fields, however odd, are ignored.
  r.set_stream(v1::STREAM_KIND_ENHANCED);
  r.set_codec(v1::CODEC_JPEG);
  r.set_h264_bitrate_kbps(4294967295u);
  r.set_h264_refresh_frames(1);
  ASSERT_TRUE(from_proto(r, &o, &field).is_ok());
  EXPECT_EQ(0, o.h264_bitrate_kbps);
  EXPECT_EQ(0, o.h264_refresh_frames);
  Codec c;
  ASSERT_TRUE(parse_codec("h264", &c).is_ok());
  EXPECT_EQ(Codec::kH264, c);
  EXPECT_STREQ("h264", to_string(Codec::kH264));
}

TEST(Adapter, SubscribeOptionsDefaultsAndRanges) {
  v1::SubscribeRequest r;
  r.set_stream(v1::STREAM_KIND_ENHANCED);
  r.set_codec(v1::CODEC_JPEG);
  SubscribeOptions o;
  std::string field;
  ASSERT_TRUE(from_proto(r, &o, &field).is_ok());
  EXPECT_EQ(kDefaultJpegQuality, o.jpeg_quality);
  EXPECT_EQ(kDefaultQueueDepth, o.queue_depth);
  r.set_queue_depth(99);
  EXPECT_EQ(StatusCode::kInvalidArgument, from_proto(r, &o, &field).code());
  EXPECT_EQ("subscribe.queue_depth", field);
  r.set_queue_depth(0);
  r.set_stream(v1::STREAM_KIND_DISPARITY);
  EXPECT_EQ(StatusCode::kInvalidArgument, from_proto(r, &o, &field).code());
  EXPECT_EQ("subscribe.codec", field);
  r.set_stream(v1::STREAM_KIND_UNSPECIFIED);
  EXPECT_EQ(StatusCode::kInvalidArgument, from_proto(r, &o, &field).code());
  EXPECT_EQ("subscribe.stream", field);
  r.set_stream(v1::STREAM_KIND_RAW_LEFT);
  r.set_max_rate_fps(std::numeric_limits<float>::quiet_NaN());
  EXPECT_EQ(StatusCode::kInvalidArgument, from_proto(r, &o, &field).code());
  EXPECT_EQ("subscribe.max_rate_fps", field);
}

TEST(Adapter, ResultsMapOneToOneAndUnspecifiedIsAnError) {
  for (StatusCode c : {StatusCode::kOk, StatusCode::kInvalidArgument, StatusCode::kNotFound,
                       StatusCode::kUnavailable, StatusCode::kIoError, StatusCode::kBadFormat,
                       StatusCode::kFailedPrecondition, StatusCode::kInternal, StatusCode::kTimeout,
                       StatusCode::kAborted}) {
    const Result r = to_result(Status(c, "m"));
    v1::Result p;
    to_proto(r, &p);
    EXPECT_NE(v1::RESULT_CODE_UNSPECIFIED, p.code());
    EXPECT_EQ(c, to_status(from_proto(p)).code());
  }
  v1::Result unspecified;
  const Result r = from_proto(unspecified);
  EXPECT_FALSE(r.ok());
  EXPECT_NE(std::string::npos, r.message.find("unspecified")) << r.message;
}

TEST(Adapter, EventsRoundTrip) {
  Event e;
  e.kind = Event::Kind::kConfigChanged;
  e.event_sequence = 4;
  e.generation = 9;
  e.paths = {"focus.distance_m"};
  e.text = "127.0.0.1:5000";
  v1::Event p;
  to_proto(e, &p);
  Event back;
  ASSERT_TRUE(from_proto(p, &back).is_ok());
  EXPECT_EQ(Event::Kind::kConfigChanged, back.kind);
  EXPECT_EQ(9u, back.generation);
  EXPECT_EQ(e.paths, back.paths);
  EXPECT_NE(std::string::npos, back.describe().find("generation 9"));
  v1::Event none;
  EXPECT_EQ(StatusCode::kBadFormat, from_proto(none, &back).code());
}

// An event's name is its field in the schema's `oneof kind` where a device sends it,
// and the SDK's own three are named as the CLI and the Python bindings print them.
TEST(Adapter, EventKindNamesAreTheSchemaFieldNames) {
  for (Event::Kind k : {Event::Kind::kCameraLost, Event::Kind::kCameraBack, Event::Kind::kConfigChanged,
                        Event::Kind::kStreamState, Event::Kind::kProcessingFault,
                        Event::Kind::kProcessingRecovered}) {
    Event e;
    e.kind = k;
    v1::Event p;
    to_proto(e, &p);
    const auto* field = p.GetDescriptor()->FindFieldByNumber(static_cast<int>(p.kind_case()));
    ASSERT_NE(field, nullptr) << to_string(k);
    EXPECT_EQ(field->name(), to_string(k));
  }
  EXPECT_STREQ("frozen", to_string(Event::Kind::kFrozen));
  EXPECT_STREQ("late", to_string(Event::Kind::kLate));
  EXPECT_STREQ("stalled", to_string(Event::Kind::kStalled));
}

// The frozen / late / fail-safe fields: the content hash (all 64 bits), why a frame
// is plain (only when it is plain; a reason from a newer device reads as none), the
// deadline counter; and the SDK's own events, which have no wire form.
TEST(Adapter, ContentHashPlainReasonAndDeadlineCounterRoundTrip) {
  FrameMeta m;
  m.width_px = 4;
  m.height_px = 2;
  m.row_stride_bytes = 12;
  m.payload_bytes = 24;
  m.content_hash = 0xfedcba9876543210ull;
  m.plain = true;
  m.plain_reason = PlainReason::kDeadline;
  v1::FrameHeader p;
  to_proto(m, &p);
  EXPECT_EQ(v1::PLAIN_REASON_DEADLINE, p.plain_reason());
  FrameMeta back;
  ASSERT_TRUE(from_proto(p, &back, 1 << 20).is_ok());
  EXPECT_EQ(0xfedcba9876543210ull, back.content_hash);
  EXPECT_TRUE(back.plain);
  EXPECT_EQ(PlainReason::kDeadline, back.plain_reason);
  EXPECT_STREQ("deadline", to_string(back.plain_reason));
  p.set_plain_reason(static_cast<v1::PlainReason>(99));
  ASSERT_TRUE(from_proto(p, &back, 1 << 20).is_ok());
  EXPECT_EQ(PlainReason::kNone, back.plain_reason);
  m.plain = false;  // a reason without plain is not sent
  to_proto(m, &p);
  EXPECT_EQ(v1::PLAIN_REASON_UNSPECIFIED, p.plain_reason());
  // A header from a device built before the fields: no hash, no reason.
  v1::FrameHeader old;
  old.CopyFrom(p);
  old.clear_content_hash();
  old.clear_plain_reason();
  old.set_plain(true);
  ASSERT_TRUE(from_proto(old, &back, 1 << 20).is_ok());
  EXPECT_EQ(0u, back.content_hash);
  EXPECT_EQ(PlainReason::kNone, back.plain_reason);

  Statistics st;
  st.frames_deadline_missed = 12;
  v1::Statistics ps;
  to_proto(st, &ps);
  Statistics st_back;
  from_proto(ps, &st_back);
  EXPECT_EQ(12u, st_back.frames_deadline_missed);

  Event e;
  e.kind = Event::Kind::kLate;
  e.raised = false;
  e.subscription_id = 2;
  e.text = "3 frames in a row within the limit";
  EXPECT_NE(std::string::npos, e.describe().find("late cleared: stream enhanced (subscription 2)")) << e.describe();
  v1::Event pe;
  to_proto(e, &pe);
  EXPECT_EQ(v1::Event::KIND_NOT_SET, pe.kind_case());
}

}  // namespace
}  // namespace depthcue::protocol
