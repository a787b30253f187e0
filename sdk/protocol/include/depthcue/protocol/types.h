// depthcue: the domain types of the control protocol, shared by the device
// service and the host SDK. They hold no protobuf type: generated types meet these
// in one place only, depthcue/protocol/adapter.h.
//
// Thread-safety: plain value types.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "depthcue/nearest_focus.h"
#include "depthcue/params.h"
#include "depthcue/status.h"
#include "depthcue/stereo/calibration.h"
#include "depthcue/temporal_filter.h"

namespace depthcue::protocol {

/// kRawPair: the unrectified left and right views side by side (2 x width).
enum class StreamKind : int { kEnhanced = 1, kDisparity = 2, kRawLeft = 3, kRawPair = 4 };
/// kH264: one Annex-B access unit per frame (common.proto, CODEC_H264).
enum class Codec : int { kRaw = 1, kJpeg = 2, kH264 = 3 };
enum class PixelFormat : int { kRgb8 = 1, kGray8 = 2, kDisparityF32 = 3 };
/// Where the disparity that drives the depth cues comes from.
enum class DisparitySource : int {
  kAuto = 1,         ///< the stereo matcher where built, else the source's ground truth
  kGroundTruth = 2,  ///< the simulated camera's exact disparity
  kMatcher = 3,      ///< SGM on the stereo pair (depthcue_stereo)
  kNone = 4,         ///< reported only: no disparity at all (the frame renders in focus)
};

const char* to_string(StreamKind s);   ///< "enhanced", "disparity", "raw", "raw_pair"
const char* to_string(Codec c);        ///< "raw", "jpeg", "h264"
const char* to_string(PixelFormat f);  ///< "rgb8", "gray8", "disparity_f32"
const char* to_string(DisparitySource s);  ///< "auto", "ground_truth", "matcher", "none"
/// Parses the names above (and "raw_left" for StreamKind::kRawLeft); the error names `what`.
Status parse_stream_kind(const std::string& text, StreamKind* out);
Status parse_codec(const std::string& text, Codec* out);
/// Bytes per pixel of a raw frame of this format.
int bytes_per_pixel(PixelFormat f);

/// Stereo settings of the device.
struct StereoSettings {
  DisparitySource source = DisparitySource::kAuto;  ///< kAuto, kGroundTruth or kMatcher
  int max_disparity_px = 128;                       ///< [16, 512], multiple of 16
};

/// The temporal filter of the matcher's disparity in the device's frame path
/// (docs/ALGORITHM.md, "Temporal filter (device path)"): between the matcher and
/// the depth cues, on frames whose disparity is the matcher's only. A per-frame
/// control: a change applies from the next frame on; switched on, the filter
/// starts afresh.
struct TemporalSettings {
  bool enabled = true;
  TemporalFilterParams filter;
};

/// Everything a client can configure: the depth-cue parameters and the device's
/// own settings. The protocol's Configuration message maps onto it one to one.
struct DeviceConfig {
  Params params;
  StereoSettings stereo;
  TemporalSettings temporal;
  /// The stereo pair's calibration (path "calibration", replaced whole); no value
  /// = none installed. An unrectified one makes the device remap every frame.
  std::optional<stereo::StereoCalibration> calibration;
  /// The calibration the last change of `calibration` replaced (path
  /// "previous_calibration"), kept for a rollback; set only by apply_update, never
  /// by a client's update. No value = none.
  std::optional<stereo::StereoCalibration> previous_calibration;
};

/// Checks every field (depthcue::validate for the parameters and for the temporal
/// filter's); the message names
/// the protocol path of the first bad field ("dof.aperture_mm = -1 is out of range
/// [0, 1000]") and *field is set to that path.
Status validate(const DeviceConfig& c, std::string* field = nullptr);

/// The checks of a calibration that need no camera: sizes in [1, 32768], every
/// value finite, focal lengths positive, distortion counts OpenCV takes, R 9
/// values orthonormal with determinant +1, T 3 values not all zero, the source
/// at most 4096 bytes, then stereo::validate. kInvalidArgument; *field is the
/// dotted path of the first bad one ("calibration.left.fx",
/// "calibration.rotation", "calibration.translation_m"; "calibration" for what
/// only stereo::validate finds).
Status validate_calibration(const stereo::StereoCalibration& c, std::string* field = nullptr);
/// Bytes kept of a calibration's `source` (longer ones are cut, on a UTF-8
/// character boundary, when sent or saved).
constexpr std::size_t kMaxCalibrationSourceBytes = 4096;

/// A partial update: the values of `values` at the dotted `paths` (the protocol's
/// field paths, e.g. "focus.distance_m") replace the device's. Optionally
/// conditional on the device's generation.
struct ConfigUpdate {
  DeviceConfig values;
  std::vector<std::string> paths;
  std::optional<std::uint64_t> if_generation;

