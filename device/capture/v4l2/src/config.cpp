#include "depthcue/capture/v4l2/config.h"

#include <linux/videodev2.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "depthcue/parse_number.h"

namespace depthcue::capture::v4l2 {

const char* to_string(PixelFormat format) {
  switch (format) {
    case PixelFormat::kYuyv: return "yuyv";
    case PixelFormat::kGrey: return "grey";
    case PixelFormat::kMjpeg: return "mjpeg";
  }
  return "unknown";
}

std::uint32_t fourcc_of(PixelFormat format) {
  switch (format) {
    case PixelFormat::kYuyv: return V4L2_PIX_FMT_YUYV;
    case PixelFormat::kGrey: return V4L2_PIX_FMT_GREY;
    case PixelFormat::kMjpeg: return V4L2_PIX_FMT_MJPEG;
  }
  return 0;
}

std::string fourcc_to_string(std::uint32_t fourcc) {
  std::string s(4, '?');
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((fourcc >> (8 * i)) & 0xff);
    if (c >= 0x20 && c < 0x7f) s[i] = c;
  }
  // Trailing blanks ("Y8  ") read better trimmed.
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

const char* to_string(TimestampSource source) {
  switch (source) {
    case TimestampSource::kAuto: return "auto";
    case TimestampSource::kBuffer: return "buffer";
    case TimestampSource::kDequeue: return "dequeue";
  }
  return "unknown";
}

namespace {

Status bad(const std::string& message) { return {StatusCode::kInvalidArgument, message}; }

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

}  // namespace

Status validate(const V4l2Config& c) {
  if (c.left_device.empty()) return bad("v4l2 left_device is empty (expected a node such as /dev/video0)");
  if (!c.right_device.empty() && c.right_device == c.left_device)
    return bad("v4l2 right_device = " + c.right_device + " is the left device too (name one node for side by side)");
  if (c.width < 16 || c.width > 8192) return bad("v4l2 width = " + std::to_string(c.width) + " is out of range [16, 8192]");
  if (c.height < 16 || c.height > 8192)
    return bad("v4l2 height = " + std::to_string(c.height) + " is out of range [16, 8192]");
  if (c.format != PixelFormat::kYuyv && c.format != PixelFormat::kGrey && c.format != PixelFormat::kMjpeg)
    return bad("v4l2 format = " + std::to_string(static_cast<int>(c.format)) + " is not yuyv, grey or mjpeg");
  if (c.format == PixelFormat::kYuyv && c.width % 2 != 0)
    return bad("v4l2 width = " + std::to_string(c.width) + " must be even for yuyv (2 pixels share U and V)");
  if (!(c.fps >= 0 && c.fps <= 1000)) return bad("v4l2 fps = " + num(c.fps) + " is out of range [0, 1000]");
  if (c.buffers < 2 || c.buffers > 32) return bad("v4l2 buffers = " + std::to_string(c.buffers) + " is out of range [2, 32]");
  const auto tol_us = c.pair_tolerance.count();
  if (tol_us < 0 || tol_us > 1'000'000)
    return bad("v4l2 pair_tolerance = " + std::to_string(tol_us) + " us is out of range [0, 1 s]");
  if (!c.side_by_side() && c.fps > 0 && static_cast<double>(tol_us) >= 0.5e6 / c.fps)
    return bad("v4l2 pair_tolerance = " + num(static_cast<double>(tol_us) / 1000.0) +
               " ms must be less than half the frame period (" + num(500.0 / c.fps) + " ms at " + num(c.fps) +
               " fps), or a frame could pair with either of two neighbours");
  if (c.max_pending < 1 || c.max_pending > 64)
    return bad("v4l2 max_pending = " + std::to_string(c.max_pending) + " is out of range [1, 64]");
  const auto loss = c.loss_timeout.count();
  if (loss < 10 || loss > 60'000) return bad("v4l2 loss_timeout = " + std::to_string(loss) + " ms is out of range [10, 60000]");
  if (c.timestamps != TimestampSource::kAuto && c.timestamps != TimestampSource::kBuffer &&
      c.timestamps != TimestampSource::kDequeue)
    return bad("v4l2 timestamps = " + std::to_string(static_cast<int>(c.timestamps)) + " is not auto, buffer or dequeue");
  if (c.mjpeg_channels != 1 && c.mjpeg_channels != 3)
    return bad("v4l2 mjpeg_channels = " + std::to_string(c.mjpeg_channels) + " must be 1 or 3");
  return Status::ok();
}

Status parse_v4l2_argument(const std::string& argument, V4l2Config* config) {
  V4l2Config c = *config;
  if (argument.empty()) return bad("v4l2 argument is empty: it names no device (expected e.g. v4l2:/dev/video0)");
  std::vector<std::string> items;
  std::size_t start = 0;
  while (start <= argument.size()) {
    const std::size_t comma = argument.find(',', start);
    const std::size_t end = comma == std::string::npos ? argument.size() : comma;
    items.push_back(argument.substr(start, end - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  std::vector<std::string> devices;
  for (const std::string& item : items) {
    if (item.empty()) return bad("v4l2 argument '" + argument + "' has an empty item (expected DEVICE[,DEVICE][,key=value]...)");
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos) {
      devices.push_back(item);
      continue;
    }
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    long long iv = 0;
    double dv = 0;
    if (key == "format") {
      if (value == "yuyv") c.format = PixelFormat::kYuyv;
      else if (value == "grey" || value == "gray") c.format = PixelFormat::kGrey;
      else if (value == "mjpeg" || value == "mjpg") c.format = PixelFormat::kMjpeg;
      else return bad("v4l2 format=" + value + " is not supported (supported: yuyv, grey, mjpeg)");
    } else if (key == "width" || key == "height" || key == "buffers" || key == "pending") {
      if (!parse_integer(value, &iv) || iv < 0 || iv > 1'000'000)
        return bad("v4l2 " + key + "=" + value + " is not a whole number");
      if (key == "width") c.width = static_cast<int>(iv);
      else if (key == "height") c.height = static_cast<int>(iv);
      else if (key == "buffers") c.buffers = static_cast<int>(iv);
      else c.max_pending = static_cast<int>(iv);
    } else if (key == "fps" || key == "tolerance_ms" || key == "loss_ms") {
      if (!parse_number(value, &dv) || !std::isfinite(dv) || dv < 0 || dv > 1e7)
        return bad("v4l2 " + key + "=" + value + " is not a number >= 0");
      if (key == "fps") c.fps = dv;
      else if (key == "tolerance_ms") c.pair_tolerance = std::chrono::microseconds(std::llround(dv * 1000.0));
      else c.loss_timeout = std::chrono::milliseconds(std::llround(dv));
    } else if (key == "timestamps") {
      if (value == "auto") c.timestamps = TimestampSource::kAuto;
      else if (value == "buffer") c.timestamps = TimestampSource::kBuffer;
      else if (value == "dequeue") c.timestamps = TimestampSource::kDequeue;
      else return bad("v4l2 timestamps=" + value + " is not auto, buffer or dequeue");
    } else {
      return bad("v4l2 key '" + key +
                 "' is unknown (known: format, width, height, fps, buffers, tolerance_ms, pending, loss_ms, timestamps)");
    }
  }
  if (devices.empty()) return bad("v4l2 argument '" + argument + "' names no device (expected e.g. /dev/video0)");
  if (devices.size() > 2)
    return bad("v4l2 argument '" + argument + "' names " + std::to_string(devices.size()) +
               " devices (one side-by-side node or a left and a right node)");
  c.left_device = devices[0];
  c.right_device = devices.size() == 2 ? devices[1] : std::string();
  Status s = validate(c);
  if (!s.is_ok()) return s;
  *config = c;
  return Status::ok();
}

std::string describe(const V4l2Config& c) {
  const std::string fmt = fourcc_to_string(fourcc_of(c.format));
  std::string s = "v4l2 ";
  if (c.side_by_side())
    s += c.left_device + " side by side, " + std::to_string(2 * c.width) + "x" + std::to_string(c.height) + " " + fmt;
  else
    s += c.left_device + " + " + c.right_device + ", 2 x " + std::to_string(c.width) + "x" + std::to_string(c.height) +
         " " + fmt;
  if (c.fps > 0) s += " @ " + num(c.fps) + " fps";
  return s;
}

}  // namespace depthcue::capture::v4l2
