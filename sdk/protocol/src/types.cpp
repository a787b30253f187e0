#include "depthcue/protocol/types.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "adapter_internal.h"

namespace depthcue::protocol {

const char* to_string(StreamKind s) {
  switch (s) {
    case StreamKind::kEnhanced: return "enhanced";
    case StreamKind::kDisparity: return "disparity";
    case StreamKind::kRawLeft: return "raw";
    case StreamKind::kRawPair: return "raw_pair";
  }
  return "?";
}
const char* to_string(Codec c) {
  switch (c) {
    case Codec::kRaw: return "raw";
    case Codec::kJpeg: return "jpeg";
    case Codec::kH264: return "h264";
  }
  return "?";
}
const char* to_string(PixelFormat f) {
  switch (f) {
    case PixelFormat::kRgb8: return "rgb8";
    case PixelFormat::kGray8: return "gray8";
    case PixelFormat::kDisparityF32: return "disparity_f32";
  }
  return "?";
}
const char* to_string(DisparitySource s) {
  switch (s) {
    case DisparitySource::kAuto: return "auto";
    case DisparitySource::kGroundTruth: return "ground_truth";
    case DisparitySource::kMatcher: return "matcher";
    case DisparitySource::kNone: return "none";
  }
  return "?";
}
const char* to_string(PlainReason r) {
  switch (r) {
    case PlainReason::kNone: return "none";
    case PlainReason::kColdStart: return "cold_start";
    case PlainReason::kFault: return "fault";
    case PlainReason::kDeadline: return "deadline";
    case PlainReason::kNoProcessor: return "no_processor";
  }
  return "?";
}
const char* to_string(StreamStateKind k) {
  switch (k) {
    case StreamStateKind::kStarted: return "started";
    case StreamStateKind::kStopped: return "stopped";
    case StreamStateKind::kEnded: return "ended";
    case StreamStateKind::kStalled: return "stalled";
    case StreamStateKind::kResumed: return "resumed";
  }
  return "?";
}
const char* to_string(Event::Kind k) {
  switch (k) {
    case Event::Kind::kCameraLost: return "camera_lost";
    case Event::Kind::kCameraBack: return "camera_back";
    case Event::Kind::kConfigChanged: return "config_changed";
    case Event::Kind::kStreamState: return "stream_state";
    case Event::Kind::kProcessingFault: return "processing_fault";
    case Event::Kind::kProcessingRecovered: return "processing_recovered";
    case Event::Kind::kFrozen: return "frozen";
    case Event::Kind::kLate: return "late";
    case Event::Kind::kStalled: return "stalled";
  }
  return "?";
}
const char* to_string(ResultCode c) {
  switch (c) {
    case ResultCode::kOk: return "ok";
    case ResultCode::kInvalidArgument: return "invalid_argument";
    case ResultCode::kNotFound: return "not_found";
    case ResultCode::kUnavailable: return "unavailable";
    case ResultCode::kIoError: return "io_error";
    case ResultCode::kBadFormat: return "bad_format";
    case ResultCode::kFailedPrecondition: return "failed_precondition";
    case ResultCode::kInternal: return "internal";
    case ResultCode::kTimeout: return "timeout";
    case ResultCode::kGenerationMismatch: return "generation_mismatch";
    case ResultCode::kVersionMismatch: return "version_mismatch";
    case ResultCode::kResourceExhausted: return "resource_exhausted";
    case ResultCode::kPermissionDenied: return "permission_denied";
  }
  return "unspecified";
}

Status parse_stream_kind(const std::string& t, StreamKind* out) {
  if (t == "enhanced") *out = StreamKind::kEnhanced;
  else if (t == "disparity") *out = StreamKind::kDisparity;
  else if (t == "raw" || t == "raw_left") *out = StreamKind::kRawLeft;
  else if (t == "raw_pair") *out = StreamKind::kRawPair;
  else
    return {StatusCode::kInvalidArgument, "stream '" + t + "' is not one of enhanced, disparity, raw, raw_pair"};
  return Status::ok();
}

Status parse_codec(const std::string& t, Codec* out) {
  if (t == "raw") *out = Codec::kRaw;
  else if (t == "jpeg" || t == "jpg") *out = Codec::kJpeg;
  else if (t == "h264" || t == "h.264") *out = Codec::kH264;
  else return {StatusCode::kInvalidArgument, "codec '" + t + "' is not one of raw, jpeg, h264"};
  return Status::ok();
}

int bytes_per_pixel(PixelFormat f) {
  switch (f) {
    case PixelFormat::kRgb8: return 3;
    case PixelFormat::kGray8: return 1;
    case PixelFormat::kDisparityF32: return 4;
  }
  return 0;
}

const std::vector<std::string>& effect_names() {
  static const std::vector<std::string> names = {"dof", "contrast", "usm", "desat"};
  return names;
}

bool Capabilities::has_codec(Codec c) const {
  for (Codec x : codecs)
    if (x == c) return true;
  return false;
}

namespace {
void add_path(std::vector<std::string>& paths, const std::string& p) {
  for (const auto& q : paths)
    if (q == p) return;
  paths.push_back(p);
}
}  // namespace

ConfigUpdate& ConfigUpdate::focus_distance_m(float m) {
  values.params.focus_mode = FocusMode::kDistance;
  values.params.focus_distance_m = m;
  add_path(paths, "focus.mode");
  add_path(paths, "focus.distance_m");
  return *this;
}
ConfigUpdate& ConfigUpdate::focus_disparity_px(float px) {
  values.params.focus_mode = FocusMode::kDisparity;
  values.params.focus_disparity_px = px;
  add_path(paths, "focus.mode");
  add_path(paths, "focus.disparity_px");
  return *this;
}
ConfigUpdate& ConfigUpdate::focus_nearest(const std::optional<FocusRoi>& roi) {
  values.params.focus_mode = FocusMode::kNearest;
  add_path(paths, "focus.mode");
  if (roi) focus_roi(*roi);
  return *this;
}
ConfigUpdate& ConfigUpdate::focus_roi(const FocusRoi& roi) {
  values.params.focus_roi = roi;
  for (const char* p : {"focus.roi.x", "focus.roi.y", "focus.roi.w", "focus.roi.h"}) add_path(paths, p);
  return *this;
}
ConfigUpdate& ConfigUpdate::nearest_focus(const NearestFocus& s) {
  values.params.focus_nearest = s;
  for (const char* p : {"focus.nearest.percentile", "focus.nearest.ground_height_m", "focus.nearest.ground_tolerance_px",
                        "focus.nearest.hysteresis", "focus.nearest.max_speed_dioptres_per_s"})
    add_path(paths, p);
  return *this;
}
ConfigUpdate& ConfigUpdate::aperture_mm(float mm) {
  values.params.aperture_mm = mm;
  add_path(paths, "dof.aperture_mm");
  return *this;
}
ConfigUpdate& ConfigUpdate::effect(const std::string& name, bool on) {
  if (name == "dof") values.params.effects.dof = on;
  else if (name == "contrast") values.params.effects.local_contrast = on;
  else if (name == "usm") values.params.effects.depth_usm = on;
  else if (name == "desat") values.params.effects.desaturation = on;
  // An unknown name still goes out as a path: the device refuses it, naming it.
  add_path(paths, name + ".enabled");
  return *this;
}
ConfigUpdate& ConfigUpdate::levels(int n) {
  values.params.levels = n;
  add_path(paths, "decomposition.levels");
  return *this;
}
ConfigUpdate& ConfigUpdate::contrast_gains(const std::vector<float>& gamma) {
  for (int i = 0; i < kMaxLevels; ++i)
    values.params.gamma[i] = i < static_cast<int>(gamma.size()) ? gamma[static_cast<std::size_t>(i)] : 1.0f;
  add_path(paths, "contrast.gamma");
  return *this;
}
ConfigUpdate& ConfigUpdate::usm_strength(float rho) {
  values.params.rho = rho;
  add_path(paths, "usm.rho_l_per_px");
  return *this;
}
ConfigUpdate& ConfigUpdate::desaturation_xi(float xi) {
  values.params.xi = xi;
  add_path(paths, "desat.xi");
  return *this;
}
ConfigUpdate& ConfigUpdate::refinement(Refinement mode, const std::optional<FillMedianParams>& window) {
  values.params.refinement = mode;
  add_path(paths, "refinement.mode");
  if (window) fill_median(*window);
  return *this;
}
ConfigUpdate& ConfigUpdate::fill_median(const FillMedianParams& window) {
  values.params.fill_median = window;
  for (const char* p : {"refinement.fill_median.radius_px", "refinement.fill_median.sigma_color_levels",
                        "refinement.fill_median.sigma_space_px"})
    add_path(paths, p);
  return *this;
}
ConfigUpdate& ConfigUpdate::temporal(bool on, const std::optional<TemporalFilterParams>& filter) {
  values.temporal.enabled = on;
  add_path(paths, "temporal.enabled");
  if (filter) temporal_filter(*filter);
  return *this;
}
ConfigUpdate& ConfigUpdate::temporal_filter(const TemporalFilterParams& filter) {
  values.temporal.filter = filter;
  for (const char* p : {"temporal.a_max", "temporal.tau_image_levels2", "temporal.tau_disparity_px2",
                        "temporal.max_hold_frames", "temporal.confirm_frames"})
    add_path(paths, p);
  return *this;
}
ConfigUpdate& ConfigUpdate::calibration(const std::optional<stereo::StereoCalibration>& c) {
  values.calibration = c;
  add_path(paths, "calibration");
  return *this;
}
ConfigUpdate& ConfigUpdate::all(const DeviceConfig& c) {
  values = c;
  for (const char* p :
       {"decomposition", "refinement", "focus", "dof", "contrast", "usm", "desat", "camera", "stereo", "temporal",
        "calibration"})
    add_path(paths, p);
  return *this;
}

namespace {
// depthcue::validate() names Params fields ("aperture_mm = -1 ..."); the protocol
// names them by their dotted path. One table, used for every message.
struct FieldName {
  const char* params;
  const char* path;
};
constexpr FieldName kFieldNames[] = {
    {"levels", "decomposition.levels"},
    {"sigma_image", "decomposition.sigma_image_delta_e2"},
    {"sigma_disparity", "decomposition.sigma_disparity_px2"},
    {"epsilon", "decomposition.refinement_epsilon"},
    {"refinement", "refinement.mode"},
    {"fill_median.radius", "refinement.fill_median.radius_px"},
    {"fill_median.sigma_color", "refinement.fill_median.sigma_color_levels"},
    {"fill_median.sigma_space", "refinement.fill_median.sigma_space_px"},
    {"focus_mode", "focus.mode"},
    {"focus_distance_m", "focus.distance_m"},
    {"focus_disparity_px", "focus.disparity_px"},
    {"focus_roi.x", "focus.roi.x"},
    {"focus_roi.y", "focus.roi.y"},
    {"focus_roi.w", "focus.roi.w"},
    {"focus_roi.h", "focus.roi.h"},
    {"focus_nearest.percentile", "focus.nearest.percentile"},
    {"focus_nearest.ground_height_m", "focus.nearest.ground_height_m"},
    {"focus_nearest.ground_tolerance_px", "focus.nearest.ground_tolerance_px"},
    {"focus_nearest.hysteresis", "focus.nearest.hysteresis"},
    {"focus_nearest.max_speed_dioptres_per_s", "focus.nearest.max_speed_dioptres_per_s"},
    {"aperture_mm", "dof.aperture_mm"},
    {"lens_image_distance_mm", "dof.lens_image_distance_mm"},
    {"image_scale_px_per_mm", "dof.image_scale_px_per_mm"},
    {"gamma", "contrast.gamma"},
    {"rho", "usm.rho_l_per_px"},
    {"xi", "desat.xi"},
    {"camera.focal_length_px", "camera.focal_length_px"},
    {"camera.baseline_m", "camera.baseline_m"},
};
// The same for the temporal filter's validate() (TemporalFilterParams' names).
constexpr FieldName kTemporalFieldNames[] = {
    {"a_max", "temporal.a_max"},
    {"tau_image", "temporal.tau_image_levels2"},
    {"tau_disparity", "temporal.tau_disparity_px2"},
    {"max_hold_frames", "temporal.max_hold_frames"},
    {"confirm_frames", "temporal.confirm_frames"},
};
}  // namespace

namespace {
std::string num(double v) {
  std::ostringstream s;
  s.precision(9);
  s << v;
  return s.str();
}
}  // namespace

Status validate_calibration(const stereo::StereoCalibration& c, std::string* field) {
  auto bad = [&](const std::string& path, const std::string& what) {
    if (field) *field = path;
    return Status{StatusCode::kInvalidArgument, path + what};
  };
  if (c.width < 1 || c.width > 32768)
    return bad("calibration.width", " = " + std::to_string(c.width) + " is out of range [1, 32768] px");
  if (c.height < 1 || c.height > 32768)
    return bad("calibration.height", " = " + std::to_string(c.height) + " is out of range [1, 32768] px");
  for (const auto* cam : {&c.left, &c.right}) {
    const std::string p = std::string("calibration.") + (cam == &c.left ? "left" : "right");
    if (!std::isfinite(cam->fx) || !(cam->fx > 0)) return bad(p + ".fx", " = " + num(cam->fx) + " must be finite and > 0 px");
    if (!std::isfinite(cam->fy) || !(cam->fy > 0)) return bad(p + ".fy", " = " + num(cam->fy) + " must be finite and > 0 px");
    if (!std::isfinite(cam->cx)) return bad(p + ".cx", " = " + num(cam->cx) + " must be finite");
    if (!std::isfinite(cam->cy)) return bad(p + ".cy", " = " + num(cam->cy) + " must be finite");
    const std::size_t n = cam->distortion.size();
    if (n != 0 && n != 4 && n != 5 && n != 8 && n != 12 && n != 14)
      return bad(p + ".distortion", " has " + std::to_string(n) + " values (OpenCV takes 0, 4, 5, 8, 12 or 14)");
    for (std::size_t i = 0; i < n; ++i)
      if (!std::isfinite(cam->distortion[i]))
        return bad(p + ".distortion", "[" + std::to_string(i) + "] = " + num(cam->distortion[i]) + " must be finite");
  }
  for (std::size_t i = 0; i < c.rotation.size(); ++i)
    if (!std::isfinite(c.rotation[i]))
      return bad("calibration.rotation", "[" + std::to_string(i) + "] = " + num(c.rotation[i]) + " must be finite");
  for (std::size_t i = 0; i < c.translation_m.size(); ++i)
    if (!std::isfinite(c.translation_m[i]))
      return bad("calibration.translation_m",
                 "[" + std::to_string(i) + "] = " + num(c.translation_m[i]) + " must be finite");
  const auto& R = c.rotation;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double dot = 0;
      for (int k = 0; k < 3; ++k) dot += R[i * 3 + k] * R[j * 3 + k];
      if (std::fabs(dot - (i == j ? 1.0 : 0.0)) > 1e-3)
        return bad("calibration.rotation", " is not a rotation (its rows are not orthonormal)");
    }
  const double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
                     R[2] * (R[3] * R[7] - R[4] * R[6]);
  if (det < 0) return bad("calibration.rotation", " has determinant -1 (a reflection, not a rotation)");
  if (!(c.baseline_m() > 0)) return bad("calibration.translation_m", " is zero: the pair has no baseline");
  if (c.source.size() > kMaxCalibrationSourceBytes)
    return bad("calibration.source", " has " + std::to_string(c.source.size()) + " bytes, at most " +
                                         std::to_string(kMaxCalibrationSourceBytes));
  // Anything else stereo::validate knows.
  if (Status s = stereo::validate(c); !s.is_ok()) {
    if (field) *field = "calibration";
    return {StatusCode::kInvalidArgument, "calibration: " + s.message()};
  }
  if (field) field->clear();
  return Status::ok();
}

