#include "depthcue/capture/aravis/config.h"

#include <cmath>
#include <cstdio>
#include <vector>

#include "depthcue/parse_number.h"

namespace depthcue::capture {
namespace {

std::string num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

Status range_int(const char* field, long long v, long long lo, long long hi) {
  if (v < lo || v > hi)
    return {StatusCode::kInvalidArgument, std::string("aravis.") + field + " = " + std::to_string(v) +
                                              " is out of range [" + std::to_string(lo) + ", " +
                                              std::to_string(hi) + "]"};
  return Status::ok();
}

Status range_double(const char* field, double v, double lo, double hi) {
  if (!std::isfinite(v) || v < lo || v > hi)
    return {StatusCode::kInvalidArgument,
            std::string("aravis.") + field + " = " + num(v) + " is out of range [" + num(lo) + ", " + num(hi) + "]"};
  return Status::ok();
}

}  // namespace

const char* to_string(AravisPixelFormat f) {
  switch (f) {
    case AravisPixelFormat::kCurrent: return "current";
    case AravisPixelFormat::kMono8: return "mono8";
    case AravisPixelFormat::kRgb8: return "rgb8";
    case AravisPixelFormat::kBayerRg8: return "bayer_rg8";
    case AravisPixelFormat::kBayerGr8: return "bayer_gr8";
    case AravisPixelFormat::kBayerGb8: return "bayer_gb8";
    case AravisPixelFormat::kBayerBg8: return "bayer_bg8";
  }
  return "?";
}

const char* to_string(AravisTrigger t) {
  switch (t) {
    case AravisTrigger::kAuto: return "auto";
    case AravisTrigger::kFreeRun: return "free";
    case AravisTrigger::kSoftware: return "software";
  }
  return "?";
}

const char* to_string(AravisPacketResend r) {
  switch (r) {
    case AravisPacketResend::kAuto: return "auto";
    case AravisPacketResend::kAlways: return "always";
    case AravisPacketResend::kNever: return "never";
  }
  return "?";
}

const char* to_string(AravisPacketSocket s) {
  switch (s) {
    case AravisPacketSocket::kAuto: return "auto";
    case AravisPacketSocket::kEnabled: return "on";
    case AravisPacketSocket::kDisabled: return "off";
  }
  return "?";
}

const char* to_string(AravisLayout l) { return l == AravisLayout::kPair ? "pair" : "side-by-side"; }

std::string describe(const AravisConfig& c) {
  std::string d = c.layout == AravisLayout::kPair ? "aravis pair " + c.left + " + " + c.right
                                                  : "aravis side-by-side " + c.camera;
  d += ", ";
  d += c.width_px > 0 && c.height_px > 0
           ? std::to_string(c.width_px) + "x" + std::to_string(c.height_px) + " per view"
           : std::string("the camera's size");
  d += std::string(", ") + to_string(c.pixel_format) + ", ";
  d += c.frame_rate_hz > 0 ? num(c.frame_rate_hz) + " fps" : std::string("the camera's frame rate");
  d += std::string(", ") + to_string(c.trigger) + " trigger";
  return d;
}

Status validate(const AravisConfig& c) {
  if (c.layout == AravisLayout::kSideBySide) {
    if (c.camera.empty())
      return {StatusCode::kInvalidArgument, "aravis.camera is empty (side by side needs camera=ID)"};
    if (!c.left.empty() || !c.right.empty())
      return {StatusCode::kInvalidArgument, "aravis.left/right are set for a side-by-side camera (use camera= or left= and right=)"};
  } else if (c.layout == AravisLayout::kPair) {
    if (c.left.empty() || c.right.empty())
      return {StatusCode::kInvalidArgument, std::string("aravis.") + (c.left.empty() ? "left" : "right") +
                                                " is empty (a pair needs left=ID and right=ID)"};
    if (!c.camera.empty())
      return {StatusCode::kInvalidArgument, "aravis.camera is set for a pair (use camera= or left= and right=)"};
    if (c.left == c.right)
      return {StatusCode::kInvalidArgument, "aravis.left and aravis.right name the same camera '" + c.left + "'"};
  } else {
    return {StatusCode::kInvalidArgument, "aravis.layout is not side-by-side or pair"};
  }
  const int f = static_cast<int>(c.pixel_format);
  if (f < 0 || f > static_cast<int>(AravisPixelFormat::kBayerBg8))
    return {StatusCode::kInvalidArgument, "aravis.pixel_format = " + std::to_string(f) + " is not a pixel format"};
  Status st;
  if (!(st = range_int("width_px", c.width_px, 0, 8192))) return st;
  if (!(st = range_int("height_px", c.height_px, 0, 8192))) return st;
  if (c.layout == AravisLayout::kSideBySide && c.width_px > 4096)
    return {StatusCode::kInvalidArgument, "aravis.width_px = " + std::to_string(c.width_px) +
                                              " is out of range [0, 4096] for a side-by-side camera (two views per frame)"};
  const bool bayer = c.pixel_format >= AravisPixelFormat::kBayerRg8;
  if (bayer && c.width_px % 2 != 0)
    return {StatusCode::kInvalidArgument,
            "aravis.width_px = " + std::to_string(c.width_px) + " must be even for a Bayer format"};
  if (!(st = range_double("frame_rate_hz", c.frame_rate_hz, 0, 1000))) return st;
  if (!(st = range_double("exposure_us", c.exposure_us, 0, 1e7))) return st;
  if (!(st = range_double("gain", c.gain, -1, 1000))) return st;
  if (!(st = range_int("packet_size_bytes", c.packet_size_bytes, 220, 16404))) return st;
  if (!(st = range_int("socket_buffer_bytes", c.socket_buffer_bytes, 0, 1 << 30))) return st;
  if (!(st = range_int("pair_tolerance_us", c.pair_tolerance_us, 1, 1000000))) return st;
  if (c.layout == AravisLayout::kPair && c.frame_rate_hz > 0 && 2.0 * c.pair_tolerance_us >= 1e6 / c.frame_rate_hz)
    return {StatusCode::kInvalidArgument, "aravis.pair_tolerance_us = " + std::to_string(c.pair_tolerance_us) +
                                              " is not below half the frame period (" + num(1e6 / c.frame_rate_hz) +
                                              " us at " + num(c.frame_rate_hz) + " fps)"};
  if (!(st = range_int("buffers", c.buffers, 3, 64))) return st;
  if (!(st = range_int("loss_timeout_ms", c.loss_timeout_ms, 0, 600000))) return st;
  if (!(st = range_int("reconnect_interval_ms", c.reconnect_interval_ms, 50, 60000))) return st;
  if (!(st = range_int("privilege_wait_ms", c.privilege_wait_ms, 0, 120000))) return st;
  for (int v : {static_cast<int>(c.trigger), static_cast<int>(c.packet_resend), static_cast<int>(c.packet_socket)})
    if (v < 0 || v > 2) return {StatusCode::kInvalidArgument, "aravis: an enum setting is out of range"};
  return Status::ok();
}

Status parse_aravis_config(const std::string& text, AravisConfig* out) {
  return parse_aravis_config(text, AravisConfig{}, out);
}

Status parse_aravis_config(const std::string& text, const AravisConfig& defaults, AravisConfig* out) {
  AravisConfig c = defaults;
  c.camera.clear();
  c.left.clear();
  c.right.clear();
  if (text.empty())
    return {StatusCode::kInvalidArgument, "aravis: no camera given (expected camera=ID or left=ID,right=ID)"};
  std::vector<std::string> items;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t comma = text.find(',', start);
    if (comma == std::string::npos) comma = text.size();
    items.push_back(text.substr(start, comma - start));
    start = comma + 1;
  }
  bool have_camera = false, have_pair = false;
  for (const auto& item : items) {
    const auto eq = item.find('=');
    if (item.empty() || eq == std::string::npos || eq == 0)
      return {StatusCode::kInvalidArgument, "aravis: '" + item + "' is not key=value"};
    const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
    long long n = 0;
    double d = 0;
    auto bad = [&](const char* what) {
      return Status{StatusCode::kInvalidArgument, "aravis: " + key + "='" + value + "' is not " + what};
    };
    if (key == "camera") {
      c.camera = value;
      have_camera = true;
    } else if (key == "left") {
      c.left = value;
      have_pair = true;
    } else if (key == "right") {
      c.right = value;
      have_pair = true;
    } else if (key == "format") {
      bool found = false;
      for (auto f : {AravisPixelFormat::kCurrent, AravisPixelFormat::kMono8, AravisPixelFormat::kRgb8,
                     AravisPixelFormat::kBayerRg8, AravisPixelFormat::kBayerGr8, AravisPixelFormat::kBayerGb8,
                     AravisPixelFormat::kBayerBg8})
        if (value == to_string(f)) {
          c.pixel_format = f;
          found = true;
        }
      if (!found) return bad("one of mono8, rgb8, bayer_rg8, bayer_gr8, bayer_gb8, bayer_bg8, current");
    } else if (key == "width" || key == "height" || key == "packet_size" || key == "socket_buffer" ||
               key == "tolerance_us" || key == "buffers" || key == "loss_timeout_ms" || key == "reconnect_ms" ||
               key == "privilege_wait_ms") {
      if (!parse_integer(value, &n) || n < -(1LL << 31) || n > (1LL << 31) - 1) return bad("an integer");
      const int v = static_cast<int>(n);
      if (key == "width") c.width_px = v;
      else if (key == "height") c.height_px = v;
      else if (key == "packet_size") c.packet_size_bytes = v;
      else if (key == "socket_buffer") c.socket_buffer_bytes = v;
      else if (key == "tolerance_us") c.pair_tolerance_us = v;
      else if (key == "buffers") c.buffers = v;
      else if (key == "loss_timeout_ms") c.loss_timeout_ms = v;
      else if (key == "reconnect_ms") c.reconnect_interval_ms = v;
      else c.privilege_wait_ms = v;
    } else if (key == "fps" || key == "exposure_us" || key == "gain") {
      if (!parse_number(value, &d) || !std::isfinite(d)) return bad("a number");
      if (key == "fps") c.frame_rate_hz = d;
      else if (key == "exposure_us") c.exposure_us = d;
      else c.gain = d;
    } else if (key == "packet_socket") {
      if (value == "auto") c.packet_socket = AravisPacketSocket::kAuto;
      else if (value == "on") c.packet_socket = AravisPacketSocket::kEnabled;
      else if (value == "off") c.packet_socket = AravisPacketSocket::kDisabled;
      else return bad("auto, on or off");
    } else if (key == "resend") {
      if (value == "auto") c.packet_resend = AravisPacketResend::kAuto;
      else if (value == "always") c.packet_resend = AravisPacketResend::kAlways;
      else if (value == "never") c.packet_resend = AravisPacketResend::kNever;
      else return bad("auto, always or never");
    } else if (key == "trigger") {
      if (value == "auto") c.trigger = AravisTrigger::kAuto;
      else if (value == "free") c.trigger = AravisTrigger::kFreeRun;
      else if (value == "software") c.trigger = AravisTrigger::kSoftware;
      else return bad("auto, free or software");
    } else if (key == "reconnect") {
      if (value == "on") c.reconnect = true;
      else if (value == "off") c.reconnect = false;
      else return bad("on or off");
    } else {
      return {StatusCode::kInvalidArgument,
              "aravis: unknown key '" + key +
                  "' (known: camera, left, right, format, width, height, fps, exposure_us, gain, packet_size, "
                  "packet_socket, socket_buffer, resend, trigger, tolerance_us, buffers, loss_timeout_ms, "
                  "reconnect_ms, privilege_wait_ms, reconnect)"};
    }
  }
  if (have_camera && have_pair)
    return {StatusCode::kInvalidArgument, "aravis: give camera= (side by side) or left= and right= (a pair), not both"};
  if (!have_camera && !have_pair)
    return {StatusCode::kInvalidArgument, "aravis: no camera given (expected camera=ID or left=ID,right=ID)"};
  c.layout = have_pair ? AravisLayout::kPair : AravisLayout::kSideBySide;
  Status st = validate(c);
  if (!st) return st;
  *out = c;
  return Status::ok();
}

}  // namespace depthcue::capture
