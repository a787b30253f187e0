#include "depthcue/device/content_hash.h"

#include <algorithm>

namespace depthcue::device {

std::uint64_t content_sample_hash(ImageView<const std::uint8_t> image) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  if (image.empty() || image.channels <= 0) return h;
  const int nx = std::min(kContentHashColumns, image.width);
  const int ny = std::min(kContentHashRows, image.height);
  for (int j = 0; j < ny; ++j) {
    const int y = static_cast<int>((2LL * j + 1) * image.height / (2LL * ny));
    const std::uint8_t* row = image.row(y);
    for (int i = 0; i < nx; ++i) {
      const int x = static_cast<int>((2LL * i + 1) * image.width / (2LL * nx));
      const std::uint8_t* px = row + static_cast<std::size_t>(x) * image.channels;
      for (int c = 0; c < image.channels; ++c) {
        h ^= px[c];
        h *= 0x100000001b3ull;
      }
    }
  }
  return h;
}

}  // namespace depthcue::device
