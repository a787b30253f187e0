// The PGM/PPM reader (sdk/core io/pnm.h): binary and ASCII, 8 and 16 bit.
// Input: the file's bytes.
//
// Beyond "no crash": every sample is within maxval, and an accepted image
// encodes (binary) and decodes again to the same samples.
#include <cstdint>
#include <cstring>
#include <vector>

#include "depthcue/io/pnm.h"
#include "fuzz_check.h"

namespace io = depthcue::io;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  io::PnmImage img;
  if (!io::decode_pnm(data, size, "fuzz.pnm", &img).is_ok()) return 0;
  const auto& px = img.pixels;
  DEPTHCUE_FUZZ_CHECK(px.width() > 0 && px.height() > 0, "a decoded PGM/PPM has pixels");
  DEPTHCUE_FUZZ_CHECK(img.channels() == 1 || img.channels() == 3, "1 or 3 channels");
  DEPTHCUE_FUZZ_CHECK(img.maxval >= 1 && img.maxval <= 65535, "maxval in range");
  const std::size_t n = static_cast<std::size_t>(px.width()) * px.channels();
  for (int y = 0; y < px.height(); ++y)
    for (std::size_t i = 0; i < n; ++i) DEPTHCUE_FUZZ_CHECK(px.row(y)[i] <= img.maxval, "sample <= maxval");
  std::vector<std::uint8_t> bytes;
  DEPTHCUE_FUZZ_CHECK(io::encode_pnm(px.cview(), img.maxval, &bytes).is_ok(), "a decoded PGM/PPM encodes");
  io::PnmImage back;
  DEPTHCUE_FUZZ_CHECK(io::decode_pnm(bytes.data(), bytes.size(), "again.pnm", &back).is_ok(),
                      "an encoded PGM/PPM decodes");
  DEPTHCUE_FUZZ_CHECK(back.maxval == img.maxval && back.pixels.width() == px.width() &&
                          back.pixels.height() == px.height() && back.channels() == img.channels(),
                      "same size after a round trip");
  for (int y = 0; y < px.height(); ++y)
    DEPTHCUE_FUZZ_CHECK(std::memcmp(px.row(y), back.pixels.row(y), n * sizeof(std::uint16_t)) == 0,
                        "same samples after a round trip");
  return 0;
}