Status validate(const DeviceConfig& c, std::string* field) {
  const auto errs = validation_errors(c.params);
  if (!errs.empty()) {
    const std::string& e = errs.front();
    const auto eq = e.find(" = ");
    std::string name = eq == std::string::npos ? std::string() : e.substr(0, eq);
    std::string index;
    const auto br = name.find('[');
    if (br != std::string::npos) {
      index = name.substr(br);
      name = name.substr(0, br);
    }
    for (const auto& f : kFieldNames) {
      if (name == f.params) {
        const std::string path = std::string(f.path) + index;
        if (field) *field = f.path;
        return {StatusCode::kInvalidArgument, path + e.substr(eq)};
      }
    }
    if (field) field->clear();
    return {StatusCode::kInvalidArgument, e};
  }
  if (Status t = depthcue::validate(c.temporal.filter); !t.is_ok()) {
    // "temporal filter: a_max = 1.5 is out of range [0, 0.99]"
    const std::string& e = t.message();
    const auto eq = e.find(" = ");
    std::string name = eq == std::string::npos ? std::string() : e.substr(0, eq);
    if (const auto colon = name.rfind(": "); colon != std::string::npos) name = name.substr(colon + 2);
    for (const auto& f : kTemporalFieldNames) {
      if (name == f.params) {
        if (field) *field = f.path;
        return {StatusCode::kInvalidArgument, f.path + e.substr(eq)};
      }
    }
    if (field) *field = "temporal";
    return {StatusCode::kInvalidArgument, "temporal: " + e};
  }
  const auto& s = c.stereo;
  if (s.source != DisparitySource::kAuto && s.source != DisparitySource::kGroundTruth &&
      s.source != DisparitySource::kMatcher) {
    if (field) *field = "stereo.source";
    return {StatusCode::kInvalidArgument,
            std::string("stereo.source = ") + to_string(s.source) + " is not one of auto, ground_truth, matcher"};
  }
  if (s.max_disparity_px < 16 || s.max_disparity_px > 512 || s.max_disparity_px % 16 != 0) {
    if (field) *field = "stereo.max_disparity_px";
    return {StatusCode::kInvalidArgument, "stereo.max_disparity_px = " + std::to_string(s.max_disparity_px) +
                                              " is out of range [16, 512] or not a multiple of 16"};
  }
  if (c.calibration)
    if (Status v = validate_calibration(*c.calibration, field); !v.is_ok()) return v;
  if (c.previous_calibration)
    if (Status v = validate_calibration(*c.previous_calibration, field); !v.is_ok())
      return adapter_internal::rename_calibration_field(v, "previous_calibration", field);
  if (field) field->clear();
  return Status::ok();
}

