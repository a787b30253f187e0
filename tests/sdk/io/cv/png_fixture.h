// A minimal, independent PNG writer for test fixtures: palette (indexed) images
// with 1-, 2-, 4- or 8-bit indices, stored (uncompressed) deflate blocks. It
// lets the tests check palette expansion on files whose palette and indices
// they know, without trusting the decoder under test to make them.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace depthcue::test {

inline std::uint32_t crc32(const std::string& data) {
  std::uint32_t table[256];
  for (std::uint32_t n = 0; n < 256; ++n) {
    std::uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
    table[n] = c;
  }
  std::uint32_t c = 0xffffffffu;
  for (unsigned char b : data) c = table[(c ^ b) & 0xff] ^ (c >> 8);
  return c ^ 0xffffffffu;
}

inline std::string be32(std::uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8), static_cast<char>(v)};
}

inline std::string png_chunk(const std::string& type, const std::string& data) {
  return be32(static_cast<std::uint32_t>(data.size())) + type + data + be32(crc32(type + data));
}

/// A palette PNG of w x h indices (row-major), `bits` per index, palette of RGB
/// triples.
inline std::string palette_png(int w, int h, int bits, const std::vector<int>& indices,
                               const std::vector<std::uint8_t>& palette_rgb) {
  std::string ihdr = be32(static_cast<std::uint32_t>(w)) + be32(static_cast<std::uint32_t>(h));
  ihdr += static_cast<char>(bits);
  ihdr += static_cast<char>(3);  // colour type: palette
  ihdr += std::string(3, '\0');  // deflate, adaptive filtering, no interlace
  std::string raw;
  for (int y = 0; y < h; ++y) {
    raw += '\0';  // filter: none
    int acc = 0, n = 0;
    for (int x = 0; x < w; ++x) {
      acc = (acc << bits) | indices[static_cast<std::size_t>(y * w + x)];
      n += bits;
      if (n == 8) {
        raw += static_cast<char>(acc);
        acc = n = 0;
      }
    }
    if (n > 0) raw += static_cast<char>(acc << (8 - n));
  }
  // zlib stream with one stored block (raw.size() < 65536 in these tests).
  std::string z = "\x78\x01";
  z += '\x01';  // BFINAL = 1, BTYPE = 00 (stored)
  const auto len = static_cast<std::uint16_t>(raw.size());
  z += static_cast<char>(len & 0xff);
  z += static_cast<char>(len >> 8);
  z += static_cast<char>(~len & 0xff);
  z += static_cast<char>((~len >> 8) & 0xff);
  z += raw;
  std::uint32_t a = 1, b = 0;
  for (unsigned char c : raw) {
    a = (a + c) % 65521;
    b = (b + a) % 65521;
  }
  z += be32((b << 16) | a);
  const std::string plte(palette_rgb.begin(), palette_rgb.end());
  return std::string("\x89PNG\r\n\x1a\n", 8) + png_chunk("IHDR", ihdr) + png_chunk("PLTE", plte) +
         png_chunk("IDAT", z) + png_chunk("IEND", "");
}

}  // namespace depthcue::test
