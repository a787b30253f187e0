// Disparity files with scale and missing value. See depthcue/io/disparity_file.h.
#include "depthcue/io/disparity_file.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "depthcue/io/file.h"
#include "depthcue/io/pfm.h"
#include "depthcue/io/pnm.h"
#include "depthcue/pixel_formulas.h"

namespace depthcue::io {
namespace {

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

class PfmDisparity final : public DisparityFormat {
 public:
  const char* name() const override { return "PFM"; }
  std::vector<std::string> extensions() const override { return {".pfm"}; }
  bool integer_samples() const override { return false; }
  double default_missing() const override { return std::numeric_limits<double>::infinity(); }
  Status decode(const std::vector<std::uint8_t>& bytes, const std::string& name,
                ImageF* stored) const override {
    if (Status s = decode_pfm(bytes.data(), bytes.size(), name, stored); !s) return s;
    if (stored->channels() != 1)
      return {StatusCode::kBadFormat, name + ": a 3-channel PFM (PF) is not a disparity map; expected 'Pf'"};
    return Status::ok();
  }
  Status encode(ImageView<const float> stored, int, std::vector<std::uint8_t>* bytes) const override {
    return encode_pfm(stored, Endian::kLittle, bytes);
  }
};

class PgmDisparity final : public DisparityFormat {
 public:
  const char* name() const override { return "PGM"; }
  std::vector<std::string> extensions() const override { return {".pgm"}; }
  bool integer_samples() const override { return true; }
  double default_missing() const override { return 0.0; }
  Status decode(const std::vector<std::uint8_t>& bytes, const std::string& name,
                ImageF* stored) const override {
    PnmImage img;
    if (Status s = decode_pnm(bytes.data(), bytes.size(), name, &img); !s) return s;
    if (img.channels() != 1)
      return {StatusCode::kBadFormat, name + ": a colour PPM is not a disparity map; expected a grey PGM"};
    samples_to_stored(img.pixels.cview(), stored);
    return Status::ok();
  }
  Status encode(ImageView<const float> stored, int bits, std::vector<std::uint8_t>* bytes) const override {
    if (bits == 8) return encode_pnm(stored_to_samples8(stored).cview(), bytes);
    return encode_pnm(stored_to_samples16(stored).cview(), 65535, bytes);
  }
};

}  // namespace

void samples_to_stored(ImageView<const std::uint16_t> samples, ImageF* stored) {
  stored->resize(samples.width, samples.height, 1);
  for (int y = 0; y < samples.height; ++y) {
    const std::uint16_t* s = samples.row(y);
    float* d = stored->row(y);
    for (int x = 0; x < samples.width; ++x) d[x] = s[x];
  }
}

ImageU8 stored_to_samples8(ImageView<const float> stored) {
  ImageU8 img(stored.width, stored.height, 1);
  for (int y = 0; y < stored.height; ++y)
    for (int x = 0; x < stored.width; ++x) img.at(x, y) = static_cast<std::uint8_t>(stored.at(x, y));
  return img;
}

Image<std::uint16_t> stored_to_samples16(ImageView<const float> stored) {
  Image<std::uint16_t> img(stored.width, stored.height, 1);
  for (int y = 0; y < stored.height; ++y)
    for (int x = 0; x < stored.width; ++x) img.at(x, y) = static_cast<std::uint16_t>(stored.at(x, y));
  return img;
}

std::shared_ptr<const DisparityFormat> pfm_disparity_format() { return std::make_shared<PfmDisparity>(); }
std::shared_ptr<const DisparityFormat> pgm_disparity_format() { return std::make_shared<PgmDisparity>(); }

Status check_coding(const DisparityCoding& c) {
  if (!std::isfinite(c.scale) || !(c.scale > 0))
    return {StatusCode::kInvalidArgument,
            "disparity scale = " + num(c.scale) + " must be a finite number > 0 (d = stored / scale)"};
  if (c.bits != 8 && c.bits != 16)
    return {StatusCode::kInvalidArgument, "disparity bits = " + std::to_string(c.bits) + " must be 8 or 16"};
  return Status::ok();
}

long long stored_to_disparity(ImageView<const float> stored, double scale, double missing, ImageF* px) {
  px->resize(stored.width, stored.height, 1);
  const double inv = 1.0 / scale;
  long long valid = 0;
  for (int y = 0; y < stored.height; ++y) {
    const float* s = stored.row(y);
    float* d = px->row(y);
    for (int x = 0; x < stored.width; ++x) {
      const float v = s[x * stored.channels];
      if (!std::isfinite(v) || static_cast<double>(v) == missing) {
        d[x] = px::kMissing;
        continue;
      }
      // A scale below 1 can take a finite stored value beyond float's range
      // (3e38 / 0.5): that is no disparity either, not an infinite one.
      const double dd = v * inv;
      const float dv = std::fabs(dd) <= std::numeric_limits<float>::max() ? static_cast<float>(dd) : -1.0f;
      if (dv < 0.0f) {
        d[x] = px::kMissing;
        continue;
      }
      d[x] = dv;
      ++valid;
    }
  }
  return valid;
}

DisparityFiles::DisparityFiles() {
  add(pfm_disparity_format());
  add(pgm_disparity_format());
}

void DisparityFiles::add(std::shared_ptr<const DisparityFormat> format) {
  if (format) formats_.push_back(std::move(format));
}

const DisparityFormat* DisparityFiles::find(const std::string& path) const {
  const std::string ext = lower_extension(path);
  for (auto it = formats_.rbegin(); it != formats_.rend(); ++it)
    for (const auto& e : (*it)->extensions())
      if (e == ext) return it->get();
  return nullptr;
}

std::string DisparityFiles::describe() const {
  std::string s;
  for (const auto& f : formats_) {
    std::string exts;
    for (const auto& e : f->extensions()) exts += (exts.empty() ? "" : ", ") + e;
    s += (s.empty() ? "" : ", ") + std::string(f->name()) + " (" + exts + ")";
  }
  return s;
}

Status DisparityFiles::load(const std::string& path, const DisparityCoding& coding, ImageF* disparity_px) const {
  if (Status s = check_coding(coding); !s) return {s.code(), path + ": " + s.message()};
  const DisparityFormat* f = find(path);
  if (!f)
    return {StatusCode::kInvalidArgument,
            path + ": unknown disparity file type '" + lower_extension(path) + "' (known: " + describe() + ")"};
  std::vector<std::uint8_t> bytes;
  if (Status s = read_file(path, &bytes); !s) return s;
  ImageF stored;
  if (Status s = f->decode(bytes, path, &stored); !s) return s;
  stored_to_disparity(stored.cview(), coding.scale, coding.missing.value_or(f->default_missing()), disparity_px);
  return Status::ok();
}

Status DisparityFiles::encode(const std::string& path, ImageView<const float> disparity_px,
                              const DisparityCoding& coding, std::vector<std::uint8_t>* bytes) const {
  if (Status s = check_coding(coding); !s) return {s.code(), path + ": " + s.message()};
  const DisparityFormat* f = find(path);
  if (!f)
    return {StatusCode::kInvalidArgument,
            path + ": unknown disparity file type '" + lower_extension(path) + "' (known: " + describe() + ")"};
  if (disparity_px.empty() || disparity_px.channels != 1)
    return {StatusCode::kInvalidArgument, path + ": the disparity map must be a non-empty 1-channel image"};
  const double missing = coding.missing.value_or(f->default_missing());
  const bool integer = f->integer_samples();
  const double max_stored = integer ? (coding.bits == 8 ? 255.0 : 65535.0) : 3.4e38;
  if (integer && !(missing >= 0 && missing <= max_stored && missing == std::floor(missing)))
    return {StatusCode::kInvalidArgument, path + ": missing value " + num(missing) + " is not an integer in 0.." +
                                              num(max_stored) + " (" + f->name() + ", " +
                                              std::to_string(coding.bits) + " bit)"};
  ImageF stored(disparity_px.width, disparity_px.height, 1);
  for (int y = 0; y < disparity_px.height; ++y) {
    const float* d = disparity_px.row(y);
    float* s = stored.row(y);
    for (int x = 0; x < disparity_px.width; ++x) {
      if (!px::is_valid_disparity(d[x])) {
        s[x] = static_cast<float>(missing);
        continue;
      }
      double v = static_cast<double>(d[x]) * coding.scale;
      if (integer) v = std::floor(v + 0.5);
      if (v > max_stored)
        return {StatusCode::kInvalidArgument,
                path + ": disparity " + num(d[x]) + " px at (" + std::to_string(x) + ", " + std::to_string(y) +
                    ") times scale " + num(coding.scale) + " does not fit " + f->name() +
                    (integer ? " " + std::to_string(coding.bits) + "-bit samples" : std::string(" float32")) +
                    " (at most " + num(max_stored) + ")"};
      s[x] = static_cast<float>(v);
    }
  }
  if (Status s = f->encode(stored.cview(), coding.bits, bytes); !s) return {s.code(), path + ": " + s.message()};
  return Status::ok();
}

Status DisparityFiles::save(const std::string& path, ImageView<const float> disparity_px,
                            const DisparityCoding& coding) const {
  std::vector<std::uint8_t> bytes;
  if (Status s = encode(path, disparity_px, coding, &bytes); !s) return s;
  return write_file_atomically(path, bytes);
}

}  // namespace depthcue::io
