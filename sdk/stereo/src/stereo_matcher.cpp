// The stereo backend registry and the reference backend.
#include "depthcue/stereo/stereo_matcher.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <mutex>

#include "depthcue/stereo/sgm_reference.h"

namespace depthcue::stereo {
namespace {

struct Registry {
  std::mutex mutex;
  std::map<std::string, StereoMatcherFactory, std::less<>> factories;
};
Registry& registry() {
  static Registry r;  // constructed on first use (also from other libraries' static initialisers)
  return r;
}

class ReferenceMatcher final : public StereoMatcher {
 public:
  explicit ReferenceMatcher(const SgmParams& p) : params_(p) {}
  const char* name() const override { return "reference"; }
  const SgmParams& params() const override { return params_; }
  Status prepare(int, int) override { return Status::ok(); }

 protected:
  Status match(const StereoImage& left, const StereoImage& right, ImageView<float> disparity,
               ImageView<float> confidence, double*) override {
    ImageF d, c;
    if (Status s = ref::compute(left, right, params_, &d, confidence.empty() ? nullptr : &c); !s) return s;
    for (int y = 0; y < left.height; ++y) {
      std::copy_n(d.row(y), left.width, disparity.row(y));
      if (!confidence.empty()) std::copy_n(c.row(y), left.width, confidence.row(y));
    }
    return Status::ok();
  }

 private:
  SgmParams params_;
};

}  // namespace

Status StereoMatcher::compute(const StereoImage& left, const StereoImage& right, ImageView<float> disparity,
                              ImageView<float> confidence, MatchTimings* timings) {
  const auto t0 = std::chrono::steady_clock::now();
  if (Status s = check_stereo_pair(left, right, name()); !s) return s;
  if (Status s = check_outputs(left, disparity, confidence, name()); !s) return s;
  double device_ms = 0;
  if (Status s = match(left, right, disparity, confidence, timings ? &device_ms : nullptr); !s) return s;
  if (timings) {
    timings->total_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    timings->device_ms = device_ms;
  }
  return Status::ok();
}

Status StereoMatcher::compute(const StereoImage& left, const StereoImage& right, ImageF* disparity,
                              ImageF* confidence, MatchTimings* timings) {
  if (left.empty()) return {StatusCode::kInvalidArgument, std::string(name()) + ": the left image is empty"};
  disparity->resize(left.width, left.height, 1);
  ImageView<float> cv;
  if (confidence) {
    confidence->resize(left.width, left.height, 1);
    cv = confidence->view();
  }
  return compute(left, right, disparity->view(), cv, timings);
}

Status check_outputs(const StereoImage& left, ImageView<float> disparity, ImageView<float> confidence,
                     const char* what) {
  auto bad = [&](const char* which, ImageView<float> v) -> Status {
    return {StatusCode::kInvalidArgument, std::string(what) + ": the " + which + " map is " +
                                              std::to_string(v.width) + "x" + std::to_string(v.height) + "x" +
                                              std::to_string(v.channels) + ", the images " +
                                              std::to_string(left.width) + "x" + std::to_string(left.height) +
                                              " (one channel expected)"};
  };
  if (disparity.empty() || !disparity.same_size(left.width, left.height) || disparity.channels != 1)
    return bad("disparity", disparity);
  if (!confidence.empty() && (!confidence.same_size(left.width, left.height) || confidence.channels != 1))
    return bad("confidence", confidence);
  return Status::ok();
}

std::unique_ptr<StereoMatcher> make_reference_matcher(const SgmParams& params, Status* status) {
  *status = validate(params);
  if (!status->is_ok()) return nullptr;
  return std::make_unique<ReferenceMatcher>(params);
}

bool register_stereo_backend(const char* name, StereoMatcherFactory factory) {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.factories[name] = factory;
  return true;
}

std::vector<std::string> stereo_backends() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  std::vector<std::string> names{"reference"};
  for (const auto& [n, f] : r.factories)
    if (n != "reference") names.push_back(n);
  std::sort(names.begin(), names.end());
  return names;
}

std::unique_ptr<StereoMatcher> make_stereo_matcher(std::string_view name, const SgmParams& params, Status* status) {
  if (name == "reference") return make_reference_matcher(params, status);
  StereoMatcherFactory f = nullptr;
  {
    Registry& r = registry();
    std::lock_guard<std::mutex> lock(r.mutex);
    auto it = r.factories.find(name);
    if (it != r.factories.end()) f = it->second;
  }
  if (f) {
    auto m = f(params, status);
    if (!m && status->is_ok()) *status = {StatusCode::kInternal, std::string(name) + ": the backend made nothing"};
    return m;
  }
  if (name == "cuda" || name == "opencv") {
    *status = {StatusCode::kUnavailable,
               "stereo backend " + std::string(name) + " is not in this build (" +
                   (name == "cuda" ? "configured without CUDA, or depthcue::stereo_all not linked"
                                   : "configured without OpenCV, or depthcue::stereo_all not linked") +
                   ")"};
    return nullptr;
  }
  std::string known;
  for (const auto& n : stereo_backends()) known += (known.empty() ? "" : ", ") + n;
  *status = {StatusCode::kInvalidArgument,
             "backend = \"" + std::string(name) + "\" is not a stereo backend (known: " + known + ")"};
  return nullptr;
}

}  // namespace depthcue::stereo