  ConfigUpdate& focus_distance_m(float m);
  ConfigUpdate& focus_disparity_px(float px);
  /// Focus mode nearest; with `roi`, that region of interest too (else the
  /// device's stays).
  ConfigUpdate& focus_nearest(const std::optional<FocusRoi>& roi = std::nullopt);
  /// The region of interest of focus mode nearest (paths focus.roi.x, .y, .w, .h).
  ConfigUpdate& focus_roi(const FocusRoi& roi);
  /// How focus mode nearest measures and follows (paths focus.nearest.*).
  ConfigUpdate& nearest_focus(const NearestFocus& settings);
  ConfigUpdate& aperture_mm(float mm);
  ConfigUpdate& effect(const std::string& name, bool on);  ///< "dof", "contrast", "usm", "desat" (not checked here)
  ConfigUpdate& levels(int n);
  ConfigUpdate& contrast_gains(const std::vector<float>& gamma);
  ConfigUpdate& usm_strength(float rho_l_per_px);
  ConfigUpdate& desaturation_xi(float xi);
  /// How the refined disparity is made (path refinement.mode); with `fill_median`,
  /// its window too (paths refinement.fill_median.*).
  ConfigUpdate& refinement(Refinement mode, const std::optional<FillMedianParams>& fill_median = std::nullopt);
  /// The window of the fill-median refinement (paths refinement.fill_median.*).
  ConfigUpdate& fill_median(const FillMedianParams& window);
  /// Switches the temporal filter (path temporal.enabled); with `filter`, its
  /// parameters too (paths temporal.a_max, .tau_image_levels2, .tau_disparity_px2,
  /// .max_hold_frames, .confirm_frames).
  ConfigUpdate& temporal(bool on, const std::optional<TemporalFilterParams>& filter = std::nullopt);
  /// The temporal filter's parameters (the same paths), its switch left as it is.
  ConfigUpdate& temporal_filter(const TemporalFilterParams& filter);
  /// Installs `c` (replacing any calibration), or removes it (std::nullopt).
  ConfigUpdate& calibration(const std::optional<stereo::StereoCalibration>& c);
  /// Every field (a full replacement).
  ConfigUpdate& all(const DeviceConfig& c);
};

/// The effects a client may switch, by their protocol names.
const std::vector<std::string>& effect_names();  ///< {"dof", "contrast", "usm", "desat"}

struct DeviceIdentity {
  std::string model;
  std::string serial;
  std::string firmware_version;
  std::string name;
};

struct Capabilities {
  std::vector<StreamKind> streams;
  std::vector<Codec> codecs;
  std::vector<std::string> backends;
  std::vector<DisparitySource> disparity_sources;
  std::uint32_t max_message_bytes = 0;
  std::uint32_t max_chunk_bytes = 0;
  std::uint64_t max_frame_bytes = 0;
  std::uint32_t max_subscriptions = 0;
  bool has_codec(Codec c) const;
};

struct DeviceInfo {
  DeviceIdentity identity;
  Capabilities capabilities;
  std::string source;
  bool source_is_test = false;
  std::string backend;
  CameraModel camera;
  bool camera_from_source = false;
  int width_px = 0;
  int height_px = 0;
  double nominal_fps = 0;
  std::string config_origin;
  std::uint32_t protocol_major = 0;
  std::uint32_t protocol_minor = 0;
};

struct StageTiming {
  std::string name;
  std::uint32_t duration_us = 0;
};

/// Where a frame is focused and why (v1.FocusStatus).
struct FocusStatus {
  bool known = false;  ///< false: the device said nothing (one built before focus reports)
  FocusReason reason = FocusReason::kManual;
  float distance_m = 0;           ///< the focus plane z0, m
  float disparity_px = 0;         ///< the same plane as a disparity (the camera model in effect), px
  float obstacle_distance_m = 0;  ///< nearest: the obstacle on the last map, m; 0 = none
  bool ground_found = false;      ///< nearest: the road plane was found on that map
  /// "4.02 m (20.4 px): nearest obstacle (obstacle at 4.00 m)"; "unknown" when not known.
  std::string describe() const;
};

/// Why a frame of the enhanced stream is the plain picture (v1.PlainReason).
enum class PlainReason : int {
  kNone = 0,          ///< not plain (or a device that does not say)
  kColdStart = 1,     ///< the depth-cue pipeline is not ready yet
  kFault = 2,         ///< re-initialising after a processing (GPU) fault
  kDeadline = 3,      ///< the enhancement missed the per-frame deadline
  kNoProcessor = 4,   ///< this device has no depth-cue pipeline at all
};
const char* to_string(PlainReason r);  ///< "none", "cold_start", "fault", "deadline", "no_processor"

/// Describes one frame exactly (the protocol's FrameHeader).
struct FrameMeta {
  std::uint32_t subscription_id = 0;
  StreamKind stream = StreamKind::kEnhanced;
  std::uint64_t capture_sequence = 0;
  std::uint64_t output_sequence = 0;
  std::int64_t capture_time_unix_ns = 0;
  std::int64_t send_time_unix_ns = 0;
  int width_px = 0;
  int height_px = 0;
  PixelFormat pixel_format = PixelFormat::kRgb8;
  Codec codec = Codec::kRaw;
  std::uint32_t row_stride_bytes = 0;
  std::uint32_t payload_bytes = 0;
  std::uint64_t config_generation = 0;
  DisparitySource disparity_source = DisparitySource::kNone;
  std::vector<StageTiming> stages;
  std::uint64_t subscription_dropped_frames = 0;
  /// Not live: the last good frame, repeated while the camera is lost (stream.proto).
  bool stale = false;
  /// The (rectified) camera picture without depth cues: the pipeline is not ready
  /// (cold start) or fell back after a GPU fault (stream.proto).
  bool plain = false;
  /// Why the picture is plain (kNone when it is not).
  PlainReason plain_reason = PlainReason::kNone;
  FocusStatus focus;  ///< where this frame is focused and why
  /// A hash of a sparse sample of the camera's left image as captured, before any
  /// processing (content_sample_hash, docs/PROTOCOL.md "Frames"): the same value
  /// on consecutive live frames means the camera repeated its picture. 0 = the
  /// device does not say (one built before it).
  std::uint64_t content_hash = 0;
  /// H.264: this access unit begins an intra refresh (SPS, PPS, recovery-point
  /// SEI): a decoder may start here (stream.proto). false for other codecs.
  bool keyframe = false;
};

/// Checks that a header is self-consistent (sizes, stride, payload size of a raw
/// frame); a receiver calls it before allocating anything.
Status check_frame_meta(const FrameMeta& m, std::uint64_t max_frame_bytes);

struct SubscribeOptions {
  StreamKind stream = StreamKind::kEnhanced;
  Codec codec = Codec::kRaw;
  int jpeg_quality = 0;       ///< [1, 100]; 0 = 85
  float max_rate_fps = 0;     ///< [0, 1000]; 0 = every processed frame
  int queue_depth = 0;        ///< [1, 16]; 0 = 2
  std::uint32_t max_frames = 0;  ///< 0 = unlimited
  /// Codec::kH264 only (0 = the default; the other codecs ignore them and
  /// normalise() sets them to 0). control.proto, SubscribeRequest.
  int h264_bitrate_kbps = 0;     ///< the bitrate cap, kbit/s, [100, 100000]; 0 = 20000
  int h264_vbv_buffer_kbit = 0;  ///< VBV buffer, kbit, [10, 100000]; 0 = bitrate / 15
  int h264_refresh_frames = 0;   ///< intra-refresh period, frames, [2, 300]; 0 = 7
};
constexpr int kDefaultJpegQuality = 85;
constexpr int kDefaultH264BitrateKbps = 20000;
constexpr int kMinH264BitrateKbps = 100, kMaxH264BitrateKbps = 100000;
constexpr int kMinH264VbvBufferKbit = 10, kMaxH264VbvBufferKbit = 100000;
constexpr int kDefaultH264RefreshFrames = 7;
constexpr int kMinH264RefreshFrames = 2, kMaxH264RefreshFrames = 300;
constexpr int kDefaultQueueDepth = 2;
constexpr int kMaxQueueDepth = 16;
/// Checks the ranges above and the stream/codec pair; resolves the zeros to the
/// defaults. The message names the field ("subscribe.queue_depth = 99 ...").
Status normalise(SubscribeOptions* o, std::string* field = nullptr);

struct StageStatistics {
  std::string name;
  double last_ms = 0, mean_ms = 0, max_ms = 0;
};

struct SubscriptionStatistics {
  std::uint32_t subscription_id = 0;
  StreamKind stream = StreamKind::kEnhanced;
  Codec codec = Codec::kRaw;
  std::uint64_t frames_sent = 0;
  std::uint64_t frames_dropped = 0;
  std::uint64_t bytes_sent = 0;
  std::uint32_t queued_frames = 0;
  std::uint32_t queue_depth = 0;
};

struct ConnectionStatistics {
  std::string peer;
  std::string client_name;
  std::string sdk_version;  ///< the client's host SDK version from its HELLO; empty: an older client
  double connected_s = 0;
  std::vector<SubscriptionStatistics> subscriptions;
  std::uint64_t queued_bytes = 0;
};

/// A camera's (or V4L2 node's) stream counters (v1.CaptureStreamStatistics).
struct CaptureStreamStatistics {
  std::string role;   ///< "left", "right", "camera"
  std::string name;   ///< camera id or node path
  std::uint64_t frames_received = 0, frames_failed = 0, frames_missing = 0, frames_underrun = 0,
                frames_rejected = 0, frames_unpaired = 0;
  std::uint64_t packets_missing = 0, packets_resent = 0, resend_requests = 0;
};

/// The capture backend's counters and the camera events (v1.CaptureStatistics).
struct CaptureStatistics {
  std::string source_kind;
  std::vector<CaptureStreamStatistics> streams;
  std::uint64_t pairs = 0, unpaired_left = 0, unpaired_right = 0, out_of_order = 0;
  double max_pair_skew_us = 0;
  std::uint64_t camera_lost = 0, camera_returned = 0;
};

struct Statistics {
  double uptime_s = 0;
  double capture_fps = 0;
  double processed_fps = 0;
  std::uint64_t frames_captured = 0;
  std::uint64_t frames_processed = 0;
  std::uint64_t frames_dropped_before_processing = 0;
  std::uint64_t frames_failed = 0;
  std::vector<StageStatistics> stages;
  double device_latency_mean_ms = 0;
  std::uint64_t config_generation = 0;
  DisparitySource disparity_source = DisparitySource::kNone;
  bool camera_connected = false;
  std::vector<ConnectionStatistics> connections;
  std::uint64_t frame_queue_bytes = 0;
  std::uint64_t frame_queue_bytes_max = 0;
  std::uint64_t frames_dropped_subscribers = 0;
  std::string backend;
  CaptureStatistics capture;
  std::uint64_t frames_plain = 0;    ///< frames sent as plain pictures (FrameMeta::plain)
  std::uint64_t gpu_faults = 0;      ///< GPU errors of the pipeline or matcher since start
  std::uint64_t gpu_recoveries = 0;  ///< times the GPU path ran again after a fault
  /// Frames sent as plain pictures because the enhancement missed the per-frame
  /// deadline (PlainReason::kDeadline; also counted in frames_plain).
  std::uint64_t frames_deadline_missed = 0;
  /// Capture exposure -> last byte of the frame written to a client, over the
  /// statistics window, ms (0 = no frame sent).
  double exposure_to_sent_p50_ms = 0, exposure_to_sent_p99_ms = 0;
  std::string matcher;               ///< the stereo matcher that ran: "cuda", "opencv", "reference", "" none
  /// The matcher's bad-2.0 against the source's ground truth, percent [0, 100];
  /// -1 = unknown (no matcher, no ground truth, or a device that does not say).
  double disparity_bad2_percent = -1;
  bool rectifying = false;           ///< a calibration is applied: frames are remapped
  bool enhanced_ready = false;       ///< the depth-cue pipeline is ready (false at cold start, after a fault)
  FocusStatus focus;                 ///< the latest processed frame's focus and why
};

enum class StreamStateKind : int { kStarted = 1, kStopped = 2, kEnded = 3, kStalled = 4, kResumed = 5 };
const char* to_string(StreamStateKind k);

/// An asynchronous event from the device.
struct Event {
  /// kFrozen, kLate and kStalled are raised by the host SDK itself (its picture
  /// watch, depthcue/host/picture_watch.h), never sent by a device: event_sequence
  /// 0, time_unix_ns the host's clock, subscription_id and stream the
  /// subscription's, `raised` false when the condition has cleared.
  enum class Kind {
    kCameraLost,
    kCameraBack,
    kConfigChanged,
    kStreamState,
    kProcessingFault,
    kProcessingRecovered,
    kFrozen,   ///< live frames keep coming but the camera image does not change
    kLate,     ///< a frame's age (exposure to arrival) exceeds the limit
    kStalled,  ///< no frame for longer than the limit
  };
  Kind kind = Kind::kConfigChanged;
  std::uint64_t event_sequence = 0;
  std::int64_t time_unix_ns = 0;
  std::string text;                  ///< camera_lost: reason; camera_back: source; config_changed: changed_by; stream_state: reason;
                                     ///< processing_fault: reason; processing_recovered: detail
  std::uint64_t generation = 0;      ///< config_changed
  std::vector<std::string> paths;    ///< config_changed
  std::uint32_t subscription_id = 0; ///< stream_state: the device's id; frozen, late, stalled: the SDK's
                                     ///< (host::Subscription::id(), the same across reconnects)
  StreamKind stream = StreamKind::kEnhanced;          ///< stream_state, frozen, late, stalled
  StreamStateKind state = StreamStateKind::kStarted;  ///< stream_state
  bool raised = true;                ///< frozen, late, stalled: true raised, false cleared
  /// frozen: how long the picture has not changed (exposure times, ms); late: the
  /// frame's age, ms; stalled: time since the last frame, ms.
  double duration_ms = 0;
  std::string describe() const;      ///< one line for logs and the CLI
};
/// "camera_lost", "camera_back", "config_changed", "stream_state", "processing_fault",
/// "processing_recovered", "frozen", "late", "stalled": the names the CLI's JSON and
/// the Python bindings give an event.
const char* to_string(Event::Kind k);

/// A result as the protocol carries it: a code (the protocol has a few more than
/// StatusCode: generation and version mismatch), a message and the field at fault.
enum class ResultCode : int {
  kOk = 1,
  kInvalidArgument = 2,
  kNotFound = 3,
  kUnavailable = 4,
  kIoError = 5,
  kBadFormat = 6,
  kFailedPrecondition = 7,
  kInternal = 8,
  kTimeout = 9,
  kGenerationMismatch = 10,
  kVersionMismatch = 11,
  kResourceExhausted = 12,
  kPermissionDenied = 13,
};
struct Result {
  ResultCode code = ResultCode::kOk;
  std::string message;
  std::string field;
  bool ok() const { return code == ResultCode::kOk; }
};
/// StatusCode <-> ResultCode, one place. kAborted <-> kGenerationMismatch;
/// kVersionMismatch and kResourceExhausted read back as kFailedPrecondition and
/// kUnavailable.
Result to_result(const Status& s, std::string field = {});
Status to_status(const Result& r);
const char* to_string(ResultCode c);  ///< "invalid_argument", ...

}  // namespace depthcue::protocol
