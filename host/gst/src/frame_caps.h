// depthcuesrc: GStreamer caps and buffers for the host SDK's frames.
//
//   codec jpeg                 image/jpeg (one JPEG file per buffer)
//   codec raw, RGB8            video/x-raw, format=RGB
//   codec raw, GRAY8           video/x-raw, format=GRAY8
//   codec raw, disparity       video/x-raw, format=GRAY16_LE: the disparity in
//                              1/16 px (value = round(16 * d), at least 1 for a
//                              measured disparity), 0 = missing (no match)
//   codec h264                 video/x-h264, stream-format=byte-stream,
//                              alignment=au (one Annex-B access unit per buffer)
// Every caps has the frame's width and height, pixel-aspect-ratio 1/1 and the
// stream's nominal frame rate (0/1 when unknown).
//
// Thread-safety: pure functions.
#pragma once

#include <gst/gst.h>
#include <gst/video/video.h>

#include <cstdint>
#include <string>

#include "depthcue/host/device.h"
#include "depthcue/protocol/types.h"
#include "depthcue/status.h"

namespace depthcue::gst {

/// Every format the element can produce (its pad template).
#define DEPTHCUE_GST_SRC_CAPS                                                                      \
  "image/jpeg, width = (int) [ 1, 8192 ], height = (int) [ 1, 8192 ], framerate = (fraction) [ 0/1, MAX ]; " \
  "video/x-raw, format = (string) { RGB, GRAY8, GRAY16_LE }, width = (int) [ 1, 8192 ], "        \
  "height = (int) [ 1, 8192 ], framerate = (fraction) [ 0/1, MAX ]; "                             \
  "video/x-h264, stream-format = (string) byte-stream, alignment = (string) au, "                  \
  "width = (int) [ 1, 8192 ], height = (int) [ 1, 8192 ], framerate = (fraction) [ 0/1, MAX ]"

bool is_h264(protocol::Codec c);

/// The caps of a stream/codec choice before any frame came: the media type (and
/// the raw format), with the size when known (> 0) and the frame rate when
/// known (> 0). Caller owns the result.
GstCaps* caps_for_choice(protocol::StreamKind stream, protocol::Codec codec, int width, int height, double fps);

/// The fixed caps of frames like `meta` at `fps` (<= 0: 0/1). Null with
/// *status (kBadFormat naming the format) for a frame no caps describe.
GstCaps* caps_for_frame(const protocol::FrameMeta& meta, double fps, Status* status);

/// One disparity (px; < 0 or not finite: missing) as GRAY16_LE: 1/16 px, 0 = missing.
std::uint16_t disparity_to_gray16(float d);

/// The frame's bytes as a buffer laid out as `info` says (for raw frames; null
/// for the compressed ones). JPEG and H.264 payloads, and raw rows that already
/// have GStreamer's stride, are handed over without a copy (the buffer takes
/// the payload out of `frame`); other raw rows are copied, and the disparity is
/// converted. Null with *status (kBadFormat) if the payload is shorter than
/// its header says.
GstBuffer* frame_to_buffer(host::Frame* frame, const GstVideoInfo* info, Status* status);

}  // namespace depthcue::gst
