// depthcue: the configuration of the Aravis capture backend (GigE Vision and
// USB3 Vision cameras through Aravis 0.8), docs/CAPTURE.md, "Aravis".
//
// Two layouts:
//   * side by side: one camera whose frames hold both views, left half | right
//     half (`camera`);
//   * pair: two cameras, `left` and `right`, whose frames are paired by their
//     timestamps within `pair_tolerance_us`.
// A camera is selected by its Aravis device id ("Aravis-Fake-GV01",
// "Basler-21234567"), its serial number, its IP address or its MAC address.
//
// Settings left at their "keep" value (0, kCurrent, < 0 for gain) leave the
// camera's own setting alone; every other setting is written to the camera on
// every (re)connection, so a camera that comes back after a power cycle gets
// the same settings again.
//
// Thread-safety: plain value types; the functions are reentrant.
#pragma once

#include <string>

#include "depthcue/status.h"

namespace depthcue::capture {

enum class AravisLayout : int {
  kSideBySide = 0,  ///< one camera, frame = left view | right view
  kPair = 1,        ///< two cameras
};

/// The pixel format the camera is set to; every one is delivered as 8-bit RGB.
enum class AravisPixelFormat : int {
  kCurrent = 0,    ///< keep the camera's format (it must be one of the others)
  kMono8 = 1,      ///< grey, replicated to R = G = B
  kRgb8 = 2,       ///< RGB8 (RGB8Packed), copied as is
  kBayerRg8 = 3,   ///< Bayer mosaics (the GenICam name gives the top-left 2x2
  kBayerGr8 = 4,   ///< row by row: RG = R G / G B), demosaiced with OpenCV's
  kBayerGb8 = 5,   ///< bilinear demosaicing; only in builds with OpenCV
  kBayerBg8 = 6,
};

/// How frames are started.
enum class AravisTrigger : int {
  kAuto = 0,      ///< pair: software trigger where both cameras offer it, else free run; side by side: free run
  kFreeRun = 1,   ///< the camera runs at its own frame rate
  kSoftware = 2,  ///< the backend triggers every camera at frame_rate_hz (an error where a camera lacks it)
};

/// GigE Vision packet resend (asking the camera again for a lost packet).
enum class AravisPacketResend : int {
  kAuto = 0,    ///< where the camera says it supports resend (its GVCP capability register)
  kAlways = 1,  ///< always ask, whatever the camera declares
  kNever = 2,
};

/// The Linux packet socket (AF_PACKET ring) Aravis uses to receive GVSP.
enum class AravisPacketSocket : int {
  kAuto = 0,      ///< disabled for a camera reached over a loopback interface (it receives nothing there), else used
  kEnabled = 1,
  kDisabled = 2,
};

struct AravisConfig {
  AravisLayout layout = AravisLayout::kSideBySide;
  std::string camera;  ///< side by side: the camera (id, serial, IP or MAC address)
  std::string left;    ///< pair: the left camera
  std::string right;   ///< pair: the right camera

  AravisPixelFormat pixel_format = AravisPixelFormat::kCurrent;
  /// The size of ONE view in px, [0, 8192]; 0 = the camera's current size (side
  /// by side: half its width). Side by side, the camera's region is
  /// 2 * width_px x height_px. Region offsets are set to 0.
  int width_px = 0;
  int height_px = 0;
  /// Frames per second, [0, 1000]; 0 = the camera's current rate. Free run: the
  /// camera's AcquisitionFrameRate. Software trigger: the pace of the triggers
  /// (the camera's own rate is then raised to its maximum, so that it never
  /// drops a trigger).
  double frame_rate_hz = 0;
  /// Exposure time in us, [0, 1e7]; 0 = keep the camera's (and its auto mode);
  /// > 0 sets it and turns auto exposure off.
  double exposure_us = 0;
  /// Gain in the camera's units (GenICam Gain, usually dB), [-1, 1000]; < 0 =
  /// keep; >= 0 sets it and turns auto gain off.
  double gain = -1;

