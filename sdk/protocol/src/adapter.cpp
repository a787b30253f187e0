// The one adapter between the generated protocol types and the domain types
// (depthcue/protocol/adapter.h), part 1: the conversions, the JSON forms and the
// persisted configuration. The configuration paths and the `a.b=c` language are
// config_paths.cpp.
#include "depthcue/protocol/adapter.h"

#include <google/protobuf/util/field_mask_util.h>
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>

#include "depthcue/protocol/utf8.h"
#include "depthcue/protocol/version.h"
#include "adapter_internal.h"

namespace depthcue::protocol {

namespace pb = google::protobuf;
using pb::util::FieldMaskUtil;
using namespace adapter_internal;

// --- enums -----------------------------------------------------------------
v1::StreamKind to_proto(StreamKind s) { return static_cast<v1::StreamKind>(static_cast<int>(s)); }
v1::Codec to_proto(Codec c) { return static_cast<v1::Codec>(static_cast<int>(c)); }
v1::DisparitySource to_proto(DisparitySource s) {
  return static_cast<v1::DisparitySource>(static_cast<int>(s));
}
bool from_proto(v1::StreamKind in, StreamKind* out) {
  if (in != v1::STREAM_KIND_ENHANCED && in != v1::STREAM_KIND_DISPARITY && in != v1::STREAM_KIND_RAW_LEFT &&
      in != v1::STREAM_KIND_RAW_PAIR)
    return false;
  *out = static_cast<StreamKind>(static_cast<int>(in));
  return true;
}
bool from_proto(v1::Codec in, Codec* out) {
  if (in != v1::CODEC_RAW && in != v1::CODEC_JPEG && in != v1::CODEC_H264) return false;
  *out = static_cast<Codec>(static_cast<int>(in));
  return true;
}
bool from_proto(v1::DisparitySource in, DisparitySource* out) {
  if (in < v1::DISPARITY_SOURCE_AUTO || in > v1::DISPARITY_SOURCE_NONE) return false;
  *out = static_cast<DisparitySource>(static_cast<int>(in));
  return true;
}
namespace {
bool from_proto(v1::PixelFormat in, PixelFormat* out) {
  if (in < v1::PIXEL_FORMAT_RGB8 || in > v1::PIXEL_FORMAT_DISPARITY_F32) return false;
  *out = static_cast<PixelFormat>(static_cast<int>(in));
  return true;
}

void to_proto(const stereo::CameraIntrinsics& c, v1::CameraIntrinsics* out) {
  out->set_fx(c.fx);
  out->set_fy(c.fy);
  out->set_cx(c.cx);
  out->set_cy(c.cy);
  for (double d : c.distortion) out->add_distortion(d);
}

void to_proto(const stereo::StereoCalibration& c, v1::StereoCalibration* out) {
  out->Clear();
  out->set_width(static_cast<std::uint32_t>(std::max(c.width, 0)));
  out->set_height(static_cast<std::uint32_t>(std::max(c.height, 0)));
  to_proto(c.left, out->mutable_left());
  to_proto(c.right, out->mutable_right());
  for (double r : c.rotation) out->add_rotation(r);
  for (double t : c.translation_m) out->add_translation_m(t);
  out->set_rectified(c.rectified);
  out->set_source(valid_utf8(c.source, kMaxCalibrationSourceBytes));
}

void from_proto(const v1::CameraIntrinsics& in, stereo::CameraIntrinsics* out) {
  out->fx = in.fx();
  out->fy = in.fy();
  out->cx = in.cx();
  out->cy = in.cy();
  out->distortion.assign(in.distortion().begin(), in.distortion().end());
}

// What the domain type cannot hold (R and T of another size); ranges are
// validate_calibration's.
Status from_proto(const v1::StereoCalibration& in, stereo::StereoCalibration* out, std::string* field) {
  if (in.rotation_size() != 9)
    return bad_field(field, "calibration.rotation",
                     "calibration.rotation has " + std::to_string(in.rotation_size()) +
                         " values, must have 9 (R, row-major)");
  if (in.translation_m_size() != 3)
    return bad_field(field, "calibration.translation_m",
                     "calibration.translation_m has " + std::to_string(in.translation_m_size()) +
                         " values, must have 3 (T, metres)");
  stereo::StereoCalibration c;
  // uint32 values beyond int range would wrap: keep them out of range instead.
  c.width = static_cast<int>(std::min<std::uint32_t>(in.width(), 1u << 30));
  c.height = static_cast<int>(std::min<std::uint32_t>(in.height(), 1u << 30));
  from_proto(in.left(), &c.left);
  from_proto(in.right(), &c.right);
  for (int i = 0; i < 9; ++i) c.rotation[static_cast<std::size_t>(i)] = in.rotation(i);
  for (int i = 0; i < 3; ++i) c.translation_m[static_cast<std::size_t>(i)] = in.translation_m(i);
  c.rectified = in.rectified();
  c.source = in.source();
  *out = std::move(c);
  return Status::ok();
}

void to_proto(const FocusStatus& f, v1::FocusStatus* out) {
  out->set_reason(f.known ? static_cast<v1::FocusReason>(static_cast<int>(f.reason)) : v1::FOCUS_REASON_UNSPECIFIED);
  out->set_distance_m(f.distance_m);
  out->set_disparity_px(f.disparity_px);
  out->set_obstacle_distance_m(f.obstacle_distance_m);
  out->set_ground_found(f.ground_found);
}

// A reason this side does not know (a newer device's) reads as not known.
FocusStatus from_proto(const v1::FocusStatus& in) {
  FocusStatus f;
  const int r = in.reason();
  f.known = r >= static_cast<int>(FocusReason::kManual) && r <= static_cast<int>(FocusReason::kNoDisparity);
  if (f.known) f.reason = static_cast<FocusReason>(r);
  f.distance_m = in.distance_m();
  f.disparity_px = in.disparity_px();
  f.obstacle_distance_m = in.obstacle_distance_m();
  f.ground_found = in.ground_found();
  return f;
}

}  // namespace

// --- configuration ------------------------------------------------------------
void to_proto(const DeviceConfig& c, v1::Configuration* out) {
  const Params& p = c.params;
  out->Clear();
  auto* d = out->mutable_decomposition();
  d->set_levels(static_cast<std::uint32_t>(std::max(p.levels, 0)));
  d->set_sigma_image_delta_e2(p.sigma_image);
  d->set_sigma_disparity_px2(p.sigma_disparity);
  d->set_refinement_epsilon(p.epsilon);
  auto* rf = out->mutable_refinement();
  rf->set_mode(p.refinement == Refinement::kPaper ? v1::REFINEMENT_MODE_PAPER : v1::REFINEMENT_MODE_FILL_MEDIAN);
  auto* fm = rf->mutable_fill_median();
  fm->set_radius_px(static_cast<std::uint32_t>(std::max(p.fill_median.radius, 0)));
  fm->set_sigma_color_levels(p.fill_median.sigma_color);
  fm->set_sigma_space_px(p.fill_median.sigma_space);
  auto* f = out->mutable_focus();
  f->set_mode(p.focus_mode == FocusMode::kDisparity ? v1::FOCUS_MODE_DISPARITY
              : p.focus_mode == FocusMode::kNearest ? v1::FOCUS_MODE_NEAREST
                                                    : v1::FOCUS_MODE_DISTANCE);
  f->set_distance_m(p.focus_distance_m);
  f->set_disparity_px(p.focus_disparity_px);
  auto* roi = f->mutable_roi();
  roi->set_x(p.focus_roi.x);
  roi->set_y(p.focus_roi.y);
  roi->set_w(p.focus_roi.w);
  roi->set_h(p.focus_roi.h);
  auto* nf = f->mutable_nearest();
  nf->set_percentile(p.focus_nearest.percentile);
  nf->set_ground_tolerance_px(p.focus_nearest.ground_tolerance_px);
  nf->set_hysteresis(p.focus_nearest.hysteresis);
  nf->set_max_speed_dioptres_per_s(p.focus_nearest.max_speed_dioptres_per_s);
  nf->set_ground_height_m(p.focus_nearest.ground_height_m);
  auto* dof = out->mutable_dof();
  dof->set_enabled(p.effects.dof);
  dof->set_aperture_mm(p.aperture_mm);
  dof->set_lens_image_distance_mm(p.lens_image_distance_mm);
  dof->set_image_scale_px_per_mm(p.image_scale_px_per_mm);
  auto* lc = out->mutable_contrast();
  lc->set_enabled(p.effects.local_contrast);
  for (float g : p.gamma) lc->add_gamma(g);
  auto* usm = out->mutable_usm();
  usm->set_enabled(p.effects.depth_usm);
  usm->set_rho_l_per_px(p.rho);
  auto* ds = out->mutable_desat();
  ds->set_enabled(p.effects.desaturation);
  ds->set_xi(p.xi);
  auto* cam = out->mutable_camera();
  cam->set_focal_length_px(p.camera.focal_length_px);
  cam->set_baseline_m(p.camera.baseline_m);
  cam->set_calibrated(p.camera.calibrated);
  auto* st = out->mutable_stereo();
  st->set_source(to_proto(c.stereo.source));
  st->set_max_disparity_px(static_cast<std::uint32_t>(std::max(c.stereo.max_disparity_px, 0)));
  auto* tf = out->mutable_temporal();
  tf->set_enabled(c.temporal.enabled);
  tf->set_a_max(c.temporal.filter.a_max);
  tf->set_tau_image_levels2(c.temporal.filter.tau_image);
  tf->set_tau_disparity_px2(c.temporal.filter.tau_disparity);
  tf->set_max_hold_frames(static_cast<std::uint32_t>(std::max(c.temporal.filter.max_hold_frames, 0)));
  tf->set_confirm_frames(static_cast<std::uint32_t>(std::max(c.temporal.filter.confirm_frames, 0)));
  if (c.calibration) to_proto(*c.calibration, out->mutable_calibration());
  if (c.previous_calibration) to_proto(*c.previous_calibration, out->mutable_previous_calibration());
}

Status from_proto(const v1::Configuration& in, DeviceConfig* out, std::string* field) {
  DeviceConfig c;
  Params& p = c.params;
  // uint32 values beyond int range would wrap: keep them out of range instead.
  // One too large to be held is refused here, as it was given.
  if (in.decomposition().levels() > (1u << 30))
    return bad_field(field, "decomposition.levels",
                     "decomposition.levels = " + std::to_string(in.decomposition().levels()) + " is out of range [1, " +
                         std::to_string(kMaxLevels) + "]");
  p.levels = static_cast<int>(std::min<std::uint32_t>(in.decomposition().levels(), 1u << 30));
  p.sigma_image = in.decomposition().sigma_image_delta_e2();
  p.sigma_disparity = in.decomposition().sigma_disparity_px2();
  p.epsilon = in.decomposition().refinement_epsilon();
  // Absent (a peer or a config file from before the group): the defaults.
  if (in.has_refinement()) {
    switch (in.refinement().mode()) {
      case v1::REFINEMENT_MODE_PAPER: p.refinement = Refinement::kPaper; break;
      case v1::REFINEMENT_MODE_FILL_MEDIAN: p.refinement = Refinement::kFillMedian; break;
      default:
        return bad_field(field, "refinement.mode",
                         "refinement.mode = " + std::to_string(in.refinement().mode()) +
                             " is not one of paper, fill_median");
    }
    if (in.refinement().has_fill_median()) {
      const auto& fm = in.refinement().fill_median();
      p.fill_median.radius = static_cast<int>(std::min<std::uint32_t>(fm.radius_px(), 1u << 30));
      p.fill_median.sigma_color = fm.sigma_color_levels();
      p.fill_median.sigma_space = fm.sigma_space_px();
    }
  }
  switch (in.focus().mode()) {
    case v1::FOCUS_MODE_DISTANCE: p.focus_mode = FocusMode::kDistance; break;
    case v1::FOCUS_MODE_DISPARITY: p.focus_mode = FocusMode::kDisparity; break;
    case v1::FOCUS_MODE_NEAREST: p.focus_mode = FocusMode::kNearest; break;
    default:
      return bad_field(field, "focus.mode",
                       "focus.mode = " + std::to_string(in.focus().mode()) +
                           " is not one of distance, disparity, nearest");
  }
  p.focus_distance_m = in.focus().distance_m();
  p.focus_disparity_px = in.focus().disparity_px();
  // Absent (a peer or a config file from before the nearest mode): the defaults.
  if (in.focus().has_roi()) {
    const auto& r = in.focus().roi();
    p.focus_roi = {r.x(), r.y(), r.w(), r.h()};
  }
  if (in.focus().has_nearest()) {
    const auto& n = in.focus().nearest();
    p.focus_nearest.percentile = n.percentile();
    p.focus_nearest.ground_tolerance_px = n.ground_tolerance_px();
    p.focus_nearest.hysteresis = n.hysteresis();
    p.focus_nearest.max_speed_dioptres_per_s = n.max_speed_dioptres_per_s();
    p.focus_nearest.ground_height_m = n.ground_height_m();
  }
  p.effects.dof = in.dof().enabled();
  p.aperture_mm = in.dof().aperture_mm();
  p.lens_image_distance_mm = in.dof().lens_image_distance_mm();
  p.image_scale_px_per_mm = in.dof().image_scale_px_per_mm();
  p.effects.local_contrast = in.contrast().enabled();
  if (in.contrast().gamma_size() > kMaxLevels)
    return bad_field(field, "contrast.gamma",
                     "contrast.gamma has " + std::to_string(in.contrast().gamma_size()) +
                         " values, at most " + std::to_string(kMaxLevels));
  for (int i = 0; i < kMaxLevels; ++i) p.gamma[i] = i < in.contrast().gamma_size() ? in.contrast().gamma(i) : 1.0f;
  p.effects.depth_usm = in.usm().enabled();
  p.rho = in.usm().rho_l_per_px();
  p.effects.desaturation = in.desat().enabled();
  p.xi = in.desat().xi();
  p.camera.focal_length_px = in.camera().focal_length_px();
  p.camera.baseline_m = in.camera().baseline_m();
  p.camera.calibrated = in.camera().calibrated();
  if (!from_proto(in.stereo().source(), &c.stereo.source) || c.stereo.source == DisparitySource::kNone)
    return bad_field(field, "stereo.source",
                     "stereo.source = " + std::to_string(in.stereo().source()) +
                         " is not one of auto, ground_truth, matcher");
  c.stereo.max_disparity_px =
      static_cast<int>(std::min<std::uint32_t>(in.stereo().max_disparity_px(), 1u << 30));
  if (in.has_temporal()) {
    const auto& t = in.temporal();
    c.temporal.enabled = t.enabled();
    c.temporal.filter.a_max = t.a_max();
    c.temporal.filter.tau_image = t.tau_image_levels2();
    c.temporal.filter.tau_disparity = t.tau_disparity_px2();
    c.temporal.filter.max_hold_frames = static_cast<int>(std::min<std::uint32_t>(t.max_hold_frames(), 1u << 30));
    c.temporal.filter.confirm_frames = static_cast<int>(std::min<std::uint32_t>(t.confirm_frames(), 1u << 30));
  }
  if (in.has_calibration()) {
    stereo::StereoCalibration cal;
    if (Status s = from_proto(in.calibration(), &cal, field); !s.is_ok()) return s;
    c.calibration = std::move(cal);
  }
  if (in.has_previous_calibration()) {
    stereo::StereoCalibration cal;
    if (Status s = from_proto(in.previous_calibration(), &cal, field); !s.is_ok())
      return rename_calibration_field(s, "previous_calibration", field);
    c.previous_calibration = std::move(cal);
  }
  *out = c;
  if (field) field->clear();
  return Status::ok();
}

void to_proto(const ConfigUpdate& u, v1::SetConfigRequest* out) {
  out->Clear();
  to_proto(u.values, out->mutable_config());
  for (const auto& p : u.paths) out->mutable_update_mask()->add_paths(p);
  if (u.if_generation) out->set_if_generation(*u.if_generation);
}

std::string message_to_json(const pb::Message& m, bool pretty) {
  std::string s;
  (void)pb::util::MessageToJsonString(m, &s, print_options(pretty));
  return s;
}

std::string to_json(const DeviceConfig& c, bool pretty) {
  v1::Configuration proto;
  to_proto(c, &proto);
  return message_to_json(proto, pretty);
}

std::string persisted_config_to_json(const DeviceConfig& c, const std::string& saved_at_utc) {
  v1::PersistedConfig pc;
  pc.set_format_version(1);
  to_proto(c, pc.mutable_config());
  pc.set_saved_at_utc(saved_at_utc);
  pc.set_firmware_version(kSoftwareVersion);
  return message_to_json(pc, true) + "\n";
}

Status persisted_config_from_json(const std::string& json, DeviceConfig* out) {
  // A configuration nests 4 levels deep. Deeper files are refused while they are
  // parsed (the parser itself does not recurse): the merge and the dump below
  // recurse once per level, and a config.json of "{"a":" 150000 times (900 kB,
  // under the 1 MiB the store reads) overflowed the stack.
  constexpr int kMaxDepth = 32;
  bool too_deep = false;
  const auto limit_depth = [&too_deep](int depth, nlohmann::json::parse_event_t event, nlohmann::json&) {
    if ((event == nlohmann::json::parse_event_t::object_start ||
         event == nlohmann::json::parse_event_t::array_start) &&
        depth >= kMaxDepth) {
      too_deep = true;
      return false;  // drops the value: nothing deeper is built
    }
    return true;
  };
  nlohmann::json file;
  try {
    file = nlohmann::json::parse(json, limit_depth);
  } catch (const std::exception& e) {
    return {StatusCode::kBadFormat, std::string("not valid JSON: ") + e.what()};
  }
  if (too_deep)
    return {StatusCode::kBadFormat,
            "JSON nested more than " + std::to_string(kMaxDepth) + " levels deep (a configuration has 4)"};
  if (!file.is_object()) return {StatusCode::kBadFormat, "the file is not a JSON object"};
  // Missing keys take the defaults: merge the file onto the defaults' JSON.
  nlohmann::json merged = nlohmann::json::parse(persisted_config_to_json(DeviceConfig{}, ""));
  merged.merge_patch(file);
  v1::PersistedConfig pc;
  pb::util::JsonParseOptions opt;
  opt.ignore_unknown_fields = false;
  const auto st = pb::util::JsonStringToMessage(merged.dump(), &pc, opt);
  if (!st.ok()) return {StatusCode::kBadFormat, "not a depthcue configuration: " + st.ToString()};
  if (pc.format_version() != 1)
    return {StatusCode::kBadFormat,
            "format_version " + std::to_string(pc.format_version()) + " is not supported (expected 1)"};
  DeviceConfig c;
  std::string field;
  Status s = from_proto(pc.config(), &c, &field);
  if (!s.is_ok()) return s;
  s = validate(c, &field);
  if (!s.is_ok()) return s;
  *out = c;
  return Status::ok();
}

// --- results --------------------------------------------------------------------
void to_proto(const Result& r, v1::Result* out) {
  out->set_code(static_cast<v1::ResultCode>(static_cast<int>(r.code)));
  // Bounded, whatever the refusal quotes of the request: a reply never grows
  // with its request.
  out->set_message(bounded_text(r.message, kMaxResultMessageBytes));
  out->set_field(bounded_text(r.field, kMaxResultFieldBytes));
}

Result from_proto(const v1::Result& in) {
  Result r;
  r.message = in.message();
  r.field = in.field();
  const int c = in.code();
  if (c >= static_cast<int>(ResultCode::kOk) && c <= static_cast<int>(ResultCode::kPermissionDenied)) {
    r.code = static_cast<ResultCode>(c);
  } else {
    r.code = ResultCode::kInternal;
    r.message = "the device sent result code " + std::to_string(c) + " (unspecified or unknown)" +
                (in.message().empty() ? std::string() : ": " + in.message());
  }
  return r;
}

// --- device description --------------------------------------------------------
void to_proto(const DeviceIdentity& d, v1::DeviceIdentity* out) {
  out->set_model(d.model);
  out->set_serial(d.serial);
  out->set_firmware_version(d.firmware_version);
  out->set_name(d.name);
}
void from_proto(const v1::DeviceIdentity& in, DeviceIdentity* out) {
  out->model = in.model();
  out->serial = in.serial();
  out->firmware_version = in.firmware_version();
  out->name = in.name();
}
void to_proto(const Capabilities& c, v1::Capabilities* out) {
  out->Clear();
  for (auto s : c.streams) out->add_streams(to_proto(s));
  for (auto k : c.codecs) out->add_codecs(to_proto(k));
  for (const auto& b : c.backends) out->add_backends(b);
  for (auto d : c.disparity_sources) out->add_disparity_sources(to_proto(d));
  out->set_max_message_bytes(c.max_message_bytes);
  out->set_max_chunk_bytes(c.max_chunk_bytes);
  out->set_max_frame_bytes(c.max_frame_bytes);
  out->set_max_subscriptions(c.max_subscriptions);
}
void from_proto(const v1::Capabilities& in, Capabilities* out) {
  *out = Capabilities{};
  for (int v : in.streams()) {
    StreamKind s;
    if (from_proto(static_cast<v1::StreamKind>(v), &s)) out->streams.push_back(s);
  }
  for (int v : in.codecs()) {
    Codec c;
    if (from_proto(static_cast<v1::Codec>(v), &c)) out->codecs.push_back(c);
  }
  for (const auto& b : in.backends()) out->backends.push_back(b);
  for (int v : in.disparity_sources()) {
    DisparitySource d;
    if (from_proto(static_cast<v1::DisparitySource>(v), &d)) out->disparity_sources.push_back(d);
  }
  out->max_message_bytes = in.max_message_bytes();
  out->max_chunk_bytes = in.max_chunk_bytes();
  out->max_frame_bytes = in.max_frame_bytes();
  out->max_subscriptions = in.max_subscriptions();
}
void to_proto(const DeviceInfo& d, v1::GetInfoResponse* out) {
  to_proto(d.identity, out->mutable_identity());
  to_proto(d.capabilities, out->mutable_capabilities());
  out->set_source(d.source);
  out->set_source_is_test(d.source_is_test);
  out->set_backend(d.backend);
  out->mutable_camera()->set_focal_length_px(d.camera.focal_length_px);
  out->mutable_camera()->set_baseline_m(d.camera.baseline_m);
  out->mutable_camera()->set_calibrated(d.camera.calibrated);
  out->set_camera_from_source(d.camera_from_source);
  out->set_width_px(static_cast<std::uint32_t>(d.width_px));
  out->set_height_px(static_cast<std::uint32_t>(d.height_px));
  out->set_nominal_fps(d.nominal_fps);
  out->set_config_origin(d.config_origin);
  out->set_protocol_major(d.protocol_major);
  out->set_protocol_minor(d.protocol_minor);
}
void from_proto(const v1::GetInfoResponse& in, DeviceInfo* out) {
  from_proto(in.identity(), &out->identity);
  from_proto(in.capabilities(), &out->capabilities);
  out->source = in.source();
  out->source_is_test = in.source_is_test();
  out->backend = in.backend();
  out->camera.focal_length_px = in.camera().focal_length_px();
  out->camera.baseline_m = in.camera().baseline_m();
  out->camera.calibrated = in.camera().calibrated();
  out->camera_from_source = in.camera_from_source();
  out->width_px = static_cast<int>(in.width_px());
  out->height_px = static_cast<int>(in.height_px());
  out->nominal_fps = in.nominal_fps();
  out->config_origin = in.config_origin();
  out->protocol_major = in.protocol_major();
  out->protocol_minor = in.protocol_minor();
}

// --- streams ------------------------------------------------------------------
void to_proto(const SubscribeOptions& o, v1::SubscribeRequest* out) {
  out->set_stream(to_proto(o.stream));
  out->set_codec(to_proto(o.codec));
  out->set_jpeg_quality(static_cast<std::uint32_t>(std::max(o.jpeg_quality, 0)));
  out->set_max_rate_fps(o.max_rate_fps);
  out->set_queue_depth(static_cast<std::uint32_t>(std::max(o.queue_depth, 0)));
  out->set_max_frames(o.max_frames);
  out->set_h264_bitrate_kbps(static_cast<std::uint32_t>(std::max(o.h264_bitrate_kbps, 0)));
  out->set_h264_vbv_buffer_kbit(static_cast<std::uint32_t>(std::max(o.h264_vbv_buffer_kbit, 0)));
  out->set_h264_refresh_frames(static_cast<std::uint32_t>(std::max(o.h264_refresh_frames, 0)));
}

Status from_proto(const v1::SubscribeRequest& in, SubscribeOptions* out, std::string* field) {
  SubscribeOptions o;
  if (!from_proto(in.stream(), &o.stream))
    return bad_field(field, "subscribe.stream",
                     "subscribe.stream = " + std::to_string(in.stream()) +
                         " is not one of enhanced, disparity, raw, raw_pair");
  if (!from_proto(in.codec(), &o.codec))
    return bad_field(field, "subscribe.codec",
                     "subscribe.codec = " + std::to_string(in.codec()) + " is not one of raw, jpeg, h264");
  o.jpeg_quality = static_cast<int>(std::min<std::uint32_t>(in.jpeg_quality(), 1000));
  o.max_rate_fps = in.max_rate_fps();
  o.queue_depth = static_cast<int>(std::min<std::uint32_t>(in.queue_depth(), 1000));
  o.max_frames = in.max_frames();
  // normalise() checks ints; a wire value past int is refused here, as sent
  // (the other codecs ignore these fields).
  struct H264Field {
    std::uint32_t wire;
    int* out;
    const char* path;
    int lo, hi;
  } h264_fields[] = {
      {in.h264_bitrate_kbps(), &o.h264_bitrate_kbps, "subscribe.h264_bitrate_kbps", kMinH264BitrateKbps,
       kMaxH264BitrateKbps},
      {in.h264_vbv_buffer_kbit(), &o.h264_vbv_buffer_kbit, "subscribe.h264_vbv_buffer_kbit", kMinH264VbvBufferKbit,
       kMaxH264VbvBufferKbit},
      {in.h264_refresh_frames(), &o.h264_refresh_frames, "subscribe.h264_refresh_frames", kMinH264RefreshFrames,
       kMaxH264RefreshFrames},
  };
  for (const H264Field& f : h264_fields) {
    if (f.wire > 0x7fffffffu) {
      if (o.codec == Codec::kH264)
        return bad_field(field, f.path, std::string(f.path) + " = " + std::to_string(f.wire) + " is out of range [" +
                                            std::to_string(f.lo) + ", " + std::to_string(f.hi) + "]");
      continue;
    }
    *f.out = static_cast<int>(f.wire);
  }
  Status s = normalise(&o, field);
  if (!s.is_ok()) return s;
  *out = o;
  return Status::ok();
}

void to_proto(const FrameMeta& m, v1::FrameHeader* out) {
  out->set_subscription_id(m.subscription_id);
  out->set_stream(to_proto(m.stream));
  out->set_capture_sequence(m.capture_sequence);
  out->set_output_sequence(m.output_sequence);
  out->set_capture_time_unix_ns(m.capture_time_unix_ns);
  out->set_send_time_unix_ns(m.send_time_unix_ns);
  out->set_width_px(static_cast<std::uint32_t>(m.width_px));
  out->set_height_px(static_cast<std::uint32_t>(m.height_px));
  out->set_pixel_format(static_cast<v1::PixelFormat>(static_cast<int>(m.pixel_format)));
  out->set_codec(to_proto(m.codec));
  out->set_row_stride_bytes(m.row_stride_bytes);
  out->set_payload_bytes(m.payload_bytes);
  out->set_config_generation(m.config_generation);
  out->set_disparity_source(to_proto(m.disparity_source));
  out->clear_stages();
  for (const auto& s : m.stages) {
    auto* t = out->add_stages();
    t->set_name(s.name);
    t->set_duration_us(s.duration_us);
  }
  out->set_subscription_dropped_frames(m.subscription_dropped_frames);
  out->set_stale(m.stale);
  out->set_plain(m.plain);
  if (m.focus.known) to_proto(m.focus, out->mutable_focus());
  else out->clear_focus();
  out->set_plain_reason(static_cast<v1::PlainReason>(static_cast<int>(m.plain ? m.plain_reason : PlainReason::kNone)));
  out->set_content_hash(m.content_hash);
  out->set_keyframe(m.keyframe);
}

Status from_proto(const v1::FrameHeader& in, FrameMeta* out, std::uint64_t max_frame_bytes) {
  FrameMeta m;
  if (!from_proto(in.stream(), &m.stream))
    return {StatusCode::kBadFormat, "frame with unknown stream kind " + std::to_string(in.stream())};
  if (!from_proto(in.codec(), &m.codec))
    return {StatusCode::kBadFormat, "frame with unknown codec " + std::to_string(in.codec())};
  if (!from_proto(in.pixel_format(), &m.pixel_format))
    return {StatusCode::kBadFormat, "frame with unknown pixel format " + std::to_string(in.pixel_format())};
  if (!from_proto(in.disparity_source(), &m.disparity_source)) m.disparity_source = DisparitySource::kNone;
  m.subscription_id = in.subscription_id();
  m.capture_sequence = in.capture_sequence();
  m.output_sequence = in.output_sequence();
  m.capture_time_unix_ns = in.capture_time_unix_ns();
  m.send_time_unix_ns = in.send_time_unix_ns();
  m.width_px = static_cast<int>(std::min<std::uint32_t>(in.width_px(), 1u << 30));
  m.height_px = static_cast<int>(std::min<std::uint32_t>(in.height_px(), 1u << 30));
  m.row_stride_bytes = in.row_stride_bytes();
  m.payload_bytes = in.payload_bytes();
  m.config_generation = in.config_generation();
  for (const auto& s : in.stages()) m.stages.push_back({s.name(), s.duration_us()});
  m.subscription_dropped_frames = in.subscription_dropped_frames();
  m.stale = in.stale();
  m.plain = in.plain();
  // A reason from a newer device than this SDK reads as none (the frame is plain all the same).
  if (m.plain && in.plain_reason() >= static_cast<int>(PlainReason::kColdStart) &&
      in.plain_reason() <= static_cast<int>(PlainReason::kNoProcessor))
    m.plain_reason = static_cast<PlainReason>(in.plain_reason());
  m.content_hash = in.content_hash();
  m.keyframe = in.keyframe();
  if (in.has_focus()) m.focus = from_proto(in.focus());
  Status s = check_frame_meta(m, max_frame_bytes);
  if (!s.is_ok()) return s;
  *out = std::move(m);
  return Status::ok();
}

// --- statistics and events -------------------------------------------------------
void to_proto(const Statistics& s, v1::Statistics* out) {
  out->Clear();
  out->set_uptime_s(s.uptime_s);
  out->set_capture_fps(s.capture_fps);
  out->set_processed_fps(s.processed_fps);
  out->set_frames_captured(s.frames_captured);
  out->set_frames_processed(s.frames_processed);
  out->set_frames_dropped_before_processing(s.frames_dropped_before_processing);
  out->set_frames_failed(s.frames_failed);
  for (const auto& st : s.stages) {
    auto* t = out->add_stages();
    t->set_name(st.name);
    t->set_last_ms(st.last_ms);
    t->set_mean_ms(st.mean_ms);
    t->set_max_ms(st.max_ms);
  }
  out->set_device_latency_mean_ms(s.device_latency_mean_ms);
  out->set_config_generation(s.config_generation);
  out->set_disparity_source(to_proto(s.disparity_source));
  out->set_camera_connected(s.camera_connected);
  for (const auto& c : s.connections) {
    auto* pc = out->add_connections();
    pc->set_peer(c.peer);
    pc->set_client_name(c.client_name);
    pc->set_sdk_version(c.sdk_version);
    pc->set_connected_s(c.connected_s);
    pc->set_queued_bytes(c.queued_bytes);
    for (const auto& sub : c.subscriptions) {
      auto* ps = pc->add_subscriptions();
      ps->set_subscription_id(sub.subscription_id);
      ps->set_stream(to_proto(sub.stream));
      ps->set_codec(to_proto(sub.codec));
      ps->set_frames_sent(sub.frames_sent);
      ps->set_frames_dropped(sub.frames_dropped);
      ps->set_bytes_sent(sub.bytes_sent);
      ps->set_queued_frames(sub.queued_frames);
      ps->set_queue_depth(sub.queue_depth);
    }
  }
  out->set_frame_queue_bytes(s.frame_queue_bytes);
  out->set_frame_queue_bytes_max(s.frame_queue_bytes_max);
  out->set_frames_dropped_subscribers(s.frames_dropped_subscribers);
  out->set_backend(s.backend);
  auto* cap = out->mutable_capture();
  cap->set_source_kind(s.capture.source_kind);
  for (const auto& c : s.capture.streams) {
    auto* p = cap->add_streams();
    p->set_role(c.role);
    p->set_name(c.name);
    p->set_frames_received(c.frames_received);
    p->set_frames_failed(c.frames_failed);
    p->set_frames_missing(c.frames_missing);
    p->set_frames_underrun(c.frames_underrun);
    p->set_frames_rejected(c.frames_rejected);
    p->set_frames_unpaired(c.frames_unpaired);
    p->set_packets_missing(c.packets_missing);
    p->set_packets_resent(c.packets_resent);
    p->set_resend_requests(c.resend_requests);
  }
  cap->set_pairs(s.capture.pairs);
  cap->set_unpaired_left(s.capture.unpaired_left);
  cap->set_unpaired_right(s.capture.unpaired_right);
  cap->set_out_of_order(s.capture.out_of_order);
  cap->set_max_pair_skew_us(s.capture.max_pair_skew_us);
  cap->set_camera_lost(s.capture.camera_lost);
  cap->set_camera_returned(s.capture.camera_returned);
  out->set_frames_plain(s.frames_plain);
  out->set_frames_deadline_missed(s.frames_deadline_missed);
  out->set_gpu_faults(s.gpu_faults);
  out->set_gpu_recoveries(s.gpu_recoveries);
  out->set_exposure_to_sent_p50_ms(s.exposure_to_sent_p50_ms);
  out->set_exposure_to_sent_p99_ms(s.exposure_to_sent_p99_ms);
  out->set_matcher(valid_utf8(s.matcher, 256));
  // Always sent (-1 = unknown), so that its absence means a device that does not know it.
  out->set_disparity_bad2_percent(s.disparity_bad2_percent >= 0 ? s.disparity_bad2_percent : -1.0);
  out->set_rectifying(s.rectifying);
  out->set_enhanced_ready(s.enhanced_ready);
  if (s.focus.known) to_proto(s.focus, out->mutable_focus());
}

void from_proto(const v1::Statistics& in, Statistics* out) {
  Statistics s;
  s.uptime_s = in.uptime_s();
  s.capture_fps = in.capture_fps();
  s.processed_fps = in.processed_fps();
  s.frames_captured = in.frames_captured();
  s.frames_processed = in.frames_processed();
  s.frames_dropped_before_processing = in.frames_dropped_before_processing();
  s.frames_failed = in.frames_failed();
  for (const auto& t : in.stages()) s.stages.push_back({t.name(), t.last_ms(), t.mean_ms(), t.max_ms()});
  s.device_latency_mean_ms = in.device_latency_mean_ms();
  s.config_generation = in.config_generation();
  if (!from_proto(in.disparity_source(), &s.disparity_source)) s.disparity_source = DisparitySource::kNone;
  s.camera_connected = in.camera_connected();
  for (const auto& pc : in.connections()) {
    ConnectionStatistics c;
    c.peer = pc.peer();
    c.client_name = pc.client_name();
    c.sdk_version = pc.sdk_version();
    c.connected_s = pc.connected_s();
    c.queued_bytes = pc.queued_bytes();
    for (const auto& ps : pc.subscriptions()) {
      SubscriptionStatistics sub;
      sub.subscription_id = ps.subscription_id();
      from_proto(ps.stream(), &sub.stream);
      from_proto(ps.codec(), &sub.codec);
      sub.frames_sent = ps.frames_sent();
      sub.frames_dropped = ps.frames_dropped();
      sub.bytes_sent = ps.bytes_sent();
      sub.queued_frames = ps.queued_frames();
      sub.queue_depth = ps.queue_depth();
      c.subscriptions.push_back(sub);
    }
    s.connections.push_back(std::move(c));
  }
  s.frame_queue_bytes = in.frame_queue_bytes();
  s.frame_queue_bytes_max = in.frame_queue_bytes_max();
  s.frames_dropped_subscribers = in.frames_dropped_subscribers();
  s.backend = in.backend();
  const auto& cap = in.capture();
  s.capture.source_kind = cap.source_kind();
  for (const auto& p : cap.streams()) {
    CaptureStreamStatistics c;
    c.role = p.role();
    c.name = p.name();
    c.frames_received = p.frames_received();
    c.frames_failed = p.frames_failed();
    c.frames_missing = p.frames_missing();
    c.frames_underrun = p.frames_underrun();
    c.frames_rejected = p.frames_rejected();
    c.frames_unpaired = p.frames_unpaired();
    c.packets_missing = p.packets_missing();
    c.packets_resent = p.packets_resent();
    c.resend_requests = p.resend_requests();
    s.capture.streams.push_back(std::move(c));
  }
  s.capture.pairs = cap.pairs();
  s.capture.unpaired_left = cap.unpaired_left();
  s.capture.unpaired_right = cap.unpaired_right();
  s.capture.out_of_order = cap.out_of_order();
  s.capture.max_pair_skew_us = cap.max_pair_skew_us();
  s.capture.camera_lost = cap.camera_lost();
  s.capture.camera_returned = cap.camera_returned();
  s.frames_plain = in.frames_plain();
  s.frames_deadline_missed = in.frames_deadline_missed();
  s.gpu_faults = in.gpu_faults();
  s.gpu_recoveries = in.gpu_recoveries();
  s.exposure_to_sent_p50_ms = in.exposure_to_sent_p50_ms();
  s.exposure_to_sent_p99_ms = in.exposure_to_sent_p99_ms();
  s.matcher = in.matcher();
  s.disparity_bad2_percent =
      in.has_disparity_bad2_percent() && in.disparity_bad2_percent() >= 0 ? in.disparity_bad2_percent() : -1.0;
  s.rectifying = in.rectifying();
  s.enhanced_ready = in.enhanced_ready();
  if (in.has_focus()) s.focus = from_proto(in.focus());
  *out = std::move(s);
}

void to_proto(const Event& e, v1::Event* out) {
  out->Clear();
  out->set_event_sequence(e.event_sequence);
  out->set_time_unix_ns(e.time_unix_ns);
  switch (e.kind) {
    case Event::Kind::kCameraLost: out->mutable_camera_lost()->set_reason(e.text); break;
    case Event::Kind::kCameraBack: out->mutable_camera_back()->set_source(e.text); break;
    case Event::Kind::kProcessingFault: out->mutable_processing_fault()->set_reason(e.text); break;
    case Event::Kind::kProcessingRecovered: out->mutable_processing_recovered()->set_detail(e.text); break;
    case Event::Kind::kConfigChanged: {
      auto* c = out->mutable_config_changed();
      c->set_generation(e.generation);
      for (const auto& p : e.paths) c->add_paths(p);
      c->set_changed_by(e.text);
      break;
    }
    case Event::Kind::kFrozen:
    case Event::Kind::kLate:
    case Event::Kind::kStalled:
      break;  // raised by the host SDK itself: no wire form (out has no kind)
    case Event::Kind::kStreamState: {
      auto* s = out->mutable_stream_state();
      s->set_subscription_id(e.subscription_id);
      s->set_stream(to_proto(e.stream));
      s->set_state(static_cast<v1::StreamStateKind>(static_cast<int>(e.state)));
      s->set_reason(e.text);
      break;
    }
  }
}

Status from_proto(const v1::Event& in, Event* out) {
  Event e;
  e.event_sequence = in.event_sequence();
  e.time_unix_ns = in.time_unix_ns();
  switch (in.kind_case()) {
    case v1::Event::kCameraLost:
      e.kind = Event::Kind::kCameraLost;
      e.text = in.camera_lost().reason();
      break;
    case v1::Event::kCameraBack:
      e.kind = Event::Kind::kCameraBack;
      e.text = in.camera_back().source();
      break;
    case v1::Event::kProcessingFault:
      e.kind = Event::Kind::kProcessingFault;
      e.text = in.processing_fault().reason();
      break;
    case v1::Event::kProcessingRecovered:
      e.kind = Event::Kind::kProcessingRecovered;
      e.text = in.processing_recovered().detail();
      break;
    case v1::Event::kConfigChanged:
      e.kind = Event::Kind::kConfigChanged;
      e.generation = in.config_changed().generation();
      for (const auto& p : in.config_changed().paths()) e.paths.push_back(p);
      e.text = in.config_changed().changed_by();
      break;
    case v1::Event::kStreamState: {
      e.kind = Event::Kind::kStreamState;
      e.subscription_id = in.stream_state().subscription_id();
      if (!from_proto(in.stream_state().stream(), &e.stream))
        return {StatusCode::kBadFormat, "stream-state event with unknown stream"};
      const int st = in.stream_state().state();
      if (st < 1 || st > 5) return {StatusCode::kBadFormat, "stream-state event with unknown state " + std::to_string(st)};
      e.state = static_cast<StreamStateKind>(st);
      e.text = in.stream_state().reason();
      break;
    }
    default:
      return {StatusCode::kBadFormat, "event of a kind this side does not know"};
  }
  *out = std::move(e);
  return Status::ok();
}

std::string to_json(const Statistics& s) {
  v1::Statistics p;
  to_proto(s, &p);
  return message_to_json(p);
}
std::string to_json(const DeviceInfo& d) {
  v1::GetInfoResponse p;
  to_proto(d, &p);
  return message_to_json(p);
}
std::string to_json(const FrameMeta& m) {
  v1::FrameHeader p;
  to_proto(m, &p);
  return message_to_json(p);
}
std::string to_json(const Event& e) {
  v1::Event p;
  to_proto(e, &p);
  return message_to_json(p);
}

}  // namespace depthcue::protocol
