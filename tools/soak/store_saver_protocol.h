// depthcue-soak: what the soak and depthcue-soak-store-saver agree on: the focus
// distances a setter sets (so that a loaded file can be told to hold one of them).
#pragma once

#include <cmath>
#include <cstdint>

namespace depthcue::soak::store_saver {

/// The i-th focus distance a setter sets: 1.00, 1.25, ... 9.75 m, again and again
/// (the seed save sets 2.5 m, one of them).
inline float focus_value(std::uint64_t i) { return 1.0f + 0.25f * static_cast<float>(i % 36); }
inline bool is_focus_value(float f) {
  const float k = (f - 1.0f) / 0.25f;
  return k >= -0.001f && k <= 35.001f && std::fabs(k - std::round(k)) < 0.001f;
}

}  // namespace depthcue::soak::store_saver
