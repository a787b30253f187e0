// The PFM reader (sdk/core io/pfm.h): Middlebury's ground truth and our own
// disparity dumps. Input: the file's bytes.
//
// Beyond "no crash": an accepted image encodes and decodes again to the same
// size and the same bits.
#include <cstdint>
#include <cstring>
#include <vector>

#include "depthcue/io/pfm.h"
#include "fuzz_check.h"

namespace io = depthcue::io;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  depthcue::ImageF img;
  if (!io::decode_pfm(data, size, "fuzz.pfm", &img).is_ok()) return 0;
  DEPTHCUE_FUZZ_CHECK(img.width() > 0 && img.height() > 0, "a decoded PFM has pixels");
  DEPTHCUE_FUZZ_CHECK(img.channels() == 1 || img.channels() == 3, "1 or 3 channels");
  for (io::Endian e : {io::Endian::kLittle, io::Endian::kBig}) {
    std::vector<std::uint8_t> bytes;
    DEPTHCUE_FUZZ_CHECK(io::encode_pfm(img.cview(), e, &bytes).is_ok(), "a decoded PFM encodes");
    depthcue::ImageF back;
    DEPTHCUE_FUZZ_CHECK(io::decode_pfm(bytes.data(), bytes.size(), "again.pfm", &back).is_ok(),
                        "an encoded PFM decodes");
    DEPTHCUE_FUZZ_CHECK(back.width() == img.width() && back.height() == img.height() &&
                            back.channels() == img.channels(),
                        "same size after a round trip");
    const std::size_t row = sizeof(float) * static_cast<std::size_t>(img.width()) * img.channels();
    for (int y = 0; y < img.height(); ++y)
      DEPTHCUE_FUZZ_CHECK(std::memcmp(img.row(y), back.row(y), row) == 0, "same bits after a round trip");
  }
  return 0;
}
