// depthcue: disparity maps in files, with their scale and missing value.
//
// A disparity file stores a value v per pixel; the disparity in px is
//   d = v / scale          (KITTI 16-bit PNG: scale 256; Middlebury 2003 8-bit: 4;
//                           PFM: 1)
// and one stored value means "missing" (KITTI and Middlebury PNG/PGM: 0; PFM: inf).
// Loading maps missing values, non-finite values and negative disparities to the
// pipeline's missing value, px::kMissing (-1, see pixel_formulas.h). Saving maps
// every missing disparity (< 0 or non-finite) to the file's missing value; integer
// formats round d * scale to the nearest integer, and a disparity that does not fit
// the sample range is an error naming the file and the pixel (never a clamp).
// Note that with missing = 0, a valid disparity that rounds to 0 reads back as
// missing: that is the convention of those files.
//
// DisparityFiles picks the format by the file name's extension. Its default
// formats are OpenCV-free: PFM (.pfm) and PGM (.pgm, 8 or 16 bit). The OpenCV
// part adds PNG (depthcue/io/cv/disparity_png.h: cv_disparity_files()).
//
// Thread-safety: formats and DisparityFiles are immutable once built; load/save
// are reentrant.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::io {

struct DisparityCoding {
  /// d = stored / scale. Finite and > 0.
  double scale = 1.0;
  /// The stored value that means "missing"; unset: the format's own (PFM: inf,
  /// PGM/PNG: 0). Non-finite stored values are always missing.
  std::optional<double> missing;
  /// Integer formats (PGM, PNG): bits per sample when saving, 8 or 16.
  int bits = 16;
};

/// One file format. Stored values are exchanged as float (integers are exact up
/// to 2^24).
class DisparityFormat {
 public:
  virtual ~DisparityFormat() = default;
  virtual const char* name() const = 0;
  /// Lower-case extensions with the dot, e.g. {".pfm"}.
  virtual std::vector<std::string> extensions() const = 0;
  /// True for formats with integer samples (rounding and range apply on save).
  virtual bool integer_samples() const = 0;
  /// The stored value that means missing when DisparityCoding::missing is unset.
  virtual double default_missing() const = 0;
  /// Decodes the stored values (one channel); `name` starts every error message.
  virtual Status decode(const std::vector<std::uint8_t>& bytes, const std::string& name,
                        ImageF* stored) const = 0;
  /// Encodes stored values (already scaled and rounded, one channel). `bits` as in
  /// DisparityCoding (ignored by float formats).
  virtual Status encode(ImageView<const float> stored, int bits, std::vector<std::uint8_t>* bytes) const = 0;
};

/// For integer formats: samples (8/16-bit, one channel) to stored float values,
/// and stored values (already rounded and in range) to 8- or 16-bit samples.
void samples_to_stored(ImageView<const std::uint16_t> samples, ImageF* stored);
ImageU8 stored_to_samples8(ImageView<const float> stored);
Image<std::uint16_t> stored_to_samples16(ImageView<const float> stored);

/// PFM, float32, one channel (a 3-channel PFM is rejected as not a disparity map).
std::shared_ptr<const DisparityFormat> pfm_disparity_format();
/// PGM, 8 or 16 bit, one channel.
std::shared_ptr<const DisparityFormat> pgm_disparity_format();

class DisparityFiles {
 public:
  /// PFM and PGM.
  DisparityFiles();
  /// Adds a format; it takes precedence over earlier ones for its extensions.
  void add(std::shared_ptr<const DisparityFormat> format);
  /// The format for `path`'s extension, or null.
  const DisparityFormat* find(const std::string& path) const;
  /// "PFM (.pfm), PGM (.pgm)", for error messages.
  std::string describe() const;

  /// Reads `path` and converts to px (missing = -1). Errors name the file.
  Status load(const std::string& path, const DisparityCoding& coding, ImageF* disparity_px) const;
  /// Converts px to stored values and encodes for `path`'s format (not written).
  Status encode(const std::string& path, ImageView<const float> disparity_px, const DisparityCoding& coding,
                std::vector<std::uint8_t>* bytes) const;
  /// encode() + write_file_atomically().
  Status save(const std::string& path, ImageView<const float> disparity_px, const DisparityCoding& coding) const;

 private:
  std::vector<std::shared_ptr<const DisparityFormat>> formats_;
};

/// Checks a coding (scale finite and > 0, bits 8 or 16); the message names the field.
Status check_coding(const DisparityCoding& coding);

/// Stored values -> px: missing, non-finite and negative -> -1.
/// Returns the number of valid pixels.
long long stored_to_disparity(ImageView<const float> stored, double scale, double missing, ImageF* px);

}  // namespace depthcue::io
