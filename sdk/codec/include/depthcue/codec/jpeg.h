// depthcue: JPEG encode/decode through libjpeg-turbo (TurboJPEG API).
//
// CONTRACT (written by the lead; the codec component implements it).
//
// Thread-safety: a JpegEncoder / JpegDecoder is thread-bound (it holds a TurboJPEG
// handle); use one per thread.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::codec {

class JpegEncoder {
 public:
  JpegEncoder();
  ~JpegEncoder();
  JpegEncoder(const JpegEncoder&) = delete;
  JpegEncoder& operator=(const JpegEncoder&) = delete;
  /// Encodes 8-bit RGB (3 channels) or grey (1 channel). quality [1, 100].
  /// `out` is resized to the encoded size and reused across calls.
  Status encode(ImageView<const std::uint8_t> image, int quality, std::vector<std::uint8_t>& out);

 private:
  void* handle_ = nullptr;
};

class JpegDecoder {
 public:
  JpegDecoder();
  ~JpegDecoder();
  JpegDecoder(const JpegDecoder&) = delete;
  JpegDecoder& operator=(const JpegDecoder&) = delete;
  /// Decodes to 8-bit RGB (channels = 3) or grey (channels = 1); `out` is resized.
  /// A corrupt or truncated stream is kBadFormat.
  Status decode(const std::uint8_t* data, std::size_t size, int channels, ImageU8& out);

 private:
  void* handle_ = nullptr;
};

}  // namespace depthcue::codec
