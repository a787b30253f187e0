// depthcue host SDK: a connection to one depthcue camera (docs/SDK.md), over
// TCP ("tcp://HOST:PORT") or USB ("usb://VID:PID", "usb://serial/SERIAL":
// docs/USB.md), with the same protocol, behaviour and errors.
//
//   Status st;
//   auto dev = depthcue::host::Device::connect("tcp://192.168.1.20:7530", {}, &st);
//   if (!dev) { puts(st.to_string().c_str()); return 1; }
//   dev->set_focus_distance_m(3.0f);
//   depthcue::protocol::SubscribeOptions o;  // enhanced, raw
//   auto sub = dev->subscribe(o, &st);
//   depthcue::host::Frame f;
//   while (sub->next(&f, std::chrono::seconds(1))) { ... f.meta, f.payload ... }
//
// Reconnection: when the device or the network goes away, the Device reconnects
// by itself, with a backoff of 100 ms doubling to 1 s (ConnectOptions), and
// restores every subscription it had (same Subscription objects; frames simply
// resume). Requests made while it is reconnecting wait up to request_timeout for
// the connection to come back, then fail with kUnavailable naming the last error.
// A device that speaks another protocol major is never retried (kFailedPrecondition).
// Over USB, an unplug is a lost connection like any other (kReconnecting "... the
// USB device was unplugged"); the SDK watches USB hotplug and retries at once when
// a matching device arrives. UsbCameraWatcher reports arrivals and departures of
// depthcue cameras to the application; list_usb_cameras() lists them.
//
// Thread-safety: Device is thread-safe (any thread may call any method, also
// concurrently). Subscription is thread-safe. Frame is a value type. Callbacks
// (frame, event, connection) run on SDK threads, never on the caller's: a frame
// callback on its subscription's own delivery thread (a slow callback loses that
// subscription's frames, counted in dropped_on_host(), and delays nothing else);
// event and connection callbacks on one shared callback thread. A callback may call
// any Device method except the destructor.
//
// Credentials (docs/SECURITY.md): a device listening on anything but loopback
// gives a connection a role only by its credentials: ConnectOptions::credentials
// (or credentials_file, a file of `depthcue-ctl credentials create`). The
// handshake proves both sides know the credential's secret without sending it
// (HMAC-SHA256 challenge-response); role() says what the connection may do. A
// request the role may not make fails with kPermissionDenied naming the role it
// needs; refused credentials fail connect() (and end reconnection) with
// kPermissionDenied.
//
// Frozen, late, stalled: every subscription but a snapshot is watched
// (picture_watch.h, docs/SDK.md): the SDK raises Event::Kind::kFrozen, kLate and
// kStalled through the event callback, once when each starts and once when it
// clears; a watchdog thread raises kStalled while no frame arrives.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "depthcue/host/export.h"
#include "depthcue/host/picture_watch.h"
#include "depthcue/image.h"
#include "depthcue/protocol/auth.h"
#include "depthcue/protocol/framing.h"
#include "depthcue/protocol/types.h"
#include "depthcue/protocol/version.h"
#include "depthcue/status.h"
#include "depthcue/stereo/calibration.h"

namespace depthcue::host {

struct ConnectOptions {
  std::string client_name = "depthcue-host-sdk";
  /// Reconnect by itself after a lost connection (and restore subscriptions).
  bool reconnect = true;
  std::chrono::milliseconds connect_timeout{2000};
  std::chrono::milliseconds request_timeout{5000};
  std::chrono::milliseconds backoff_initial{100};
  std::chrono::milliseconds backoff_max{1000};
  /// The versions announced in the handshake (defaults: this SDK's); tests set others.
  std::uint32_t protocol_major = protocol::kProtocolMajor;
  std::uint32_t protocol_minor = protocol::kProtocolMinor;
  protocol::FramingLimits limits;
  /// The frozen, late and stalled events (validated by connect()).
  PictureWatchOptions picture_watch;
  /// Credentials for the handshake; none: the connection gets the role the
  /// device gives unauthenticated connections (installer on loopback, else none).
  std::optional<protocol::Credential> credentials;
  /// A credentials file (one credential, mode 0600) read by connect() when
  /// `credentials` is not set; a file that others may read is refused
  /// (kPermissionDenied). Empty: none.
  std::string credentials_file;
};

enum class ConnectionState {
  kConnected,     ///< handshake done; requests and frames flow
  kReconnecting,  ///< the connection was lost; retrying with backoff
  kFailed,        ///< gave up (protocol major mismatch, or reconnect off)
  kClosed,        ///< the Device is being destroyed
};
DEPTHCUE_HOST_API const char* to_string(ConnectionState s);

/// One received frame: its header (everything about it) and its bytes.
struct DEPTHCUE_HOST_API Frame {
  protocol::FrameMeta meta;
  /// Raw: rows of meta.row_stride_bytes (RGB8 or float32 disparity); JPEG: the file
  /// bytes; H.264: one access unit, Annex-B (frame_decoder.h).
  std::vector<std::uint8_t> payload;
  std::int64_t receive_time_unix_ns = 0;  ///< when its last byte arrived (host system clock)
  /// host clock - device clock, ns, as the SDK maps the device's timestamps
  /// (PictureWatchOptions::clock: the estimate, or 0 for synchronised clocks).
  std::int64_t device_clock_offset_ns = 0;

