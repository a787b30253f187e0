// Private: helpers shared by the stage launchers (argument checks, the grid of a
// level).
#pragma once

#include <string>

#include "depthcue/cuda/stages.h"
#include "depthcue/params.h"
#include "depthcue/status.h"

namespace depthcue::cuda::detail {

inline Status check_geometry(const PlaneGeometry& g, const char* stage) {
  if (g.width <= 0 || g.height <= 0 || g.pitch < g.width)
    return {StatusCode::kInvalidArgument,
            std::string(stage) + ": plane geometry " + std::to_string(g.width) + "x" +
                std::to_string(g.height) + " pitch " + std::to_string(g.pitch) +
                " is invalid (sizes must be positive, pitch >= width)"};
  return Status::ok();
}

inline Status check_level(int level, const char* stage) {
  if (level < 0 || level >= kMaxLevels)
    return {StatusCode::kInvalidArgument, std::string(stage) + ": level = " + std::to_string(level) +
                                              " is out of range [0, " +
                                              std::to_string(kMaxLevels - 1) + "]"};
  return Status::ok();
}

inline Status null_plane(const char* stage, const char* which) {
  return {StatusCode::kInvalidArgument, std::string(stage) + ": " + which + " is null"};
}

// Threads of a level kernel: 32 consecutive pixels of a row by kLevelRows rows.
constexpr int kLevelCols = 32;
constexpr int kLevelRows = 8;

// Rows of a level are visited by residue class: at spacing s the taps of row y lie
// on rows y + k s, so a block takes kLevelRows rows of one class (y, y + s, ...,
// y + 7 s) and its taps touch 12 rows instead of 8 + 4 s. Row slot j maps to
// class j / R, index j % R, where R = ceil(height / s).
struct LevelRows {
  int spacing;
  int per_class;  // R
  int slots;      // R * spacing
};
inline LevelRows level_rows(int height, int level) {
  const int s = 1 << level;
  const int r = (height + s - 1) / s;
  return {s, r, r * s};
}

}  // namespace depthcue::cuda::detail
