// depthcue host SDK: the pictures of a subscription's frames, whatever their
// codec (docs/SDK.md, "H.264").
//
//   depthcue::protocol::SubscribeOptions o;
//   o.codec = depthcue::protocol::Codec::kH264;   // o.h264_bitrate_kbps = 8000; ...
//   auto sub = dev->subscribe(o, &st);
//   depthcue::host::FrameDecoder decoder;
//   depthcue::host::Frame f;
//   depthcue::ImageU8 rgb;
//   while (sub->next(&f, std::chrono::seconds(1))) {
//     bool picture = false;
//     if (decoder.decode(f, &rgb, &picture).is_ok() && picture) show(rgb);
//     // or pass the H.264 bytes on: f.payload is one access unit, Annex-B;
//     // h264_nal_units(f) lists its NAL units, f.meta.keyframe marks a start.
//   }
//
// Raw and JPEG frames stand alone; an H.264 frame needs the ones before it, so
// one FrameDecoder decodes one subscription's frames, in the order they came.
// The device starts every H.264 subscription on a keyframe; the decoder shows
// the first clean picture once the refresh that starts there has swept the
// picture (at most h264_refresh_frames frames later; before that decode() is OK
// with no picture). A frame lost on the way (a slow reader's dropped frame)
// damages the picture until the next refresh has swept it.
//
// Thread-safety: FrameDecoder is thread-bound (one per subscription and thread).
// h264_nal_units() is reentrant.
#pragma once

#include <memory>
#include <vector>

#include "depthcue/codec/annex_b.h"
#include "depthcue/host/device.h"
#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::host {

/// The NAL units of an H.264 frame's payload (views into f.payload, valid while
/// the frame lives); empty for other codecs.
DEPTHCUE_HOST_API std::vector<codec::NalUnit> h264_nal_units(const Frame& f);

class DEPTHCUE_HOST_API FrameDecoder {
 public:
  FrameDecoder();
  ~FrameDecoder();
  FrameDecoder(const FrameDecoder&) = delete;
  FrameDecoder& operator=(const FrameDecoder&) = delete;

  /// The picture of `f` as 8-bit RGB into *rgb; *got_picture says whether one
  /// was written (always for raw and JPEG RGB frames; for H.264 once the stream
  /// shows a clean picture). kInvalidArgument for disparity frames (use
  /// Frame::to_disparity); kUnavailable for a codec this SDK was built without;
  /// kBadFormat for bytes that do not decode (an H.264 decoder stays usable:
  /// the next refresh repairs the picture).
  Status decode(const Frame& f, ImageU8* rgb, bool* got_picture);
  /// Forgets the H.264 stream (call it between subscriptions).
  void reset();
  /// Pictures written so far.
  std::int64_t pictures() const { return pictures_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::int64_t pictures_ = 0;
};

}  // namespace depthcue::host
