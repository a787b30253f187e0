// depthcue host SDK: writing a received frame to a file, by the file's extension.
//
//   .jpg/.jpeg  a JPEG frame's bytes as they came (no re-encoding); a raw RGB frame
//               is encoded (needs the SDK built with OpenCV)
//   .ppm        8-bit RGB (binary PPM); JPEG frames are decoded first
//   .png        8-bit RGB PNG (needs OpenCV)
//   .pfm        float disparity (px, little-endian PFM; missing = -1), raw disparity frames only
// Writes are all or nothing (a temporary file renamed into place). Errors name the file.
//
// Thread-safety: reentrant.
#pragma once

#include <string>

#include "depthcue/host/device.h"
#include "depthcue/status.h"

namespace depthcue::host {

/// Checks that `path`'s extension is one of the above and fits `stream`.
/// *codec receives what to ask the device for (JPEG for .jpg when the device
/// offers it, else raw).
DEPTHCUE_HOST_API Status choose_frame_format(const std::string& path, protocol::StreamKind stream,
                           const protocol::Capabilities& device, protocol::Codec* codec);
DEPTHCUE_HOST_API Status write_frame(const Frame& frame, const std::string& path);
/// Two RGB images side by side (before | after), written like write_frame.
DEPTHCUE_HOST_API Status write_side_by_side(const ImageU8& left, const ImageU8& right, const std::string& path);

}  // namespace depthcue::host