  /// The image as 8-bit RGB (raw RGB8 copied, JPEG decoded). kUnavailable for
  /// JPEG in an SDK built without libjpeg-turbo; kInvalidArgument for disparity;
  /// kFailedPrecondition for H.264 (decode those with host::FrameDecoder,
  /// frame_decoder.h, in order).
  Status to_rgb(ImageU8* out) const;
  /// The disparity (px, < 0 missing) of a raw disparity frame.
  Status to_disparity(ImageF* out) const;
  /// Device send start -> last byte here, in ms (clocks synchronised: loopback).
  double transport_ms() const;
  /// Capture -> last byte here, in ms (clocks synchronised: loopback).
  double end_to_end_ms() const;
  /// The frame's age on arrival: exposure (mapped onto the host clock with
  /// device_clock_offset_ns) -> last byte here, in ms. What kLate compares.
  double age_ms() const;
  /// The duration of a device stage by name, ms (-1 if the frame has none).
  double stage_ms(const std::string& name) const;
};

class DeviceImpl;
struct SubscriptionState;

/// A live subscription. Destroying it unsubscribes.
class DEPTHCUE_HOST_API Subscription {
 public:
  ~Subscription();
  Subscription(const Subscription&) = delete;
  Subscription& operator=(const Subscription&) = delete;

  /// Queue mode: waits at most `timeout` for the next frame (false: none came,
  /// or the subscription ended: see ended()). Not for callback subscriptions.
  bool next(Frame* out, std::chrono::milliseconds timeout);
  /// The subscription's options as the device accepted them (defaults resolved).
  const protocol::SubscribeOptions& options() const;
  /// The device ended it (max_frames delivered) or it was cancelled.
  bool ended() const;
  /// Frames dropped on the host: the application read (or its callback ran) too slowly.
  std::uint64_t dropped_on_host() const;
  /// Frames received so far.
  std::uint64_t received() const;
  /// The SDK's number of this subscription (the same across reconnects): the
  /// subscription_id of its frozen, late and stalled events.
  std::uint32_t id() const;
  /// Whether its picture is frozen, late or stalled now (the last event of each).
  bool frozen() const;
  bool late() const;
  bool stalled() const;
  /// Ends the subscription now (also done by the destructor): frames received and
  /// not yet taken by next() are dropped, and a callback gets no more after the one
  /// it may be running.
  void cancel();

 private:
  friend class DeviceImpl;
  friend class Device;
  Subscription(std::shared_ptr<DeviceImpl> device, std::shared_ptr<SubscriptionState> state);
  std::shared_ptr<DeviceImpl> device_;
  std::shared_ptr<SubscriptionState> state_;
};

using FrameCallback = std::function<void(const Frame&)>;
using EventCallback = std::function<void(const protocol::Event&)>;
using ConnectionCallback = std::function<void(ConnectionState, const std::string& reason)>;

class DEPTHCUE_HOST_API Device {
 public:
  /// Connects and performs the handshake; null with *status on failure:
  /// kUnavailable (refused, unreachable; over USB also: in use by another host
  /// process, permission denied, an SDK built without USB), kTimeout, kNotFound
  /// (unknown host; no such USB device attached), kFailedPrecondition (protocol
  /// version mismatch, with both versions in the message), kInvalidArgument (the
  /// address does not parse).
  static std::unique_ptr<Device> connect(const std::string& uri, const ConnectOptions& options = {},
                                         Status* status = nullptr);
  ~Device();
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;

