// depthcue: H.264 through x264 (encode) and libavcodec (decode); libyuv
// converts between RGB and 4:2:0 (BT.601, limited range: 0.3 ms a 2 MPix frame
// here against libswscale's 4 ms), libswscale any other picture format a
// foreign stream may decode to.
#include "depthcue/codec/h264.h"

extern "C" {
#include <libavcodec/avcodec.h>
#include <libavutil/frame.h>
#include <libavutil/imgutils.h>
#include <libswscale/swscale.h>
#include <x264.h>
}
#include <libyuv/convert.h>
#include <libyuv/convert_argb.h>

#include <climits>
#include <cstring>

namespace depthcue::codec {
namespace {

Status out_of_range(const char* field, int value, int lo, int hi) {
  return {StatusCode::kInvalidArgument, std::string("h264.") + field + " = " + std::to_string(value) +
                                            " is out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]"};
}

std::string av_error(int err) {
  char buf[AV_ERROR_MAX_STRING_SIZE] = {};
  av_strerror(err, buf, sizeof buf);
  return buf;
}

}  // namespace

// ---------------------------------------------------------------------------
// Encoder
// ---------------------------------------------------------------------------
Status H264EncoderSettings::validate() const {
  if (width < 16 || width > 8192) return out_of_range("width", width, 16, 8192);
  if (height < 16 || height > 8192) return out_of_range("height", height, 16, 8192);
  if (width % 2 != 0 || height % 2 != 0)
    return {StatusCode::kInvalidArgument, "h264.width x height = " + std::to_string(width) + "x" +
                                              std::to_string(height) + " must be even (4:2:0 chroma)"};
  if (fps < 1 || fps > 240) return out_of_range("fps", fps, 1, 240);
  if (bitrate_kbps < 100 || bitrate_kbps > 100000) return out_of_range("bitrate_kbps", bitrate_kbps, 100, 100000);
  if (vbv_buffer_kbit < 10 || vbv_buffer_kbit > 100000)
    return out_of_range("vbv_buffer_kbit", vbv_buffer_kbit, 10, 100000);
  if (refresh_frames < 2 || refresh_frames > 300) return out_of_range("refresh_frames", refresh_frames, 2, 300);
  if (threads < 0 || threads > 16) return out_of_range("threads", threads, 0, 16);
  return Status::ok();
}

struct H264Encoder::Impl {
  x264_t* x264 = nullptr;
  x264_picture_t in{};
  bool in_allocated = false;
  ~Impl() {
    if (in_allocated) x264_picture_clean(&in);
    if (x264 != nullptr) x264_encoder_close(x264);
  }
};

H264Encoder::H264Encoder(const H264EncoderSettings& s, std::unique_ptr<Impl> impl)
    : settings_(s), impl_(std::move(impl)) {}
H264Encoder::~H264Encoder() = default;

std::unique_ptr<H264Encoder> H264Encoder::create(const H264EncoderSettings& s, Status* status) {
  auto fail = [&](Status st) -> std::unique_ptr<H264Encoder> {
    if (status) *status = std::move(st);
    return nullptr;
  };
  if (Status v = s.validate(); !v) return fail(v);
  x264_param_t p;
  if (x264_param_default_preset(&p, "ultrafast", "zerolatency") < 0)
    return fail({StatusCode::kInternal, "x264 does not know preset ultrafast / tune zerolatency"});
  p.i_log_level = X264_LOG_ERROR;
  p.i_width = s.width;
  p.i_height = s.height;
  p.i_csp = X264_CSP_I420;
  p.i_fps_num = static_cast<std::uint32_t>(s.fps);
  p.i_fps_den = 1;
  p.i_threads = s.threads == 0 ? X264_THREADS_AUTO : s.threads;
  p.b_sliced_threads = 1;  // threads split a frame: no frame of delay (zerolatency's choice too)
  p.i_bframe = 0;
  // Periodic intra refresh: after the first IDR, no more IDR frames; a refresh
  // wave every refresh_frames, each starting with SPS/PPS and a recovery point.
  p.b_intra_refresh = 1;
  p.i_keyint_max = s.refresh_frames;
  p.i_keyint_min = s.refresh_frames;
  p.b_repeat_headers = 1;
  p.b_annexb = 1;
  p.b_aud = 0;
  // The cap: ABR at the cap, held by the VBV.
  p.rc.i_rc_method = X264_RC_ABR;
  p.rc.i_bitrate = s.bitrate_kbps;
  p.rc.i_vbv_max_bitrate = s.bitrate_kbps;
  p.rc.i_vbv_buffer_size = s.vbv_buffer_kbit;
  // What the decoder needs to turn the planes back into sRGB: BT.601 matrix,
  // limited range (libyuv's RAWToI420), BT.709 primaries and the sRGB transfer.
  p.vui.b_fullrange = 0;
  p.vui.i_colmatrix = 6;   // SMPTE 170M (BT.601)
  p.vui.i_colorprim = 1;   // BT.709
  p.vui.i_transfer = 13;   // IEC 61966-2-1 (sRGB)
  if (x264_param_apply_profile(&p, "high") < 0)
    return fail({StatusCode::kInternal, "x264 refused the high profile for these settings"});

  auto impl = std::make_unique<Impl>();
  if (x264_picture_alloc(&impl->in, X264_CSP_I420, s.width, s.height) < 0)
    return fail({StatusCode::kInternal, "x264_picture_alloc failed"});
  impl->in_allocated = true;
  impl->x264 = x264_encoder_open(&p);
  if (impl->x264 == nullptr) return fail({StatusCode::kInternal, "x264_encoder_open refused the settings"});
  if (status) *status = Status::ok();
  return std::unique_ptr<H264Encoder>(new H264Encoder(s, std::move(impl)));
}

Status H264Encoder::encode(ImageView<const std::uint8_t> rgb, std::int64_t pts_us, H264AccessUnit* out) {
  out->bytes.clear();
  out->keyframe = out->idr = false;
  if (rgb.width != settings_.width || rgb.height != settings_.height || rgb.channels != 3)
    return {StatusCode::kInvalidArgument, "image is " + std::to_string(rgb.width) + "x" + std::to_string(rgb.height) +
                                              "x" + std::to_string(rgb.channels) + ", the encoder takes " +
                                              std::to_string(settings_.width) + "x" +
                                              std::to_string(settings_.height) + " RGB (3 channels)"};
  if (rgb.data == nullptr || rgb.stride < static_cast<std::ptrdiff_t>(rgb.width) * 3 || rgb.stride > INT_MAX)
    return {StatusCode::kInvalidArgument, "image.stride = " + std::to_string(rgb.stride) +
                                              " is smaller than width * 3, too large, or the image has no data"};
  if (frames_ > 0 && pts_us <= last_pts_)
    return {StatusCode::kInvalidArgument, "pts_us = " + std::to_string(pts_us) + " does not rise (the last was " +
                                              std::to_string(last_pts_) + ")"};
  x264_picture_t& in = impl_->in;
  // libyuv's "RAW" is R, G, B in memory order (its "RGB24" is B, G, R).
  if (libyuv::RAWToI420(rgb.data, static_cast<int>(rgb.stride), in.img.plane[0], in.img.i_stride[0], in.img.plane[1],
                        in.img.i_stride[1], in.img.plane[2], in.img.i_stride[2], rgb.width, rgb.height) != 0)
    return {StatusCode::kInternal, "libyuv RAWToI420 failed"};
  in.i_pts = frames_;  // x264's time base is 1 / fps (constant frame rate)
  in.i_type = X264_TYPE_AUTO;
  x264_nal_t* nals = nullptr;
  int n = 0;
  x264_picture_t pic_out;
  const int bytes = x264_encoder_encode(impl_->x264, &nals, &n, &in, &pic_out);
  if (bytes < 0) return {StatusCode::kInternal, "x264_encoder_encode failed"};
  if (bytes == 0 || n == 0)
    return {StatusCode::kInternal, "x264 held the frame back (zerolatency must return every frame at once)"};
  // The payloads of one call are contiguous (x264.h), in order.
  out->bytes.assign(nals[0].p_payload, nals[0].p_payload + bytes);
  out->keyframe = pic_out.b_keyframe != 0;
  out->idr = pic_out.i_type == X264_TYPE_IDR;
  out->pts = pts_us;
  last_pts_ = pts_us;
  ++frames_;
  return Status::ok();
}

// ---------------------------------------------------------------------------
// Decoder
// ---------------------------------------------------------------------------
struct H264Decoder::Impl {
  AVCodecContext* ctx = nullptr;
  AVPacket* packet = nullptr;
  AVFrame* frame = nullptr;
  SwsContext* sws = nullptr;
  std::vector<std::uint8_t> padded;  // libavcodec reads up to AV_INPUT_BUFFER_PADDING_SIZE past the end
  bool have_headers = false;          // an SPS and a PPS were fed since the start or reset()
  ~Impl() {
    if (sws != nullptr) sws_freeContext(sws);
    av_frame_free(&frame);
    av_packet_free(&packet);
    avcodec_free_context(&ctx);
  }
};

H264Decoder::H264Decoder(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
H264Decoder::~H264Decoder() = default;

std::unique_ptr<H264Decoder> H264Decoder::create(Status* status) {
  auto fail = [&](Status st) -> std::unique_ptr<H264Decoder> {
    if (status) *status = std::move(st);
    return nullptr;
  };
  const AVCodec* codec = avcodec_find_decoder(AV_CODEC_ID_H264);
  if (codec == nullptr) return fail({StatusCode::kUnavailable, "libavcodec has no H.264 decoder"});
  auto impl = std::make_unique<Impl>();
  impl->ctx = avcodec_alloc_context3(codec);
  impl->packet = av_packet_alloc();
  impl->frame = av_frame_alloc();
  if (impl->ctx == nullptr || impl->packet == nullptr || impl->frame == nullptr)
    return fail({StatusCode::kInternal, "libavcodec could not allocate a decoder"});
  // Low latency: one thread per picture would hold frames back (frame threads);
  // every picture comes out of the call that completes it.
  impl->ctx->thread_count = 1;
  impl->ctx->flags |= AV_CODEC_FLAG_LOW_DELAY;
  // Only clean pictures: none before the IDR or the end of a refresh a
  // mid-stream join started on.
  impl->ctx->flags &= ~AV_CODEC_FLAG_OUTPUT_CORRUPT;
  impl->ctx->max_pixels = kMaxH264DecodePixels;
  // A stream joined mid-way references parameter sets not seen yet, which
  // libavcodec reports as errors on every frame: those are expected here, so
  // they are logged below the default level (this decoder only; the process's
  // av_log level is the application's).
  impl->ctx->log_level_offset = AV_LOG_DEBUG - AV_LOG_ERROR;
  if (int rc = avcodec_open2(impl->ctx, codec, nullptr); rc < 0)
    return fail({StatusCode::kInternal, "avcodec_open2 (H.264): " + av_error(rc)});
  if (status) *status = Status::ok();
  return std::unique_ptr<H264Decoder>(new H264Decoder(std::move(impl)));
}

void H264Decoder::reset() {
  avcodec_flush_buffers(impl_->ctx);
  impl_->have_headers = false;
}

Status H264Decoder::decode(const std::uint8_t* data, std::size_t size, ImageU8* rgb, bool* got_picture) {
  *got_picture = false;
  if (data == nullptr || size == 0) return {StatusCode::kInvalidArgument, "data is empty"};
  if (size > static_cast<std::size_t>(INT_MAX) - AV_INPUT_BUFFER_PADDING_SIZE)
    return {StatusCode::kInvalidArgument, "data is too large (" + std::to_string(size) + " bytes)"};
  Impl& d = *impl_;
  if (!d.have_headers) {
    // Joining mid-stream: slices before the first SPS and PPS cannot be decoded
    // (libavcodec fails them); they are skipped, which is no error.
    bool sps = false, pps = false;
    for (const auto& u : split_annex_b(data, size)) {
      sps |= u.type == 7;
      pps |= u.type == 8;
    }
    if (!sps || !pps) return Status::ok();
    d.have_headers = true;
  }
  d.padded.resize(size + AV_INPUT_BUFFER_PADDING_SIZE);
  std::memcpy(d.padded.data(), data, size);
  std::memset(d.padded.data() + size, 0, AV_INPUT_BUFFER_PADDING_SIZE);
  d.packet->data = d.padded.data();
  d.packet->size = static_cast<int>(size);
  int rc = avcodec_send_packet(d.ctx, d.packet);
  if (rc == AVERROR(EAGAIN)) rc = 0;  // a picture is waiting; it is taken below
  Status st = rc < 0 ? Status{StatusCode::kBadFormat, "H.264 data does not decode (" + std::to_string(size) +
                                                          " bytes): " + av_error(rc)}
                     : Status::ok();
  // Take every finished picture; the last one is the frame's.
  while (true) {
    rc = avcodec_receive_frame(d.ctx, d.frame);
    if (rc == AVERROR(EAGAIN) || rc == AVERROR_EOF) break;
    if (rc < 0) {
      st = {StatusCode::kBadFormat, "H.264 decode: " + av_error(rc)};
      break;
    }
    const AVFrame* f = d.frame;
    if (f->width <= 0 || f->height <= 0 ||
        static_cast<std::int64_t>(f->width) * f->height > kMaxH264DecodePixels) {
      av_frame_unref(d.frame);
      return {StatusCode::kBadFormat, "H.264 picture of " + std::to_string(f->width) + "x" + std::to_string(f->height)};
    }
    const auto fmt = static_cast<AVPixelFormat>(f->format);
    rgb->resize(f->width, f->height, 3);
    if (fmt == AV_PIX_FMT_YUV420P || fmt == AV_PIX_FMT_YUVJ420P) {
      // Every depthcue stream: 8-bit 4:2:0, the matrix and range its VUI states.
      const bool full = fmt == AV_PIX_FMT_YUVJ420P || f->color_range == AVCOL_RANGE_JPEG;
      auto* to_rgb = full ? libyuv::J420ToRAW : f->colorspace == AVCOL_SPC_BT709 ? libyuv::H420ToRAW : libyuv::I420ToRAW;
      const int rc = to_rgb(f->data[0], f->linesize[0], f->data[1], f->linesize[1], f->data[2], f->linesize[2],
                            rgb->data(), static_cast<int>(rgb->stride()), f->width, f->height);
      av_frame_unref(d.frame);
      if (rc != 0) return {StatusCode::kInternal, "libyuv conversion of the decoded picture to RGB failed"};
      *got_picture = true;
      ++pictures_;
      continue;
    }
    d.sws = sws_getCachedContext(d.sws, f->width, f->height, fmt, f->width, f->height, AV_PIX_FMT_RGB24,
                                 SWS_BILINEAR, nullptr, nullptr, nullptr);
    if (d.sws == nullptr) {
      av_frame_unref(d.frame);
      return {StatusCode::kInternal, "sws_getCachedContext to RGB24 failed"};
    }
    // The stream's matrix and range (the encoder's: BT.601, limited).
    const int* coeffs = sws_getCoefficients(f->colorspace == AVCOL_SPC_BT709 ? SWS_CS_ITU709 : SWS_CS_ITU601);
    sws_setColorspaceDetails(d.sws, coeffs, f->color_range == AVCOL_RANGE_JPEG ? 1 : 0, coeffs, 1, 0, 1 << 16,
                             1 << 16);
    std::uint8_t* dst[1] = {rgb->data()};
    const int dst_stride[1] = {static_cast<int>(rgb->stride())};
    sws_scale(d.sws, f->data, f->linesize, 0, f->height, dst, dst_stride);
    av_frame_unref(d.frame);
    *got_picture = true;
    ++pictures_;
  }
  return st;
}

}  // namespace depthcue::codec