Status check_frame_meta(const FrameMeta& m, std::uint64_t max_frame_bytes) {
  if (m.width_px < 1 || m.width_px > 8192 || m.height_px < 1 || m.height_px > 8192)
    return {StatusCode::kBadFormat, "frame size " + std::to_string(m.width_px) + "x" +
                                        std::to_string(m.height_px) + " is out of range [1, 8192]"};
  if (m.payload_bytes > max_frame_bytes)
    return {StatusCode::kBadFormat, "frame payload of " + std::to_string(m.payload_bytes) +
                                        " bytes exceeds the limit of " + std::to_string(max_frame_bytes)};
  if (m.codec == Codec::kRaw) {
    const std::uint64_t row = static_cast<std::uint64_t>(m.width_px) * bytes_per_pixel(m.pixel_format);
    if (row == 0) return {StatusCode::kBadFormat, "raw frame with an unknown pixel format"};
    if (m.row_stride_bytes != row)
      return {StatusCode::kBadFormat, "raw frame row stride " + std::to_string(m.row_stride_bytes) +
                                          " != width * bytes per pixel " + std::to_string(row)};
    if (static_cast<std::uint64_t>(m.payload_bytes) != row * static_cast<std::uint64_t>(m.height_px))
      return {StatusCode::kBadFormat, "raw frame payload " + std::to_string(m.payload_bytes) +
                                          " bytes != stride * height " + std::to_string(row * m.height_px)};
  } else if (m.payload_bytes == 0) {
    return {StatusCode::kBadFormat, std::string(to_string(m.codec)) + " frame with an empty payload"};
  }
  return Status::ok();
}