  /// The device as last seen (handshake and get_info at connect and reconnect;
  /// for a connection without a role, the handshake's model and name only).
  protocol::DeviceInfo info() const;
  /// Asks the device now (kPermissionDenied for a connection without a role).
  Status get_info(protocol::DeviceInfo* out);
  /// What this connection may do, as the device granted it at the last handshake.
  protocol::Role role() const;
  ConnectionState state() const;
  /// The reason of the last disconnection (empty if none).
  std::string last_error() const;
  /// Times the connection was re-established after a loss.
  std::uint64_t reconnects() const;

  // --- configuration (every change is validated as a whole by the device) ---
  Status get_config(protocol::DeviceConfig* out, std::uint64_t* generation = nullptr);
  /// A partial update (the paths of `update`); `after`/`generation` receive the
  /// device's configuration after it. A refused update changes nothing; the
  /// status names the field. With update.if_generation set, kAborted when someone
  /// else changed the configuration since.
  Status set_config(const protocol::ConfigUpdate& update, protocol::DeviceConfig* after = nullptr,
                    std::uint64_t* generation = nullptr, std::vector<std::string>* changed = nullptr);
  /// "PATH=VALUE" assignments ("focus.distance_m=3", "dof.enabled=off"), in one update.
  Status set(const std::vector<std::string>& assignments, std::uint64_t* generation = nullptr);
  Status set_focus_distance_m(float metres);
  Status set_focus_disparity_px(float px);
  /// Focus mode nearest: the device follows the nearest obstacle in the region of
  /// interest (the road excluded). With `roi`, that region too (else the device's
  /// stays); a bad one is refused naming the field ("focus.roi.w = 0 is out of
  /// range (0, 1]").
  Status set_focus_nearest(const std::optional<FocusRoi>& roi = std::nullopt);
  /// The region of interest of focus mode nearest (any mode: kept for when it is on).
  Status set_focus_roi(const FocusRoi& roi);
  /// How focus mode nearest measures and follows (percentile, ground tolerance,
  /// hysteresis, maximum speed).
  Status set_nearest_focus(const NearestFocus& settings);
  /// Where the device focuses now and why (its latest frame's; every frame says it
  /// too: Frame::meta.focus), and, if `settings` is given, its focus settings (the
  /// configuration's mode, distance, disparity, ROI and nearest settings).
  Status get_focus(protocol::FocusStatus* where, Params* settings = nullptr);
  /// "dof", "contrast", "usm" or "desat".
  Status set_effect(const std::string& effect, bool on);
  Status set_aperture_mm(float mm);
  Status set_contrast_gains(const std::vector<float>& gamma);
  Status set_usm_strength(float rho_l_per_px);
  Status set_desaturation_xi(float xi);
  Status set_levels(int levels);
  /// How the device makes the refined disparity that drives the cues
  /// (Refinement::kFillMedian, the default, or kPaper); with `fill_median`, that
  /// window too (else the device's stays). A bad window is refused naming the
  /// field ("refinement.fill_median.radius_px = 9 is out of range [1, 8]").
  Status set_refinement(Refinement mode, const std::optional<FillMedianParams>& fill_median = std::nullopt);
  /// Switches the temporal filter of the matcher's disparity (on by default);
  /// with `filter`, its parameters too (else the device's stay). Applies from the
  /// next frame on; switched on, the filter starts afresh.
  Status set_temporal_filter(bool on, const std::optional<TemporalFilterParams>& filter = std::nullopt);
  /// The calibration installed on the device (configuration path "calibration");
  /// *out = std::nullopt when none is.
  Status get_calibration(std::optional<stereo::StereoCalibration>* out, std::uint64_t* generation = nullptr);
  /// Installs `calibration` in place of any other (read one from a file with
  /// stereo::read_calibration_file). The device checks it against its camera: a
  /// refusal (kInvalidArgument; kUnavailable for an unrectified one on a device
  /// that cannot rectify) names the field ("calibration.width = 640 is not the
  /// camera's width: ..."). Not saved until save().
  Status set_calibration(const stereo::StereoCalibration& calibration, std::uint64_t* generation = nullptr);
  /// Removes the installed calibration (no change if there is none). Not saved until save().
  Status clear_calibration(std::uint64_t* generation = nullptr);
  /// Installs again the calibration that the last change of the calibration
  /// replaced (the device keeps it as previous_calibration; the one it replaces
  /// becomes the previous one, so a second rollback undoes the first), only if
  /// nobody changed the configuration in between (else kAborted). *rolled_back:
  /// the calibration now installed. kFailedPrecondition naming
  /// previous_calibration when the device keeps none. Not saved until save().
  Status rollback_calibration(std::optional<stereo::StereoCalibration>* rolled_back = nullptr,
                              std::uint64_t* generation = nullptr);
  /// Saves the running configuration on the device; *path = where.
  Status save(std::string* path = nullptr);
  /// Replaces the running configuration by the defaults (not saved); the
  /// calibration stays.
  Status reset(std::uint64_t* generation = nullptr);

