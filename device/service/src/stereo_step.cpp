// The stereo step of the frame loop: a depthcue_stereo backend ("opencv",
// "reference", "cuda") behind the StereoStep interface, chosen by depthcued's
// --stereo option. Without it (or in a build without sdk/stereo) there is no
// matcher: the loop uses the source's ground truth and says so in every frame
// header and in the statistics (disparity_source).
#include <spdlog/spdlog.h>

#include "depthcue/device/frame_loop.h"

#if defined(DEPTHCUE_WITH_STEREO)
#include "depthcue/stereo/stereo_matcher.h"
#endif

namespace depthcue::device {

#if defined(DEPTHCUE_WITH_STEREO)
namespace {

class MatcherStep final : public StereoStep {
 public:
  MatcherStep(std::string backend, std::unique_ptr<stereo::StereoMatcher> m, int num_disparities)
      : backend_(std::move(backend)), matcher_(std::move(m)), num_disparities_(num_disparities) {}
  const char* name() const override { return matcher_->name(); }
  Status compute(ImageView<const std::uint8_t> left, ImageView<const std::uint8_t> right,
                 const protocol::StereoSettings& settings, ImageF& disparity) override {
    if (settings.max_disparity_px != num_disparities_) {
      // A reconfiguration: a new matcher for the new search range.
      stereo::SgmParams p = matcher_->params();
      p.num_disparities = settings.max_disparity_px;
      Status s;
      auto m = stereo::make_stereo_matcher(backend_, p, &s);
      if (!m) return {s.code(), "stereo.max_disparity_px = " + std::to_string(settings.max_disparity_px) + ": " + s.message()};
      matcher_ = std::move(m);
      num_disparities_ = settings.max_disparity_px;
    }
    return matcher_->compute(stereo::StereoImage::from(left), stereo::StereoImage::from(right), &disparity);
  }

 private:
  std::string backend_;
  std::unique_ptr<stereo::StereoMatcher> matcher_;
  int num_disparities_;
};

}  // namespace
#endif

bool built_with_stereo() {
#if defined(DEPTHCUE_WITH_STEREO)
  return true;
#else
  return false;
#endif
}

std::unique_ptr<StereoStep> make_stereo_step(const std::string& backend, int max_disparity_px, Status* status) {
  *status = Status::ok();
  if (backend.empty() || backend == "none") return nullptr;
#if defined(DEPTHCUE_WITH_STEREO)
  stereo::SgmParams p;
  p.num_disparities = max_disparity_px;
  auto m = stereo::make_stereo_matcher(backend, p, status);
  if (!m) {
    *status = {status->code(), "--stereo " + backend + ": " + status->message()};
    return nullptr;
  }
  spdlog::info("stereo: {} matcher, {} disparities", m->name(), max_disparity_px);
  return std::make_unique<MatcherStep>(backend, std::move(m), max_disparity_px);
#else
  (void)max_disparity_px;
  *status = {StatusCode::kUnavailable, "--stereo " + backend + ": this build has no stereo matcher (sdk/stereo)"};
  return nullptr;
#endif
}

}  // namespace depthcue::device