Status normalise(SubscribeOptions* o, std::string* field) {
  auto bad = [&](const char* f, const std::string& msg) {
    if (field) *field = f;
    return Status{StatusCode::kInvalidArgument, msg};
  };
  if (o->stream != StreamKind::kEnhanced && o->stream != StreamKind::kDisparity &&
      o->stream != StreamKind::kRawLeft && o->stream != StreamKind::kRawPair)
    return bad("subscribe.stream", "subscribe.stream is not one of enhanced, disparity, raw, raw_pair");
  if (o->codec != Codec::kRaw && o->codec != Codec::kJpeg && o->codec != Codec::kH264)
    return bad("subscribe.codec", "subscribe.codec is not one of raw, jpeg, h264");
  if (o->stream == StreamKind::kDisparity && o->codec != Codec::kRaw)
    return bad("subscribe.codec", std::string("subscribe.codec = ") + to_string(o->codec) +
                                      " is not offered for the disparity stream (float px; use raw)");
  if (o->stream == StreamKind::kRawPair && o->codec == Codec::kH264)
    return bad("subscribe.codec", "subscribe.codec = h264 is not offered for the raw_pair stream (calibration "
                                  "views: use raw or jpeg)");
  if (o->jpeg_quality == 0) o->jpeg_quality = kDefaultJpegQuality;
  if (o->jpeg_quality < 1 || o->jpeg_quality > 100)
    return bad("subscribe.jpeg_quality",
               "subscribe.jpeg_quality = " + std::to_string(o->jpeg_quality) + " is out of range [1, 100]");
  if (!std::isfinite(o->max_rate_fps) || o->max_rate_fps < 0 || o->max_rate_fps > 1000) {
    std::ostringstream s;
    s << "subscribe.max_rate_fps = " << o->max_rate_fps << " is out of range [0, 1000]";
    return bad("subscribe.max_rate_fps", s.str());
  }
  if (o->codec == Codec::kH264) {
    if (o->max_rate_fps != 0)
      return bad("subscribe.max_rate_fps", "subscribe.max_rate_fps must be 0 with codec h264 (each frame of an "
                                           "H.264 stream refers to the one before it; lower h264_bitrate_kbps instead)");
    if (o->h264_bitrate_kbps == 0) o->h264_bitrate_kbps = kDefaultH264BitrateKbps;
    if (o->h264_bitrate_kbps < kMinH264BitrateKbps || o->h264_bitrate_kbps > kMaxH264BitrateKbps)
      return bad("subscribe.h264_bitrate_kbps", "subscribe.h264_bitrate_kbps = " + std::to_string(o->h264_bitrate_kbps) +
                                                    " is out of range [" + std::to_string(kMinH264BitrateKbps) + ", " +
                                                    std::to_string(kMaxH264BitrateKbps) + "]");
    if (o->h264_vbv_buffer_kbit == 0) o->h264_vbv_buffer_kbit = std::max(kMinH264VbvBufferKbit, o->h264_bitrate_kbps / 15);
    if (o->h264_vbv_buffer_kbit < kMinH264VbvBufferKbit || o->h264_vbv_buffer_kbit > kMaxH264VbvBufferKbit)
      return bad("subscribe.h264_vbv_buffer_kbit",
                 "subscribe.h264_vbv_buffer_kbit = " + std::to_string(o->h264_vbv_buffer_kbit) + " is out of range [" +
                     std::to_string(kMinH264VbvBufferKbit) + ", " + std::to_string(kMaxH264VbvBufferKbit) + "]");
    if (o->h264_refresh_frames == 0) o->h264_refresh_frames = kDefaultH264RefreshFrames;
    if (o->h264_refresh_frames < kMinH264RefreshFrames || o->h264_refresh_frames > kMaxH264RefreshFrames)
      return bad("subscribe.h264_refresh_frames",
                 "subscribe.h264_refresh_frames = " + std::to_string(o->h264_refresh_frames) + " is out of range [" +
                     std::to_string(kMinH264RefreshFrames) + ", " + std::to_string(kMaxH264RefreshFrames) + "]");
  } else {
    o->h264_bitrate_kbps = o->h264_vbv_buffer_kbit = o->h264_refresh_frames = 0;
  }
  if (o->queue_depth == 0) o->queue_depth = kDefaultQueueDepth;
  if (o->queue_depth < 1 || o->queue_depth > kMaxQueueDepth)
    return bad("subscribe.queue_depth", "subscribe.queue_depth = " + std::to_string(o->queue_depth) +
                                            " is out of range [1, " + std::to_string(kMaxQueueDepth) + "]");
  if (field) field->clear();
  return Status::ok();
}

