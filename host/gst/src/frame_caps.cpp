#include "frame_caps.h"

#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

namespace depthcue::gst {

namespace {

void set_rate(GstCaps* caps, double fps) {
  gint n = 0, d = 1;
  if (fps > 0 && std::isfinite(fps)) gst_util_double_to_fraction(fps, &n, &d);
  gst_caps_set_simple(caps, "framerate", GST_TYPE_FRACTION, n, d, nullptr);
}

// The raw GStreamer format of a raw frame of this pixel format.
GstVideoFormat raw_format(protocol::PixelFormat f) {
  switch (f) {
    case protocol::PixelFormat::kRgb8: return GST_VIDEO_FORMAT_RGB;
    case protocol::PixelFormat::kGray8: return GST_VIDEO_FORMAT_GRAY8;
    case protocol::PixelFormat::kDisparityF32: return GST_VIDEO_FORMAT_GRAY16_LE;
  }
  return GST_VIDEO_FORMAT_UNKNOWN;
}

void free_payload(gpointer p) { delete static_cast<std::vector<std::uint8_t>*>(p); }

// Hands the payload's bytes to a read-only buffer that frees them with itself.
GstBuffer* wrap_payload(std::vector<std::uint8_t>* payload) {
  auto* owned = new std::vector<std::uint8_t>(std::move(*payload));
  payload->clear();
  return gst_buffer_new_wrapped_full(GST_MEMORY_FLAG_READONLY, owned->data(), owned->size(), 0, owned->size(), owned,
                                     free_payload);
}

}  // namespace

bool is_h264(protocol::Codec c) { return c == protocol::Codec::kH264; }

GstCaps* caps_for_choice(protocol::StreamKind stream, protocol::Codec codec, int width, int height, double fps) {
  GstCaps* caps = nullptr;
  if (codec == protocol::Codec::kJpeg) {
    caps = gst_caps_new_empty_simple("image/jpeg");
  } else if (is_h264(codec)) {
    caps = gst_caps_new_simple("video/x-h264", "stream-format", G_TYPE_STRING, "byte-stream", "alignment",
                               G_TYPE_STRING, "au", nullptr);
  } else if (stream == protocol::StreamKind::kDisparity) {
    caps = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING, "GRAY16_LE", nullptr);
  } else {
    // The enhanced and raw-left pictures are RGB on every device so far; GRAY8 is
    // in the template for a monochrome camera's raw picture.
    caps = gst_caps_from_string("video/x-raw, format = (string) { RGB, GRAY8 }");
  }
  if (width > 0 && height > 0)
    gst_caps_set_simple(caps, "width", G_TYPE_INT, width, "height", G_TYPE_INT, height, nullptr);
  if (fps > 0) set_rate(caps, fps);
  return caps;
}

GstCaps* caps_for_frame(const protocol::FrameMeta& meta, double fps, Status* status) {
  GstCaps* caps = nullptr;
  if (meta.codec == protocol::Codec::kJpeg) {
    caps = gst_caps_new_empty_simple("image/jpeg");
  } else if (is_h264(meta.codec)) {
    caps = gst_caps_new_simple("video/x-h264", "stream-format", G_TYPE_STRING, "byte-stream", "alignment",
                               G_TYPE_STRING, "au", nullptr);
  } else if (meta.codec == protocol::Codec::kRaw && raw_format(meta.pixel_format) != GST_VIDEO_FORMAT_UNKNOWN) {
    caps = gst_caps_new_simple("video/x-raw", "format", G_TYPE_STRING,
                               gst_video_format_to_string(raw_format(meta.pixel_format)), nullptr);
  } else {
    if (status)
      *status = {StatusCode::kBadFormat, std::string("a frame of codec ") + protocol::to_string(meta.codec) +
                                             " and pixel format " + protocol::to_string(meta.pixel_format) +
                                             " has no GStreamer caps here"};
    return nullptr;
  }
  gst_caps_set_simple(caps, "width", G_TYPE_INT, meta.width_px, "height", G_TYPE_INT, meta.height_px,
                      "pixel-aspect-ratio", GST_TYPE_FRACTION, 1, 1, nullptr);
  set_rate(caps, fps);
  return caps;
}

