// depthcue: JPEG encode/decode through libjpeg-turbo (TurboJPEG API).
//
// CONTRACT (written by the lead; the codec component implements it).
//
// Thread-safety: a JpegEncoder / JpegDecoder is thread-bound (it holds a TurboJPEG
// handle); use one per thread.
//
// Errors: every call returns a Status; nothing throws. kInvalidArgument names the bad
// argument (image.channels, quality, channels, data); kBadFormat is a JPEG stream that
// cannot be decoded completely (corrupt, truncated, not a JPEG, or a header that
// declares more than kMaxDecodePixels); kInternal is a TurboJPEG failure on valid input
// (e.g. the library could not be initialised).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::codec {

/// Chroma subsampling of an encoded RGB image (grey images have no chroma).
enum class ChromaSubsampling {
  k420 = 0,  ///< half resolution chroma in x and y (the default: smallest streams)
  k422 = 1,  ///< half resolution chroma in x
  k444 = 2,  ///< full resolution chroma
};

/// The largest image (width x height) a decoder accepts; a header that declares more
/// is kBadFormat (a hostile 65535 x 65535 header must not allocate 12 GB).
inline constexpr std::int64_t kMaxDecodePixels = std::int64_t{1} << 26;  // 64 MPix

class JpegEncoder {
 public:
  JpegEncoder();
  ~JpegEncoder();
  JpegEncoder(const JpegEncoder&) = delete;
  JpegEncoder& operator=(const JpegEncoder&) = delete;
  /// Encodes 8-bit RGB (3 channels) or grey (1 channel). quality [1, 100].
  /// `out` is resized to the encoded size and reused across calls (no allocation once
  /// its capacity suffices; the encoder keeps one worst-case scratch buffer per size).
  /// Any row stride is accepted. On error `out` is left empty.
  Status encode(ImageView<const std::uint8_t> image, int quality, std::vector<std::uint8_t>& out,
                ChromaSubsampling subsampling = ChromaSubsampling::k420);

 private:
  void* handle_ = nullptr;
  unsigned char* scratch_ = nullptr;  ///< tjAlloc'd worst-case output buffer
  unsigned long scratch_size_ = 0;
};

class JpegDecoder {
 public:
  JpegDecoder();
  ~JpegDecoder();
  JpegDecoder(const JpegDecoder&) = delete;
  JpegDecoder& operator=(const JpegDecoder&) = delete;
  /// Decodes to 8-bit RGB (channels = 3) or grey (channels = 1); `out` is resized
  /// (reallocating only when it grows). A colour stream may be decoded to grey and a
  /// grey stream to RGB. A corrupt or truncated stream is kBadFormat; on any error
  /// `out` is left empty (0 x 0), never half decoded.
  Status decode(const std::uint8_t* data, std::size_t size, int channels, ImageU8& out);

 private:
  Status decode_impl(const std::uint8_t* data, std::size_t size, int channels, ImageU8& out);
  void* handle_ = nullptr;
};

}  // namespace depthcue::codec
