// depthcue: the synthetic stereo camera, a procedurally generated street scene.
//
// CONTRACT (written by the lead; the sim component implements it and may extend it,
// keeping these names): a textured road, kerbs, house fronts and boxes at several
// depths and a ball rolling and bouncing (the paper's search-and-find study),
// rendered for a rectified left and right camera of known focal length and
// baseline, with the exact ground-truth disparity of the left view. Deterministic:
// the same config and frame index give the same bytes.
//
// Thread-safety: render() is const and reentrant; one StreetScene may serve several
// threads rendering different frames.
#pragma once

#include <cstdint>
#include <memory>

#include "depthcue/image.h"
#include "depthcue/status.h"

namespace depthcue::sim {

struct StreetSceneConfig {
  int width = 1280;                 ///< px, [64, 8192]
  int height = 720;                 ///< px, [48, 8192]
  double fps = 30.0;                ///< frames per second of scene time, (0, 1000]
  std::uint64_t seed = 1;           ///< texture and layout seed
  float focal_length_px = 0.0f;     ///< 0 = automatic: a 70 degree horizontal field of view
  float baseline_m = 0.12f;         ///< (0, 10] m
};

/// Checks the ranges above; names the bad field.
Status validate(const StreetSceneConfig& c);

/// One rendered stereo frame. Buffers are owned by the caller and reused.
struct StereoFrame {
  ImageU8 left;              ///< 8-bit sRGB, 3 channels
  ImageU8 right;             ///< 8-bit sRGB, 3 channels
  ImageF ground_truth;       ///< left-view disparity in px (right x = left x - d); -1 = none (sky at infinity is 0)
  std::int64_t index = 0;    ///< frame index
  double scene_time_s = 0;   ///< index / fps
};

class StreetScene {
 public:
  explicit StreetScene(const StreetSceneConfig& config);  ///< throws Error(kInvalidArgument) on a bad config
  const StreetSceneConfig& config() const;
  float focal_length_px() const;  ///< the resolved focal length
  /// Renders frame `index` into `out` (resizing its buffers only when the size changes).
  void render(std::int64_t index, StereoFrame& out) const;

 private:
  struct Impl;
  StreetSceneConfig config_;
  float focal_px_ = 0.0f;
  // Implementation-defined state (layout, textures) is created in the constructor.
  std::shared_ptr<const Impl> impl_;
};

}  // namespace depthcue::sim
