// PFM read/write. See depthcue/io/pfm.h.
#include "depthcue/io/pfm.h"

#include <cmath>
#include <cstring>

#include "depthcue/io/file.h"
#include "depthcue/io/image_limits.h"
#include "depthcue/parse_number.h"
#include "header_tokens.h"

namespace depthcue::io {
namespace {

Status bad(const std::string& name, const std::string& what) {
  return {StatusCode::kBadFormat, name + ": " + what};
}

void swap4(std::uint8_t* p) {
  std::uint8_t t = p[0];
  p[0] = p[3];
  p[3] = t;
  t = p[1];
  p[1] = p[2];
  p[2] = t;
}

}  // namespace

Status decode_pfm(const std::uint8_t* data, std::size_t size, const std::string& name, ImageF* out) {
  detail::HeaderTokens tok(data, size, /*comments=*/false);
  std::string t;
  if (!tok.next(&t) || (t != "Pf" && t != "PF"))
    return bad(name, "not a PFM file (the first field is '" + detail::printable(t) +
                         "', expected 'Pf' or 'PF')");
  const int channels = t == "PF" ? 3 : 1;
  std::int64_t w = 0, h = 0;
  if (!tok.next(&t) || !detail::parse_count(t, &w))
    return bad(name, "PFM width '" + detail::printable(t) + "' is not a positive integer");
  if (!tok.next(&t) || !detail::parse_count(t, &h))
    return bad(name, "PFM height '" + detail::printable(t) + "' is not a positive integer");
  if (Status s = check_image_size(name, "PFM image", w, h); !s) return s;
  double scale = 0;
  if (!tok.next(&t) || !parse_number(t, &scale) || !std::isfinite(scale) || scale == 0.0)
    return bad(name, "PFM scale '" + detail::printable(t) +
                         "' is not a non-zero number (its sign gives the byte order)");
  if (!tok.skip_one_space()) return bad(name, "PFM header does not end with a whitespace byte");
  const bool file_little = scale < 0;
  const std::size_t need = static_cast<std::size_t>(w) * static_cast<std::size_t>(h) *
                           static_cast<std::size_t>(channels) * 4u;
  const std::size_t have = size - tok.pos();
  if (have < need)
    return bad(name, "truncated PFM: the header says " + std::to_string(w) + "x" + std::to_string(h) +
                         "x" + std::to_string(channels) + " float32 (" + std::to_string(need) +
                         " bytes of data), the file has " + std::to_string(have));

  out->resize(static_cast<int>(w), static_cast<int>(h), channels);
  const bool swap = file_little != detail::host_is_little_endian();
  const std::size_t row_bytes = static_cast<std::size_t>(w) * static_cast<std::size_t>(channels) * 4u;
  const std::uint8_t* src = data + tok.pos();
  for (int y = 0; y < h; ++y) {
    // File rows run bottom-to-top.
    std::uint8_t* dst = reinterpret_cast<std::uint8_t*>(out->row(static_cast<int>(h) - 1 - y));
    std::memcpy(dst, src + static_cast<std::size_t>(y) * row_bytes, row_bytes);
    if (swap)
      for (std::size_t i = 0; i < row_bytes; i += 4) swap4(dst + i);
  }
  return Status::ok();
}

Status read_pfm(const std::string& path, ImageF* out) {
  std::vector<std::uint8_t> bytes;
  if (Status s = read_file(path, &bytes); !s) return s;
  return decode_pfm(bytes.data(), bytes.size(), path, out);
}

Status encode_pfm(ImageView<const float> image, Endian endian, std::vector<std::uint8_t>* bytes) {
  if (image.empty()) return {StatusCode::kInvalidArgument, "PFM: the image is empty"};
  if (image.channels != 1 && image.channels != 3)
    return {StatusCode::kInvalidArgument,
            "PFM: " + std::to_string(image.channels) + " channels, expected 1 or 3"};
  const std::string header = std::string(image.channels == 3 ? "PF" : "Pf") + "\n" +
                             std::to_string(image.width) + " " + std::to_string(image.height) + "\n" +
                             (endian == Endian::kLittle ? "-1.0" : "1.0") + "\n";
  const std::size_t row_bytes = static_cast<std::size_t>(image.width) * image.channels * 4u;
  bytes->assign(header.begin(), header.end());
  bytes->resize(header.size() + row_bytes * static_cast<std::size_t>(image.height));
  const bool swap = (endian == Endian::kLittle) != detail::host_is_little_endian();
  std::uint8_t* dst = bytes->data() + header.size();
  for (int y = image.height - 1; y >= 0; --y, dst += row_bytes) {
    std::memcpy(dst, image.row(y), row_bytes);
    if (swap)
      for (std::size_t i = 0; i < row_bytes; i += 4) swap4(dst + i);
  }
  return Status::ok();
}

Status write_pfm(const std::string& path, ImageView<const float> image, Endian endian) {
  std::vector<std::uint8_t> bytes;
  if (Status s = encode_pfm(image, endian, &bytes); !s) return {s.code(), path + ": " + s.message()};
  return write_file_atomically(path, bytes);
}

}  // namespace depthcue::io
