// PGM/PPM read/write. See depthcue/io/pnm.h.
#include "depthcue/io/pnm.h"

#include "depthcue/io/file.h"
#include "depthcue/io/image_limits.h"
#include "header_tokens.h"

namespace depthcue::io {
namespace {

Status bad(const std::string& name, const std::string& what) {
  return {StatusCode::kBadFormat, name + ": " + what};
}

std::string at_pixel(std::int64_t i, int w, int c) {
  const std::int64_t px = i / c;
  return "(" + std::to_string(px % w) + ", " + std::to_string(px / w) + ")";
}

template <typename T>
Status encode(ImageView<const T> image, int maxval, std::vector<std::uint8_t>* bytes) {
  if (image.empty()) return {StatusCode::kInvalidArgument, "PGM/PPM: the image is empty"};
  if (image.channels != 1 && image.channels != 3)
    return {StatusCode::kInvalidArgument, "PGM/PPM: " + std::to_string(image.channels) +
                                              " channels, expected 1 (PGM) or 3 (PPM)"};
  if (maxval < 1 || maxval > 65535)
    return {StatusCode::kInvalidArgument,
            "PGM/PPM: maxval = " + std::to_string(maxval) + " is out of range [1, 65535]"};
  const bool wide = maxval > 255;
  const std::string header = std::string(image.channels == 3 ? "P6" : "P5") + "\n" +
                             std::to_string(image.width) + " " + std::to_string(image.height) + "\n" +
                             std::to_string(maxval) + "\n";
  const std::size_t n = static_cast<std::size_t>(image.width) * image.channels;
  bytes->assign(header.begin(), header.end());
  bytes->reserve(header.size() + n * image.height * (wide ? 2 : 1));
  for (int y = 0; y < image.height; ++y) {
    const T* r = image.row(y);
    for (std::size_t i = 0; i < n; ++i) {
      const unsigned v = r[i];
      if (v > static_cast<unsigned>(maxval))
        return {StatusCode::kInvalidArgument,
                "PGM/PPM: sample " + std::to_string(v) + " at (" +
                    std::to_string(i / static_cast<std::size_t>(image.channels)) + ", " +
                    std::to_string(y) + ") exceeds maxval " + std::to_string(maxval)};
      if (wide) bytes->push_back(static_cast<std::uint8_t>(v >> 8));
      bytes->push_back(static_cast<std::uint8_t>(v & 0xff));
    }
  }
  return Status::ok();
}

}  // namespace

Status decode_pnm(const std::uint8_t* data, std::size_t size, const std::string& name, PnmImage* out) {
  detail::HeaderTokens tok(data, size, /*comments=*/true);
  std::string t;
  const bool got_magic = tok.next(&t);
  if (!got_magic || t.size() != 2 || t[0] != 'P' || (t[1] != '2' && t[1] != '3' && t[1] != '5' && t[1] != '6'))
    return bad(name, "not a PGM/PPM file (the first field is '" + detail::printable(t) +
                         "', expected P5, P6, P2 or P3)");
  const bool ascii = t[1] == '2' || t[1] == '3';
  const int channels = (t[1] == '3' || t[1] == '6') ? 3 : 1;
  std::int64_t w = 0, h = 0, maxval = 0;
  if (!tok.next(&t) || !detail::parse_count(t, &w))
    return bad(name, "PGM/PPM width '" + detail::printable(t) + "' is not a positive integer");
  if (!tok.next(&t) || !detail::parse_count(t, &h))
    return bad(name, "PGM/PPM height '" + detail::printable(t) + "' is not a positive integer");
  if (Status s = check_image_size(name, "PGM/PPM image", w, h); !s) return s;
  if (!tok.next(&t) || !detail::parse_count(t, &maxval) || maxval < 1 || maxval > 65535)
    return bad(name, "PGM/PPM maxval '" + detail::printable(t) + "' is not in 1..65535");
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * channels;
  const int bytes_per = maxval > 255 ? 2 : 1;

  Image<std::uint16_t> img;
  if (ascii) {
    // Each sample takes at least two bytes ("0 "); reject an absurd size early.
    if ((size - tok.pos()) / 2 + 1 < n)
      return bad(name, "truncated PGM/PPM: the header says " + std::to_string(n) +
                           " samples, the file is too short to hold them");
    img.resize(static_cast<int>(w), static_cast<int>(h), channels);
    for (std::int64_t y = 0; y < h; ++y) {
      std::uint16_t* r = img.row(static_cast<int>(y));
      for (std::int64_t i = 0; i < w * channels; ++i) {
        std::int64_t v = 0;
        if (!tok.next(&t))
          return bad(name, "truncated PGM/PPM: sample " + std::to_string(y * w * channels + i) +
                               " of " + std::to_string(n) + " is missing");
        if (!detail::parse_count(t, &v) || v > maxval)
          return bad(name, "PGM/PPM sample '" + detail::printable(t) + "' at " +
                               at_pixel(y * w * channels + i, static_cast<int>(w), channels) +
                               " is not an integer in 0.." + std::to_string(maxval));
        r[i] = static_cast<std::uint16_t>(v);
      }
    }
  } else {
    if (!tok.skip_one_space()) return bad(name, "PGM/PPM header does not end with a whitespace byte");
    const std::size_t need = n * bytes_per;
    const std::size_t have = size - tok.pos();
    if (have < need)
      return bad(name, "truncated PGM/PPM: the header says " + std::to_string(w) + "x" +
                           std::to_string(h) + "x" + std::to_string(channels) + " at " +
                           std::to_string(8 * bytes_per) + " bits (" + std::to_string(need) +
                           " bytes of data), the file has " + std::to_string(have));
    img.resize(static_cast<int>(w), static_cast<int>(h), channels);
    const std::uint8_t* src = data + tok.pos();
    const std::size_t row_n = static_cast<std::size_t>(w) * channels;
    for (std::int64_t y = 0; y < h; ++y) {
      std::uint16_t* r = img.row(static_cast<int>(y));
      const std::uint8_t* s = src + static_cast<std::size_t>(y) * row_n * bytes_per;
      if (bytes_per == 1) {
        for (std::size_t i = 0; i < row_n; ++i) r[i] = s[i];
      } else {
        for (std::size_t i = 0; i < row_n; ++i)
          r[i] = static_cast<std::uint16_t>((s[2 * i] << 8) | s[2 * i + 1]);  // big-endian
      }
      for (std::size_t i = 0; i < row_n; ++i)
        if (r[i] > maxval)
          return bad(name, "PGM/PPM sample " + std::to_string(r[i]) + " at " +
                               at_pixel(static_cast<std::int64_t>(y * row_n + i), static_cast<int>(w),
                                        channels) +
                               " exceeds maxval " + std::to_string(maxval));
    }
  }
  out->maxval = static_cast<int>(maxval);
  out->pixels = std::move(img);
  return Status::ok();
}

Status read_pnm(const std::string& path, PnmImage* out) {
  std::vector<std::uint8_t> bytes;
  if (Status s = read_file(path, &bytes); !s) return s;
  return decode_pnm(bytes.data(), bytes.size(), path, out);
}

Status encode_pnm(ImageView<const std::uint8_t> image, std::vector<std::uint8_t>* bytes) {
  return encode(image, 255, bytes);
}
Status encode_pnm(ImageView<const std::uint16_t> image, int maxval, std::vector<std::uint8_t>* bytes) {
  return encode(image, maxval, bytes);
}

Status write_pnm(const std::string& path, ImageView<const std::uint8_t> image) {
  std::vector<std::uint8_t> bytes;
  if (Status s = encode_pnm(image, &bytes); !s) return {s.code(), path + ": " + s.message()};
  return write_file_atomically(path, bytes);
}
Status write_pnm(const std::string& path, ImageView<const std::uint16_t> image, int maxval) {
  std::vector<std::uint8_t> bytes;
  if (Status s = encode_pnm(image, maxval, &bytes); !s) return {s.code(), path + ": " + s.message()};
  return write_file_atomically(path, bytes);
}

}  // namespace depthcue::io
