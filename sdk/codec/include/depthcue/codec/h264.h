// depthcue: H.264 low-latency encode (x264) and decode (libavcodec), and the
// Annex-B byte stream between them (docs/PROTOCOL.md, "H.264").
//
// The encoder makes a stream for live display: preset ultrafast, tune
// zerolatency (no lookahead, no frame delay: each encode() returns the access
// unit of the frame it was given), no B-frames, one IDR frame at the start and
// then periodic intra refresh (a column of intra macroblocks sweeps the picture
// every `refresh_frames`) instead of large IDR frames that would burst the link;
// the SPS and PPS are repeated at every refresh start (a "keyframe", with a
// recovery-point SEI), so a decoder can join the stream at any keyframe. The
// bitrate is capped by a VBV of `vbv_buffer_kbit`. Input is 8-bit RGB; the
// encoder converts it to BT.601 limited-range 4:2:0 (libyuv), which the SPS
// states (VUI).
//
// The decoder takes access units (or any Annex-B bytes) in stream order and
// returns pictures as 8-bit RGB. It shows a picture only once it is clean: after
// the IDR frame, or, joining mid-stream, once the refresh that began at a
// keyframe has swept the picture (libavcodec's recovery-point handling); before
// that decode() returns OK with no picture.
//
// Thread-safety: an H264Encoder or H264Decoder is thread-bound (one per thread,
// or guarded by the caller).
//
// Errors: Status; nothing throws. kInvalidArgument names the setting
// ("h264.bitrate_kbps = 50 is out of range [100, 100000]") or the argument;
// kBadFormat is a stream the decoder cannot parse; kInternal a library failure.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "depthcue/codec/annex_b.h"
#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::codec {

struct H264EncoderSettings {
  int width = 0;   ///< px, even, [16, 8192]
  int height = 0;  ///< px, even, [16, 8192]
  /// The frame rate the rate control plans for, frames/s, [1, 240]; the stream's
  /// timing comes from encode()'s timestamps.
  int fps = 30;
  int bitrate_kbps = 20000;     ///< the cap (ABR target and VBV max rate), kbit/s, [100, 100000]
  int vbv_buffer_kbit = 1333;   ///< VBV buffer, kbit, [10, 100000]
  int refresh_frames = 7;       ///< intra-refresh period, frames, [2, 300]
  /// x264's worker threads (slice threads: no added latency), [0, 16]; 0 = one
  /// per core.
  int threads = 0;
  /// Checks every field; the message names it ("h264.width = 15 ...").
  Status validate() const;
};

/// One encoded frame.
struct H264AccessUnit {
  std::vector<std::uint8_t> bytes;  ///< Annex-B, reused across calls
  bool keyframe = false;            ///< an IDR or a refresh start (SPS and PPS included)
  bool idr = false;
  std::int64_t pts = 0;
};

class H264Encoder {
 public:
  /// Opens x264 with `settings` (validated first); null with *status on failure.
  static std::unique_ptr<H264Encoder> create(const H264EncoderSettings& settings, Status* status);
  ~H264Encoder();
  H264Encoder(const H264Encoder&) = delete;
  H264Encoder& operator=(const H264Encoder&) = delete;

  const H264EncoderSettings& settings() const { return settings_; }
  /// Encodes one 8-bit RGB frame of the configured size (any row stride);
  /// `pts_us`, microseconds, must rise from call to call. `out` receives the
  /// frame's access unit: zerolatency never holds a frame back, so every call
  /// returns one. No allocation once `out`'s capacity suffices.
  Status encode(ImageView<const std::uint8_t> rgb, std::int64_t pts_us, H264AccessUnit* out);
  /// Frames encoded so far.
  std::int64_t frames() const { return frames_; }

 private:
  struct Impl;
  H264Encoder(const H264EncoderSettings& s, std::unique_ptr<Impl> impl);
  H264EncoderSettings settings_;
  std::unique_ptr<Impl> impl_;
  std::int64_t frames_ = 0;
  std::int64_t last_pts_ = 0;
};

/// The largest picture the decoder accepts (an SPS that declares more is kBadFormat).
inline constexpr std::int64_t kMaxH264DecodePixels = std::int64_t{8192} * 8192;

class H264Decoder {
 public:
  /// Opens libavcodec's H.264 decoder; null with *status on failure.
  static std::unique_ptr<H264Decoder> create(Status* status);
  ~H264Decoder();
  H264Decoder(const H264Decoder&) = delete;
  H264Decoder& operator=(const H264Decoder&) = delete;

  /// Feeds Annex-B bytes (one access unit, as each frame carries) and takes the
  /// picture they complete, if any: *got_picture says whether `rgb` was written
  /// (8-bit RGB, resized to the stream's size). Before the first clean picture
  /// (no SPS yet, or a refresh still sweeping) it is OK without a picture.
  /// kBadFormat: bytes that do not decode (the decoder stays usable; the next
  /// keyframe repairs the picture).
  Status decode(const std::uint8_t* data, std::size_t size, ImageU8* rgb, bool* got_picture);
  /// Forgets the stream (a new subscription, a seek): the next picture needs a keyframe.
  void reset();
  /// Pictures returned so far.
  std::int64_t pictures() const { return pictures_; }

 private:
  struct Impl;
  explicit H264Decoder(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  std::int64_t pictures_ = 0;
};

}  // namespace depthcue::codec
