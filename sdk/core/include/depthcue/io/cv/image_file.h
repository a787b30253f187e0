// depthcue: PNG, JPEG and other image files through OpenCV (target depthcue_sdk_cv).
//
// Reads decode what OpenCV's imgcodecs decodes (PNG, JPEG, PPM/PGM, BMP, TIFF, ...)
// and keep the pixels as stored: no EXIF rotation (a rectified stereo view must
// not be turned). Writes pick the format from the file name's extension and are
// all or nothing (depthcue/io/file.h). Every error names the file.
//
// Thread-safety: reentrant.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::io {

/// Reads any image as 8-bit sRGB, 3 interleaved channels R, G, B: grey is
/// replicated, palette PNGs are expanded, alpha is dropped, 16-bit samples are
/// reduced to 8 bits. Errors: kNotFound, kIoError, kBadFormat ("not an image
/// OpenCV can decode").
Status read_rgb8(const std::string& path, ImageU8* rgb);

/// A grey image with its samples as stored: 8- or 16-bit, one channel. Palette
/// PNGs are expanded through their palette (the value, not the index); a file
/// whose pixels are not grey (R != G or G != B anywhere) is kBadFormat. Alpha
/// is ignored.
struct GreyImage {
  int bits = 8;                   ///< 8 or 16
  Image<std::uint16_t> samples;   ///< one channel, 0..2^bits - 1
};
Status read_grey(const std::string& path, GreyImage* out);
Status decode_grey(const std::vector<std::uint8_t>& bytes, const std::string& name, GreyImage* out);

/// Encodes 8-bit RGB (3 channels) or grey (1 channel) data in the format of
/// `path`'s extension (.png, .jpg/.jpeg, .ppm, .bmp, .tif, ...). JPEG quality
/// 1..100 where it applies. The file is not written.
Status encode_image(const std::string& path, ImageView<const std::uint8_t> image,
                    std::vector<std::uint8_t>* bytes, int jpeg_quality = 95);
/// 16-bit grey (1 channel) as PNG (or another format that stores 16 bits).
Status encode_image16(const std::string& path, ImageView<const std::uint16_t> image,
                      std::vector<std::uint8_t>* bytes);
/// True if this OpenCV can write images of `path`'s type (by its extension).
bool can_write_image(const std::string& path);
/// encode_image + write_file_atomically.
Status write_image(const std::string& path, ImageView<const std::uint8_t> image, int jpeg_quality = 95);

}  // namespace depthcue::io
