// The stereo step of the frame loop. Until depthcue_stereo (sdk/stereo) provides
// a matcher, a build has none: the loop uses the source's ground truth (and says
// so in every frame header and in the statistics: disparity_source).
#include "depthcue/device/frame_loop.h"

namespace depthcue::device {

std::unique_ptr<StereoStep> make_stereo_step(Status* note) {
  *note = {StatusCode::kUnavailable,
           "no stereo matcher in this build (sdk/stereo): disparity from the source's ground truth"};
  return nullptr;
}

}  // namespace depthcue::device
