// depthcue: PFM (portable float map) files.
//
// Format: "Pf" (1 channel) or "PF" (3 channels, interleaved RGB), whitespace,
// width, height, whitespace, a scale whose sign gives the byte order (negative:
// little-endian, positive: big-endian; its magnitude is not used), one
// whitespace byte, then width * height * channels float32 values, rows stored
// bottom-to-top. In memory (ImageF) rows are top-to-bottom as everywhere else.
// Values are kept as stored: Middlebury writes `inf` for "no ground truth"; the
// disparity layer (disparity_file.h) maps it to the pipeline's missing value.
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

enum class Endian { kLittle, kBig };

/// Decodes a PFM held in memory; `name` (the file name) starts every error
/// message. Errors (kBadFormat): wrong magic, bad or absurd size, zero or
/// non-finite scale, truncated data.
Status decode_pfm(const std::uint8_t* data, std::size_t size, const std::string& name, ImageF* out);
/// Reads a PFM file (1 or 3 channels).
Status read_pfm(const std::string& path, ImageF* out);

/// Encodes 1- or 3-channel float data (any other channel count is kInvalidArgument).
Status encode_pfm(ImageView<const float> image, Endian endian, std::vector<std::uint8_t>* bytes);
/// Writes a PFM file all or nothing (see file.h). Little-endian by default, as
/// Middlebury's files are.
Status write_pfm(const std::string& path, ImageView<const float> image, Endian endian = Endian::kLittle);

}  // namespace depthcue::io