std::string FocusStatus::describe() const {
  if (!known) return "unknown";
  char buf[160];
  std::snprintf(buf, sizeof buf, "%.3g m (%.3g px): %s", distance_m, disparity_px, depthcue::describe(reason));
  std::string s = buf;
  if (reason != FocusReason::kManual) {
    if (obstacle_distance_m > 0) std::snprintf(buf, sizeof buf, " (obstacle at %.3g m", obstacle_distance_m);
    else std::snprintf(buf, sizeof buf, " (no obstacle measured");
    s += buf;
    s += ground_found ? ", road plane found)" : ", no road plane)";
  }
  return s;
}

std::string Event::describe() const {
  std::ostringstream s;
  switch (kind) {
    case Kind::kCameraLost: s << "camera lost: " << text; break;
    case Kind::kCameraBack: s << "camera back: " << text; break;
    case Kind::kProcessingFault: s << "processing fault: " << text; break;
    case Kind::kProcessingRecovered: s << "processing recovered: " << text; break;
    case Kind::kConfigChanged: {
      s << "configuration changed to generation " << generation << " by " << text;
      if (!paths.empty()) {
        s << " (";
        for (std::size_t i = 0; i < paths.size(); ++i) s << (i ? ", " : "") << paths[i];
        s << ")";
      }
      break;
    }
    case Kind::kStreamState:
      s << "stream " << to_string(stream) << " (subscription " << subscription_id << ") "
        << to_string(state);
      if (!text.empty()) s << ": " << text;
      break;
    case Kind::kFrozen:
    case Kind::kLate:
    case Kind::kStalled: {
      const char* what = kind == Kind::kFrozen ? "frozen" : kind == Kind::kLate ? "late" : "stalled";
      char ms[32];
      std::snprintf(ms, sizeof ms, "%.0f ms", duration_ms);
      s << what << (raised ? "" : " cleared") << ": stream " << to_string(stream) << " (subscription "
        << subscription_id << ")";
      if (!text.empty()) s << ": " << text;
      else s << ", " << ms;
      break;
    }
  }
  return s.str();
}

