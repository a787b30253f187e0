// The JPEG decoder (sdk/codec jpeg.h, libjpeg-turbo's TurboJPEG underneath) as
// the host SDK decodes a frame: to RGB and to grey. Input: one byte that picks
// the channel count, then the JPEG stream.
//
// Beyond "no crash": a failed decode leaves the image empty; a successful one
// has the channels asked for.
#include <cstdint>

#include "depthcue/codec/jpeg.h"
#include "fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const int channels = (data[0] & 1) ? 3 : 1;
  static depthcue::codec::JpegDecoder decoder;  // reused across frames, as the SDK does
  depthcue::ImageU8 out;
  const depthcue::Status s = decoder.decode(data + 1, size - 1, channels, out);
  if (s.is_ok()) {
    DEPTHCUE_FUZZ_CHECK(out.width() > 0 && out.height() > 0 && out.channels() == channels,
                        "a decoded JPEG has pixels and the channels asked for");
  } else {
    DEPTHCUE_FUZZ_CHECK(out.empty(), "a failed decode leaves the image empty");
  }
  return 0;
}
