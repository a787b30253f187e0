// Image files through OpenCV. See depthcue/io/cv/image_file.h.
#include "depthcue/io/cv/image_file.h"

#include <cstring>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "depthcue/io/file.h"
#include "depthcue/io/image_limits.h"
#include "mat_view.h"

namespace depthcue::io {
namespace {

Status not_an_image(const std::string& name) {
  return {StatusCode::kBadFormat, name + ": not an image OpenCV can decode (PNG, JPEG, PPM, BMP, TIFF, ...)"};
}

// Encoded images are read whole; 1 GiB is far above any real frame.
constexpr std::size_t kMaxEncodedBytes = std::size_t{1} << 30;

std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}

// imdecode with OpenCV's exceptions turned into a Status. A PNG's size is
// checked from its header before OpenCV allocates the pixels.
Status decode(const std::vector<std::uint8_t>& bytes, int flags, const std::string& name, cv::Mat* m) {
  if (bytes.empty()) return {StatusCode::kBadFormat, name + ": the file is empty"};
  if (bytes.size() > kMaxEncodedBytes)
    return {StatusCode::kBadFormat, name + ": file is larger than the " + std::to_string(kMaxEncodedBytes) +
                                        " bytes accepted for an image"};
  static const std::uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (bytes.size() >= 24 && std::memcmp(bytes.data(), kPngSignature, 8) == 0 &&
      std::memcmp(bytes.data() + 12, "IHDR", 4) == 0) {
    if (Status s = check_image_size(name, "PNG image", be32(bytes.data() + 16), be32(bytes.data() + 20)); !s)
      return s;
  }
  try {
    *m = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8U, const_cast<std::uint8_t*>(bytes.data())),
                      flags | cv::IMREAD_IGNORE_ORIENTATION);
  } catch (const cv::Exception& e) {
    return {StatusCode::kBadFormat, name + ": cannot decode: " + e.what()};
  }
  if (m->empty()) return not_an_image(name);
  return check_image_size(name, "image", m->cols, m->rows);
}

Status encode_mat(const std::string& path, const cv::Mat& m, const std::vector<int>& params,
                  std::vector<std::uint8_t>* bytes) {
  const std::string ext = lower_extension(path);
  if (ext.empty())
    return {StatusCode::kInvalidArgument,
            path + ": no file extension to choose the image format from (.png, .jpg, ...)"};
  try {
    if (!cv::imencode(ext, m, *bytes, params))
      return {StatusCode::kInternal, path + ": OpenCV could not encode the image as '" + ext + "'"};
  } catch (const cv::Exception& e) {
    return {StatusCode::kInvalidArgument,
            path + ": cannot write '" + ext + "' images with this OpenCV: " + e.err};
  }
  return Status::ok();
}

}  // namespace

Status read_rgb8(const std::string& path, ImageU8* rgb) {
  std::vector<std::uint8_t> bytes;
  if (Status s = read_file(path, &bytes, kMaxEncodedBytes); !s) return s;
  cv::Mat bgr;
  if (Status s = decode(bytes, cv::IMREAD_COLOR, path, &bgr); !s) return s;
  if (bgr.type() != CV_8UC3) return {StatusCode::kInternal, path + ": unexpected decoded type"};
  rgb->resize(bgr.cols, bgr.rows, 3);
  cv::Mat dst = detail::as_mat(rgb->view());
  cv::cvtColor(bgr, dst, cv::COLOR_BGR2RGB);
  return Status::ok();
}

Status decode_grey(const std::vector<std::uint8_t>& bytes, const std::string& name, GreyImage* out) {
  cv::Mat m;
  if (Status s = decode(bytes, cv::IMREAD_UNCHANGED, name, &m); !s) return s;
  const int depth = m.depth();
  if (depth != CV_8U && depth != CV_16U)
    return {StatusCode::kBadFormat, name + ": samples are neither 8- nor 16-bit integers"};
  const int c = m.channels();
  if (c != 1 && c != 3 && c != 4)
    return {StatusCode::kBadFormat, name + ": " + std::to_string(c) + " channels; expected a grey image"};
  out->bits = depth == CV_8U ? 8 : 16;
  out->samples.resize(m.cols, m.rows, 1);
  for (int y = 0; y < m.rows; ++y) {
    std::uint16_t* d = out->samples.row(y);
    for (int x = 0; x < m.cols; ++x) {
      unsigned v[3];
      for (int k = 0; k < (c == 1 ? 1 : 3); ++k)
        v[k] = depth == CV_8U ? m.ptr<std::uint8_t>(y)[x * c + k] : m.ptr<std::uint16_t>(y)[x * c + k];
      if (c != 1 && (v[0] != v[1] || v[1] != v[2]))
        return {StatusCode::kBadFormat, name + ": a colour image, not a grey map (pixel (" + std::to_string(x) +
                                            ", " + std::to_string(y) + ") is R,G,B = " + std::to_string(v[2]) +
                                            "," + std::to_string(v[1]) + "," + std::to_string(v[0]) + ")"};
      d[x] = static_cast<std::uint16_t>(v[0]);
    }
  }
  return Status::ok();
}

Status read_grey(const std::string& path, GreyImage* out) {
  std::vector<std::uint8_t> bytes;
  if (Status s = read_file(path, &bytes, kMaxEncodedBytes); !s) return s;
  return decode_grey(bytes, path, out);
}

Status encode_image(const std::string& path, ImageView<const std::uint8_t> image,
                    std::vector<std::uint8_t>* bytes, int jpeg_quality) {
  if (image.empty() || (image.channels != 1 && image.channels != 3))
    return {StatusCode::kInvalidArgument, path + ": expected a non-empty 1- or 3-channel 8-bit image"};
  if (jpeg_quality < 1 || jpeg_quality > 100)
    return {StatusCode::kInvalidArgument,
            path + ": JPEG quality " + std::to_string(jpeg_quality) + " is out of range [1, 100]"};
  cv::Mat src = detail::as_mat(image);
  cv::Mat bgr;
  if (image.channels == 3)
    cv::cvtColor(src, bgr, cv::COLOR_RGB2BGR);
  else
    bgr = src;
  return encode_mat(path, bgr, {cv::IMWRITE_JPEG_QUALITY, jpeg_quality}, bytes);
}

Status encode_image16(const std::string& path, ImageView<const std::uint16_t> image,
                      std::vector<std::uint8_t>* bytes) {
  if (image.empty() || image.channels != 1)
    return {StatusCode::kInvalidArgument, path + ": expected a non-empty 1-channel 16-bit image"};
  return encode_mat(path, detail::as_mat(image), {}, bytes);
}

bool can_write_image(const std::string& path) {
  const std::string ext = lower_extension(path);
  if (ext.empty()) return false;
  try {
    return cv::haveImageWriter("x" + ext);
  } catch (const cv::Exception&) {
    return false;
  }
}

Status write_image(const std::string& path, ImageView<const std::uint8_t> image, int jpeg_quality) {
  std::vector<std::uint8_t> bytes;
  if (Status s = encode_image(path, image, &bytes, jpeg_quality); !s) return s;
  return write_file_atomically(path, bytes);
}

}  // namespace depthcue::io