Result to_result(const Status& st, std::string field) {
  Result r;
  r.message = st.message();
  r.field = std::move(field);
  switch (st.code()) {
    case StatusCode::kOk: r.code = ResultCode::kOk; break;
    case StatusCode::kInvalidArgument: r.code = ResultCode::kInvalidArgument; break;
    case StatusCode::kNotFound: r.code = ResultCode::kNotFound; break;
    case StatusCode::kUnavailable: r.code = ResultCode::kUnavailable; break;
    case StatusCode::kIoError: r.code = ResultCode::kIoError; break;
    case StatusCode::kBadFormat: r.code = ResultCode::kBadFormat; break;
    case StatusCode::kFailedPrecondition: r.code = ResultCode::kFailedPrecondition; break;
    case StatusCode::kInternal: r.code = ResultCode::kInternal; break;
    case StatusCode::kTimeout: r.code = ResultCode::kTimeout; break;
    case StatusCode::kAborted: r.code = ResultCode::kGenerationMismatch; break;
    case StatusCode::kPermissionDenied: r.code = ResultCode::kPermissionDenied; break;
  }
  return r;
}

Status to_status(const Result& r) {
  switch (r.code) {
    case ResultCode::kOk: return Status::ok();
    case ResultCode::kInvalidArgument: return {StatusCode::kInvalidArgument, r.message};
    case ResultCode::kNotFound: return {StatusCode::kNotFound, r.message};
    case ResultCode::kUnavailable: return {StatusCode::kUnavailable, r.message};
    case ResultCode::kIoError: return {StatusCode::kIoError, r.message};
    case ResultCode::kBadFormat: return {StatusCode::kBadFormat, r.message};
    case ResultCode::kFailedPrecondition: return {StatusCode::kFailedPrecondition, r.message};
    case ResultCode::kInternal: return {StatusCode::kInternal, r.message};
    case ResultCode::kTimeout: return {StatusCode::kTimeout, r.message};
    case ResultCode::kGenerationMismatch: return {StatusCode::kAborted, r.message};
    case ResultCode::kVersionMismatch: return {StatusCode::kFailedPrecondition, r.message};
    case ResultCode::kResourceExhausted: return {StatusCode::kUnavailable, r.message};
    case ResultCode::kPermissionDenied: return {StatusCode::kPermissionDenied, r.message};
  }
  return {StatusCode::kInternal, "the peer sent an unspecified result code" +
                                     (r.message.empty() ? std::string() : ": " + r.message)};
}

}  // namespace depthcue::protocol
