// depthcue: PGM and PPM (Netpbm) files, 8 and 16 bits per sample.
//
// Read: binary P5 (grey) and P6 (RGB), and their ASCII forms P2 and P3; comments
// ("# ..." to the end of a line) between header fields; maxval 1..65535. Samples
// are two bytes, big-endian (most significant first), when maxval > 255, as the
// Netpbm specification says. Sample values are returned as stored (not
// rescaled to maxval). Write: binary P5/P6, maxval 255 for 8-bit data, the given
// maxval (default 65535) for 16-bit data.
//
// Thread-safety: reentrant.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::io {

struct PnmImage {
  /// Largest sample value the file declares, 1..65535. > 255: 16-bit samples.
  int maxval = 255;
  /// 1 channel (PGM) or 3 interleaved channels R, G, B (PPM); values 0..maxval.
  Image<std::uint16_t> pixels;

  bool is_16bit() const { return maxval > 255; }
  int channels() const { return pixels.channels(); }
};

/// Decodes a PGM/PPM held in memory; `name` starts every error message. Errors
/// (kBadFormat): wrong magic, bad or absurd size, bad maxval, truncated data,
/// a sample above maxval.
Status decode_pnm(const std::uint8_t* data, std::size_t size, const std::string& name, PnmImage* out);
Status read_pnm(const std::string& path, PnmImage* out);

/// Encodes 1-channel (P5) or 3-channel (P6) data.
Status encode_pnm(ImageView<const std::uint8_t> image, std::vector<std::uint8_t>* bytes);
/// 16-bit samples; every sample must be <= maxval (1..65535), else kInvalidArgument.
Status encode_pnm(ImageView<const std::uint16_t> image, int maxval, std::vector<std::uint8_t>* bytes);

/// Write all or nothing (see file.h).
Status write_pnm(const std::string& path, ImageView<const std::uint8_t> image);
Status write_pnm(const std::string& path, ImageView<const std::uint16_t> image, int maxval = 65535);

}  // namespace depthcue::io
