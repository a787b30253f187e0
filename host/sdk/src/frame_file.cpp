#include "depthcue/host/frame_file.h"

#include <algorithm>
#include <cstring>

#include "depthcue/io/file.h"
#include "depthcue/io/pfm.h"
#include "depthcue/io/pnm.h"
#if defined(DEPTHCUE_WITH_CV)
#include "depthcue/io/cv/image_file.h"
#endif
#if defined(DEPTHCUE_WITH_CODEC)
#include "depthcue/codec/jpeg.h"
#endif

namespace depthcue::host {


namespace {
bool is_jpeg(const std::string& ext) { return ext == ".jpg" || ext == ".jpeg"; }

Status write_rgb(const ImageU8& img, const std::string& path) {
  const std::string ext = io::lower_extension(path);
  if (ext == ".ppm") return io::write_pnm(path, img.cview());
#if defined(DEPTHCUE_WITH_CODEC)
  if (is_jpeg(ext)) {
    thread_local codec::JpegEncoder encoder;
    std::vector<std::uint8_t> bytes;
    Status s = encoder.encode(img.cview(), 92, bytes);
    if (!s.is_ok()) return {s.code(), path + ": " + s.message()};
    return io::write_file_atomically(path, bytes.data(), bytes.size());
  }
#endif
#if defined(DEPTHCUE_WITH_CV)
  if (ext == ".png" || is_jpeg(ext)) return io::write_image(path, img.cview(), 92);
#endif
  return {StatusCode::kUnavailable, path + ": this SDK was built without OpenCV: write .ppm (or .jpg from a JPEG stream)"};
}
}  // namespace

Status choose_frame_format(const std::string& path, protocol::StreamKind stream, const protocol::Capabilities& device,
                           protocol::Codec* codec) {
  const std::string ext = io::lower_extension(path);
  if (ext == ".pfm") {
    if (stream != protocol::StreamKind::kDisparity)
      return {StatusCode::kInvalidArgument, path + ": .pfm holds disparity: use --stream disparity"};
    *codec = protocol::Codec::kRaw;
    return Status::ok();
  }
  if (ext != ".ppm" && ext != ".png" && !is_jpeg(ext))
    return {StatusCode::kInvalidArgument, path + ": unknown extension '" + ext + "' (use .jpg, .ppm, .png or .pfm)"};
  if (stream == protocol::StreamKind::kDisparity)
    return {StatusCode::kInvalidArgument, path + ": the disparity stream is written as .pfm"};
#if !defined(DEPTHCUE_WITH_CV)
  if (ext == ".png") return {StatusCode::kUnavailable, path + ": this SDK was built without OpenCV: no PNG"};
#endif
  *codec = is_jpeg(ext) && device.has_codec(protocol::Codec::kJpeg) ? protocol::Codec::kJpeg : protocol::Codec::kRaw;
#if !defined(DEPTHCUE_WITH_CV) && !defined(DEPTHCUE_WITH_CODEC)
  if (is_jpeg(ext) && *codec == protocol::Codec::kRaw)
    return {StatusCode::kUnavailable, path + ": the device sends no JPEG and this SDK cannot encode it"};
#endif
  return Status::ok();
}

Status write_frame(const Frame& f, const std::string& path) {
  const std::string ext = io::lower_extension(path);
  if (f.meta.pixel_format == protocol::PixelFormat::kDisparityF32) {
    if (ext != ".pfm") return {StatusCode::kInvalidArgument, path + ": a disparity frame is written as .pfm"};
    ImageF d;
    Status s = f.to_disparity(&d);
    if (!s.is_ok()) return s;
    return io::write_pfm(path, d.cview());
  }
  if (ext == ".pfm") return {StatusCode::kInvalidArgument, path + ": .pfm holds disparity, this is an image frame"};
  if (f.meta.codec == protocol::Codec::kJpeg && is_jpeg(ext))
    return io::write_file_atomically(path, f.payload.data(), f.payload.size());
  ImageU8 rgb;
  Status s = f.to_rgb(&rgb);
  if (!s.is_ok()) return s;
  return write_rgb(rgb, path);
}

Status write_side_by_side(const ImageU8& a, const ImageU8& b, const std::string& path) {
  if (a.height() != b.height() || a.channels() != 3 || b.channels() != 3)
    return {StatusCode::kInvalidArgument, path + ": the two images differ in height or are not RGB"};
  ImageU8 both(a.width() + b.width(), a.height(), 3);
  for (int y = 0; y < a.height(); ++y) {
    std::memcpy(both.row(y), a.row(y), static_cast<std::size_t>(a.width()) * 3);
    std::memcpy(both.row(y) + static_cast<std::size_t>(a.width()) * 3, b.row(y), static_cast<std::size_t>(b.width()) * 3);
  }
  return write_rgb(both, path);
}

}  // namespace depthcue::host
