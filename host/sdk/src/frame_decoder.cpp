// depthcue host SDK: FrameDecoder (raw and JPEG through Frame::to_rgb, H.264
// through depthcue_codec_h264).
#include "depthcue/host/frame_decoder.h"

#if defined(DEPTHCUE_WITH_H264)
#include "depthcue/codec/h264.h"
#endif

namespace depthcue::host {


std::vector<codec::NalUnit> h264_nal_units(const Frame& f) {
  if (f.meta.codec != protocol::Codec::kH264) return {};
  return codec::split_annex_b(f.payload.data(), f.payload.size());
}

struct FrameDecoder::Impl {
#if defined(DEPTHCUE_WITH_H264)
  std::unique_ptr<codec::H264Decoder> h264;  // made at the first H.264 frame
#endif
};

FrameDecoder::FrameDecoder() : impl_(std::make_unique<Impl>()) {}
FrameDecoder::~FrameDecoder() = default;

void FrameDecoder::reset() {
#if defined(DEPTHCUE_WITH_H264)
  if (impl_->h264) impl_->h264->reset();
#endif
}

Status FrameDecoder::decode(const Frame& f, ImageU8* rgb, bool* got_picture) {
  *got_picture = false;
  if (f.meta.pixel_format != protocol::PixelFormat::kRgb8)
    return {StatusCode::kInvalidArgument,
            std::string("frame is ") + protocol::to_string(f.meta.pixel_format) + ", not rgb8 (disparity: Frame::to_disparity)"};
  if (f.meta.codec != protocol::Codec::kH264) {
    Status s = f.to_rgb(rgb);
    if (s.is_ok()) {
      *got_picture = true;
      ++pictures_;
    }
    return s;
  }
#if defined(DEPTHCUE_WITH_H264)
  if (!impl_->h264) {
    Status s;
    impl_->h264 = codec::H264Decoder::create(&s);
    if (!impl_->h264) return s;
  }
  Status s = impl_->h264->decode(f.payload.data(), f.payload.size(), rgb, got_picture);
  if (*got_picture) ++pictures_;
  return s;
#else
  return {StatusCode::kUnavailable, "this SDK was built without H.264 (x264, libavcodec): cannot decode H.264 frames"};
#endif
}

}  // namespace depthcue::host
