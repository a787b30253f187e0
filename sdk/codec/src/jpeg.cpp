// depthcue: JPEG encode/decode through libjpeg-turbo's TurboJPEG API (2.x).
#include "depthcue/codec/jpeg.h"

#include <turbojpeg.h>

#include <climits>
#include <string>

namespace depthcue::codec {
namespace {

tjhandle as_tj(void* h) { return static_cast<tjhandle>(h); }

std::string tj_error(void* handle) {
  // tjGetErrorStr2 accepts a null handle (then it reports the last init error).
  const char* msg = tjGetErrorStr2(as_tj(handle));
  return msg != nullptr ? std::string(msg) : std::string("unknown TurboJPEG error");
}

int to_tj(ChromaSubsampling s) {
  switch (s) {
    case ChromaSubsampling::k420: return TJSAMP_420;
    case ChromaSubsampling::k422: return TJSAMP_422;
    case ChromaSubsampling::k444: return TJSAMP_444;
  }
  return -1;
}

}  // namespace

// ---------------------------------------------------------------------------
// Encoder
// ---------------------------------------------------------------------------
JpegEncoder::JpegEncoder() : handle_(tjInitCompress()) {}

JpegEncoder::~JpegEncoder() {
  if (scratch_ != nullptr) tjFree(scratch_);
  if (handle_ != nullptr) tjDestroy(as_tj(handle_));
}

Status JpegEncoder::encode(ImageView<const std::uint8_t> image, int quality,
                           std::vector<std::uint8_t>& out, ChromaSubsampling subsampling) {
  out.clear();
  if (handle_ == nullptr)
    return {StatusCode::kInternal, "TurboJPEG compressor could not be initialised: " + tj_error(nullptr)};
  if (image.empty())
    return {StatusCode::kInvalidArgument, "image is empty (" + std::to_string(image.width) + "x" +
                                              std::to_string(image.height) + ")"};
  if (image.channels != 1 && image.channels != 3)
    return {StatusCode::kInvalidArgument,
            "image.channels = " + std::to_string(image.channels) + " must be 1 (grey) or 3 (RGB)"};
  if (quality < 1 || quality > 100)
    return {StatusCode::kInvalidArgument, "quality = " + std::to_string(quality) + " is out of range [1, 100]"};
  const int samp = image.channels == 1 ? TJSAMP_GRAY : to_tj(subsampling);
  if (samp < 0) return {StatusCode::kInvalidArgument, "subsampling is not a ChromaSubsampling value"};
  if (image.width > 65535 || image.height > 65535)
    return {StatusCode::kInvalidArgument, "image is " + std::to_string(image.width) + "x" +
                                              std::to_string(image.height) +
                                              ", above JPEG's 65535 x 65535 limit"};
  if (image.stride < static_cast<std::ptrdiff_t>(image.width) * image.channels || image.stride > INT_MAX)
    return {StatusCode::kInvalidArgument, "image.stride = " + std::to_string(image.stride) +
                                              " is smaller than width * channels or too large"};

  // Worst-case size for this geometry; with TJFLAG_NOREALLOC TurboJPEG never
  // reallocates, so the scratch buffer is allocated once per (larger) size.
  const unsigned long need = tjBufSize(image.width, image.height, samp);
  if (need == static_cast<unsigned long>(-1))
    return {StatusCode::kInternal, "tjBufSize failed: " + tj_error(nullptr)};
  if (need > scratch_size_) {
    if (need > static_cast<unsigned long>(INT_MAX))
      return {StatusCode::kInvalidArgument, "image is too large to encode"};
    if (scratch_ != nullptr) tjFree(scratch_);
    scratch_ = tjAlloc(static_cast<int>(need));
    scratch_size_ = scratch_ != nullptr ? need : 0;
    if (scratch_ == nullptr) return {StatusCode::kInternal, "tjAlloc of the JPEG output buffer failed"};
  }
  unsigned char* dst = scratch_;
  unsigned long size = scratch_size_;
  const int rc = tjCompress2(as_tj(handle_), image.data, image.width, static_cast<int>(image.stride),
                             image.height, image.channels == 1 ? TJPF_GRAY : TJPF_RGB, &dst, &size,
                             samp, quality, TJFLAG_NOREALLOC);
  if (rc != 0) {
    const std::string why = tj_error(handle_);
    tjDestroy(as_tj(handle_));  // a fresh handle: never carry a failed state to the next frame
    handle_ = tjInitCompress();
    return {StatusCode::kInternal, "JPEG encode failed: " + why};
  }
  out.assign(dst, dst + size);  // reuses out's capacity
  return Status::ok();
}

// ---------------------------------------------------------------------------
// Decoder
// ---------------------------------------------------------------------------
JpegDecoder::JpegDecoder() : handle_(tjInitDecompress()) {}

JpegDecoder::~JpegDecoder() {
  if (handle_ != nullptr) tjDestroy(as_tj(handle_));
}

Status JpegDecoder::decode(const std::uint8_t* data, std::size_t size, int channels, ImageU8& out) {
  Status st = decode_impl(data, size, channels, out);
  if (!st.is_ok() && st.code() != StatusCode::kInvalidArgument && handle_ != nullptr) {
    // TurboJPEG 2.1 leaves a decompressor mid-header after a failed
    // tjDecompressHeader3 (it never aborts the libjpeg object), and every later
    // call then fails with the same error. A fresh handle after any failure keeps
    // one bad stream from poisoning the next good one.
    tjDestroy(as_tj(handle_));
    handle_ = tjInitDecompress();
  }
  return st;
}

Status JpegDecoder::decode_impl(const std::uint8_t* data, std::size_t size, int channels, ImageU8& out) {
  out.resize(0, 0, channels == 1 ? 1 : 3);
  if (handle_ == nullptr)
    return {StatusCode::kInternal, "TurboJPEG decompressor could not be initialised: " + tj_error(nullptr)};
  if (channels != 1 && channels != 3)
    return {StatusCode::kInvalidArgument,
            "channels = " + std::to_string(channels) + " must be 1 (grey) or 3 (RGB)"};
  if (data == nullptr || size == 0) return {StatusCode::kInvalidArgument, "data is empty"};
  if (size > static_cast<std::size_t>(ULONG_MAX))
    return {StatusCode::kInvalidArgument, "data is too large"};

  int width = 0, height = 0, subsamp = 0, colorspace = 0;
  if (tjDecompressHeader3(as_tj(handle_), data, static_cast<unsigned long>(size), &width, &height, &subsamp,
                          &colorspace) != 0)
    return {StatusCode::kBadFormat, "not a decodable JPEG stream (" + std::to_string(size) +
                                        " bytes): " + tj_error(handle_)};
  if (width <= 0 || height <= 0 ||
      static_cast<std::int64_t>(width) * static_cast<std::int64_t>(height) > kMaxDecodePixels)
    return {StatusCode::kBadFormat, "JPEG header declares " + std::to_string(width) + "x" +
                                        std::to_string(height) + ", outside (0, " +
                                        std::to_string(kMaxDecodePixels) + "] pixels"};

  out.resize(width, height, channels);
  if (out.stride() > INT_MAX) {
    out.resize(0, 0, channels);
    return {StatusCode::kBadFormat, "decoded image row is too large"};
  }
  // TJFLAG_STOPONWARNING: a truncated stream ("premature end of data") is a warning in
  // libjpeg; treat it as the error it is for us instead of returning grey rows.
  const int rc = tjDecompress2(as_tj(handle_), data, static_cast<unsigned long>(size), out.data(), width,
                               static_cast<int>(out.stride()), height,
                               channels == 1 ? TJPF_GRAY : TJPF_RGB, TJFLAG_STOPONWARNING);
  if (rc != 0) {
    const std::string why = tj_error(handle_);
    out.resize(0, 0, channels);
    return {StatusCode::kBadFormat, "corrupt or truncated JPEG stream (" + std::to_string(size) +
                                        " bytes): " + why};
  }
  return Status::ok();
}

}  // namespace depthcue::codec
