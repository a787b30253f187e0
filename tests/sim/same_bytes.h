// The synthetic cameras' tests: two images equal to the byte (size, channels and
// every pixel), for the determinism checks.
#pragma once

#include <cstddef>
#include <cstring>

#include "depthcue/image.h"

namespace depthcue::sim {

template <class T>
bool same_bytes(const Image<T>& a, const Image<T>& b) {
  if (a.width() != b.width() || a.height() != b.height() || a.channels() != b.channels()) return false;
  for (int y = 0; y < a.height(); ++y)
    if (std::memcmp(a.row(y), b.row(y), sizeof(T) * static_cast<std::size_t>(a.width()) * a.channels()) != 0)
      return false;
  return true;
}

}  // namespace depthcue::sim