  Status get_statistics(protocol::Statistics* out);

  // --- streams ---
  /// Queue mode: frames wait in a host-side queue of `host_queue_depth` (latest
  /// frame wins) for Subscription::next().
  std::unique_ptr<Subscription> subscribe(const protocol::SubscribeOptions& options, Status* status,
                                          int host_queue_depth = 4);
  /// Callback mode: `callback` runs on the subscription's own thread.
  std::unique_ptr<Subscription> subscribe(const protocol::SubscribeOptions& options, FrameCallback callback,
                                          Status* status);
  /// The next frame of a stream, once.
  Status snapshot(protocol::StreamKind stream, protocol::Codec codec, Frame* out,
                  std::chrono::milliseconds timeout = std::chrono::milliseconds(5000), int jpeg_quality = 0);

  // --- events ---
  void set_event_callback(EventCallback callback);
  /// New limits for the frozen, late and stalled events; every subscription's
  /// watch starts afresh with them. kInvalidArgument naming the field.
  Status set_picture_watch(const PictureWatchOptions& options);
  PictureWatchOptions picture_watch() const;
  void set_connection_callback(ConnectionCallback callback);

 private:
  explicit Device(std::shared_ptr<DeviceImpl> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<DeviceImpl> impl_;
};

// --- USB discovery and hotplug (docs/USB.md) ---

/// A depthcue camera attached to this host's USB (any device with a depthcue
/// interface, whatever its VID:PID).
struct UsbCamera {
  std::string uri;            ///< what Device::connect takes: usb://serial/SERIAL (usb://VID:PID without a serial)
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;
  std::string serial;         ///< "" if it has none or could not be opened
  std::string manufacturer;
  std::string product;
  std::string port_path;      ///< "1-1.2": bus, then hub ports
  std::string speed;          ///< "full", "high", "super", ...
  bool accessible = true;     ///< false: it could not be opened (see open_error; permissions: docs/USB.md)
  std::string open_error;
  std::string description;    ///< one line: "1209:0001 serial CAM-0042 'depthcue' bus 1 port 1-1 high speed"
};

/// Every depthcue camera attached now, in a stable order (bus, then port).
/// kUnavailable in an SDK built without USB support.
DEPTHCUE_HOST_API Status list_usb_cameras(std::vector<UsbCamera>* out);

enum class UsbCameraEventKind { kArrived, kLeft };
DEPTHCUE_HOST_API const char* to_string(UsbCameraEventKind k);  ///< "arrived", "left"
using UsbCameraCallback = std::function<void(UsbCameraEventKind, const UsbCamera&)>;

class UsbCameraWatcherImpl;

/// Reports depthcue cameras as they are plugged in and out (USB hotplug; on Linux
/// it needs udev running, as every desktop and most embedded systems have).
/// Thread-safety: the callback runs on the watcher's own thread, one event at a
/// time, in order; it may call anything except the watcher's destructor.
class DEPTHCUE_HOST_API UsbCameraWatcher {
 public:
  /// With `report_present`, the cameras attached now come first as kArrived.
  /// A camera is reported leaving only once the watcher has seen it arrive, so
  /// without `report_present` one attached before start() never is.
  /// Null with *status: kUnavailable (no USB support in this SDK, no hotplug in
  /// this libusb), kInternal.
  static std::unique_ptr<UsbCameraWatcher> start(UsbCameraCallback callback, bool report_present, Status* status);
  /// Stops watching; no callback runs after it returns.
  ~UsbCameraWatcher();
  UsbCameraWatcher(const UsbCameraWatcher&) = delete;
  UsbCameraWatcher& operator=(const UsbCameraWatcher&) = delete;

 private:
  explicit UsbCameraWatcher(std::unique_ptr<UsbCameraWatcherImpl> impl);
  std::unique_ptr<UsbCameraWatcherImpl> impl_;
};

}  // namespace depthcue::host