std::uint16_t disparity_to_gray16(float d) {
  if (!(d >= 0) || !std::isfinite(d)) return 0;  // NaN and < 0: missing
  const float v = std::round(d * 16.0f);
  if (v < 1) return 1;  // measured, but below 1/32 px: not "missing"
  if (v > 65535) return 65535;
  return static_cast<std::uint16_t>(v);
}

GstBuffer* frame_to_buffer(host::Frame* frame, const GstVideoInfo* info, Status* status) {
  const protocol::FrameMeta& m = frame->meta;
  if (m.codec != protocol::Codec::kRaw) {
    if (frame->payload.empty()) {
      if (status) *status = {StatusCode::kBadFormat, std::string(protocol::to_string(m.codec)) + " frame with no bytes"};
      return nullptr;
    }
    return wrap_payload(&frame->payload);
  }
  const std::size_t bpp = static_cast<std::size_t>(protocol::bytes_per_pixel(m.pixel_format));
  const std::size_t row = static_cast<std::size_t>(m.width_px) * bpp;
  const std::size_t stride = m.row_stride_bytes ? m.row_stride_bytes : row;
  const std::size_t h = static_cast<std::size_t>(m.height_px);
  if (!info || GST_VIDEO_INFO_WIDTH(info) != m.width_px || GST_VIDEO_INFO_HEIGHT(info) != m.height_px ||
      GST_VIDEO_INFO_FORMAT(info) != raw_format(m.pixel_format)) {
    if (status) *status = {StatusCode::kInternal, "the frame does not match the negotiated caps"};
    return nullptr;
  }
  if (bpp == 0 || stride < row || frame->payload.size() < stride * (h - 1) + row) {
    if (status)
      *status = {StatusCode::kBadFormat, "raw frame payload of " + std::to_string(frame->payload.size()) +
                                             " bytes is shorter than its header's " + std::to_string(m.width_px) +
                                             "x" + std::to_string(m.height_px) + " pixels"};
    return nullptr;
  }
  const std::size_t out_stride = static_cast<std::size_t>(GST_VIDEO_INFO_PLANE_STRIDE(info, 0));
  if (m.pixel_format != protocol::PixelFormat::kDisparityF32 && stride == out_stride &&
      frame->payload.size() == GST_VIDEO_INFO_SIZE(info))
    return wrap_payload(&frame->payload);

  GstBuffer* buf = gst_buffer_new_allocate(nullptr, GST_VIDEO_INFO_SIZE(info), nullptr);
  GstMapInfo map;
  if (!gst_buffer_map(buf, &map, GST_MAP_WRITE)) {
    gst_buffer_unref(buf);
    if (status) *status = {StatusCode::kInternal, "could not map a new buffer"};
    return nullptr;
  }
  std::memset(map.data, 0, map.size);
  for (std::size_t y = 0; y < h; ++y) {
    const std::uint8_t* src = frame->payload.data() + y * stride;
    std::uint8_t* dst = map.data + y * out_stride;
    if (m.pixel_format == protocol::PixelFormat::kDisparityF32) {
      for (int x = 0; x < m.width_px; ++x) {
        float d;
        std::memcpy(&d, src + 4 * static_cast<std::size_t>(x), 4);
        const std::uint16_t v = disparity_to_gray16(d);
        dst[2 * x] = static_cast<std::uint8_t>(v & 0xff);  // little-endian whatever the host
        dst[2 * x + 1] = static_cast<std::uint8_t>(v >> 8);
      }
    } else {
      std::memcpy(dst, src, row);
    }
  }
  gst_buffer_unmap(buf, &map);
  return buf;
}

}  // namespace depthcue::gst
