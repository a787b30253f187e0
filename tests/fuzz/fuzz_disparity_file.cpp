// The disparity file formats (sdk/core io/disparity_file.h) as a ground-truth
// map or a saved disparity is read: PFM and PGM decode, then the stored values
// to px with the format's scale and missing value. Input: one byte that picks
// the format and the scale, then the file's bytes.
//
// Beyond "no crash": every px value is a finite disparity >= 0 or exactly
// missing (-1).
#include <cmath>
#include <cstdint>
#include <vector>

#include "depthcue/io/disparity_file.h"
#include "depthcue/pixel_formulas.h"
#include "fuzz_check.h"

namespace io = depthcue::io;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const bool pgm = data[0] & 1;
  const double scales[4] = {1.0, 4.0, 256.0, 0.5};
  const double scale = scales[(data[0] >> 1) & 3];
  const auto format = pgm ? io::pgm_disparity_format() : io::pfm_disparity_format();
  const std::vector<std::uint8_t> bytes(data + 1, data + size);
  depthcue::ImageF stored;
  if (!format->decode(bytes, pgm ? "fuzz.pgm" : "fuzz.pfm", &stored).is_ok()) return 0;
  DEPTHCUE_FUZZ_CHECK(stored.channels() == 1, "a disparity map has one channel");
  depthcue::ImageF px;
  const long long valid = io::stored_to_disparity(stored.cview(), scale, format->default_missing(), &px);
  DEPTHCUE_FUZZ_CHECK(px.width() == stored.width() && px.height() == stored.height(), "same size");
  long long counted = 0;
  for (int y = 0; y < px.height(); ++y)
    for (int x = 0; x < px.width(); ++x) {
      const float d = px.at(x, y);
      DEPTHCUE_FUZZ_CHECK(d == depthcue::px::kMissing || (std::isfinite(d) && d >= 0),
                          "a disparity is finite and >= 0, or missing");
      if (d != depthcue::px::kMissing) ++counted;
    }
  DEPTHCUE_FUZZ_CHECK(counted == valid, "the valid count is the number of valid pixels");
  return 0;
}
