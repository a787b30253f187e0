// depthcue: settings of the V4L2 capture backend (target depthcue_capture_v4l2).
//
// One node delivering both views side by side (a UVC stereo camera: the left view
// in the left half) or two nodes, one per view (e.g. a Jetson's two CSI cameras).
// Every setting here needs a reconfiguration (buffers change); there are no
// per-frame controls.
//
// Thread-safety: value types; the functions are reentrant.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

#include "depthcue/status.h"

namespace depthcue::capture::v4l2 {

/// The pixel formats the backend asks a node for (VIDIOC_S_FMT).
enum class PixelFormat {
  kYuyv = 0,   ///< V4L2_PIX_FMT_YUYV, packed 4:2:2 (Y0 U Y1 V), 2 bytes per pixel
  kGrey = 1,   ///< V4L2_PIX_FMT_GREY, 8-bit luma
  kMjpeg = 2,  ///< V4L2_PIX_FMT_MJPEG, one JPEG per frame, decoded with libjpeg-turbo
};
/// "yuyv", "grey", "mjpeg" (the names parse_v4l2_argument accepts).
const char* to_string(PixelFormat format);
/// The V4L2 fourcc of a format.
std::uint32_t fourcc_of(PixelFormat format);
/// A fourcc as its four characters, e.g. "YUYV"; non-printable bytes as '?'.
std::string fourcc_to_string(std::uint32_t fourcc);

/// Which clock a frame's timestamp is read from.
enum class TimestampSource {
  /// The buffer's timestamp when the driver flags it V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC
  /// (UVC, vivid, most CSI drivers); for a driver that flags nothing
  /// (TIMESTAMP_UNKNOWN or COPY, e.g. v4l2loopback 0.12) the buffer's timestamp too
  /// when it is plausibly CLOCK_MONOTONIC (non-zero, not in the future, not older than
  /// 1 s), else the time of dequeue.
  kAuto = 0,
  kBuffer = 1,   ///< always the buffer's timestamp, taken as CLOCK_MONOTONIC (zero: dequeue time)
  kDequeue = 2,  ///< always CLOCK_MONOTONIC when the frame was dequeued
};
const char* to_string(TimestampSource source);

struct V4l2Config {
  /// The node of the left view, or the side-by-side node when right_device is empty.
  std::string left_device;
  /// The node of the right view; empty = left_device delivers both views side by side.
  std::string right_device;
  int width = 1280;    ///< px of ONE view [16, 8192] (a side-by-side node is asked for 2 * width)
  int height = 720;    ///< px [16, 8192]
  PixelFormat format = PixelFormat::kYuyv;
  /// Frames per second asked for with VIDIOC_S_PARM (0 = keep the driver's rate,
  /// [0, 1000]). A driver without frame-rate control keeps its own.
  double fps = 30.0;
  int buffers = 4;     ///< mmap buffers per node [2, 32]
  /// Two nodes: a left and a right frame pair when their timestamps differ by at most
  /// this; must be < half the frame period when fps > 0. [0, 1 s]
  std::chrono::microseconds pair_tolerance{5000};
  /// Frames that wait for a partner, per side [1, 64]; beyond that the oldest is dropped.
  int max_pending = 4;
  /// A streaming node that delivers no frame for this long is reported lost [10 ms, 60 s].
  std::chrono::milliseconds loss_timeout{1000};
  TimestampSource timestamps = TimestampSource::kAuto;
  /// MJPEG only: decode to 3 channels RGB (default) or 1 channel grey.
  int mjpeg_channels = 3;

  bool side_by_side() const { return right_device.empty(); }
};

/// kInvalidArgument naming the first bad field, e.g.
/// "v4l2 width = 7 is out of range [16, 8192]".
Status validate(const V4l2Config& config);

/// Parses the argument of "--source v4l2:ARGUMENT" into `config` (fields not named
/// keep the values `config` holds; the caller seeds width, height and fps from the
/// service's options):
///   DEVICE[,DEVICE][,key=value]...
/// One DEVICE: a side-by-side node; two: the left and the right node. Keys:
///   format=yuyv|grey|mjpeg  width=PX (one view)  height=PX  fps=F  buffers=N
///   tolerance_ms=MS  pending=N  loss_ms=MS  timestamps=auto|buffer|dequeue
/// e.g. "/dev/video0,/dev/video1,format=mjpeg,fps=30,tolerance_ms=4". The result is
/// validated. Errors are kInvalidArgument naming the bad item.
Status parse_v4l2_argument(const std::string& argument, V4l2Config* config);

/// One line, e.g. "v4l2 /dev/video0 + /dev/video1, 2 x 640x480 YUYV @ 30 fps".
std::string describe(const V4l2Config& config);

}  // namespace depthcue::capture::v4l2