  // --- GigE Vision transport (ignored for USB3 Vision cameras) ---
  /// GVSP packet size in bytes, [220, 16404]. Always written: it persists in the
  /// camera between clients. 1400 fits every Ethernet MTU of 1500; jumbo frames
  /// allow 8000+.
  int packet_size_bytes = 1400;
  AravisPacketSocket packet_socket = AravisPacketSocket::kAuto;
  /// Receive socket buffer in bytes, [0, 1 << 30]; 0 = automatic: two frames'
  /// payload, at least 256 KiB (a camera sends a frame's packets in one burst).
  /// The kernel caps it at net.core.rmem_max: raise that for large frames.
  int socket_buffer_bytes = 0;
  AravisPacketResend packet_resend = AravisPacketResend::kAuto;

  // --- stereo and recovery ---
  AravisTrigger trigger = AravisTrigger::kAuto;
  /// Pair: the largest |t_left - t_right| (device timestamps on the host's
  /// monotonic clock) of one stereo pair, in us, [1, 1000000]; it must stay below
  /// half the frame period. Frames without a partner are counted and dropped.
  int pair_tolerance_us = 2000;
  /// Frame buffers per camera, [3, 64].
  int buffers = 8;
  /// A camera with no usable frame for this long is lost, in ms; 0 = automatic:
  /// the larger of 1000 ms and 5 frame periods. [0, 600000].
  int loss_timeout_ms = 0;
  /// After a loss, how often to look for the camera again, in ms, [50, 60000].
  int reconnect_interval_ms = 500;
  /// How long to keep asking for the control privilege of a camera another
  /// client still holds (a client that died keeps it until the camera's heartbeat
  /// timeout, a few seconds), in ms, [0, 120000].
  int privilege_wait_ms = 5000;
  /// Pick a lost camera up again by itself (true), or stay lost until stop().
  /// The service's "aravis" FrameSource turns it off: depthcued's own
  /// stop()/start() cycle reconnects there.
  bool reconnect = true;
};

/// Checks every range above and the layout's camera names; the message names the
/// field ("aravis.pair_tolerance_us = 0 is out of range [1, 1000000]").
Status validate(const AravisConfig& config);

/// Parses the text after "aravis:" in --source: comma-separated key=value pairs,
///   camera=ID                  side by side
///   left=ID,right=ID           pair
///   format=mono8|rgb8|bayer_rg8|bayer_gr8|bayer_gb8|bayer_bg8|current
///   width=PX height=PX fps=HZ exposure_us=US gain=G
///   packet_size=BYTES packet_socket=auto|on|off socket_buffer=BYTES
///   resend=auto|always|never trigger=auto|free|software tolerance_us=US
///   buffers=N loss_timeout_ms=MS reconnect_ms=MS privilege_wait_ms=MS reconnect=on|off
/// e.g. "left=LEFT01,right=RIGHT01,format=bayer_rg8,width=1280,height=720,fps=30".
/// Unknown keys, bad numbers and a missing camera are kInvalidArgument naming the
/// key. The result is validated; on an error `out` is left alone.
Status parse_aravis_config(const std::string& text, AravisConfig* out);
/// The same, starting from `defaults` instead of AravisConfig{} (the service
/// passes its --width, --height and --fps this way).
Status parse_aravis_config(const std::string& text, const AravisConfig& defaults, AravisConfig* out);

/// One line from the configuration alone ("aravis pair LEFT01 + RIGHT01, 1280x720
/// per view, bayer_rg8, 30 fps, auto trigger"), for before a camera is opened.
std::string describe(const AravisConfig& config);

const char* to_string(AravisPixelFormat f);   ///< "mono8", "rgb8", "bayer_rg8", ..., "current"
const char* to_string(AravisTrigger t);       ///< "auto", "free", "software"
const char* to_string(AravisPacketResend r);  ///< "auto", "always", "never"
const char* to_string(AravisPacketSocket s);  ///< "auto", "on", "off"
const char* to_string(AravisLayout l);        ///< "side-by-side", "pair"

}  // namespace depthcue::capture
