// The frame loop's processors (frame_processor.h): the GPU-resident path and
// the host path.
#include "depthcue/device/frame_processor.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstring>

#include "depthcue/backends.h"
#include "depthcue/stereo/stereo_image.h"
#include "depthcue/stereo/stereo_matcher.h"

#if defined(DEPTHCUE_WITH_STEREO_CV)
#include "depthcue/stereo/rectification_cv.h"
#endif
#if defined(DEPTHCUE_WITH_GPU_PATH)
#include "depthcue/cuda/camera/gpu_frame_path.h"
#endif

namespace depthcue::device {

using Clock = std::chrono::steady_clock;

namespace {

std::uint32_t to_us(double ms) { return ms <= 0 ? 0u : static_cast<std::uint32_t>(ms * 1000.0 + 0.5); }
double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

void copy_view(ImageView<const std::uint8_t> in, ImageU8* out) {
  out->resize(in.width, in.height, in.channels);
  const std::size_t row = static_cast<std::size_t>(in.width) * in.channels;
  for (int y = 0; y < in.height; ++y) std::memcpy(out->row(y), in.row(y), row);
}

stereo::SgmParams sgm_params(int max_disparity_px) {
  stereo::SgmParams p;
  p.num_disparities = max_disparity_px;
  return p;
}

// ---------------------------------------------------------------------------
// The host path: CPU remap, a named matcher, the backend's pipeline.
class HostProcessor final : public FrameProcessor {
 public:
  HostProcessor(std::unique_ptr<DepthCuePipeline> pipeline, std::string stereo)
      : pipeline_(std::move(pipeline)), stereo_(std::move(stereo)) {}
  const char* kind() const override { return "host"; }
  const char* backend() const override { return pipeline_->name(); }
  const char* matcher() const override { return matcher_ ? matcher_->name() : ""; }
  bool uses_gpu() const override { return std::strcmp(pipeline_->name(), "cuda") == 0 || stereo_ == "cuda"; }
  const FrameGeometry& geometry() const override { return geometry_; }
  void inject_fault() override { fault_ = true; }

  Status prepare(const FrameGeometry& g) override {
    if (g == geometry_) return Status::ok();
    if (Status s = pipeline_->configure(g.width, g.height); !s) return s;
    if (stereo_ != "none" && (!matcher_ || matcher_->params().num_disparities != g.max_disparity_px)) {
      Status s;
      auto m = stereo::make_stereo_matcher(stereo_, device_sgm_params(stereo_, g.max_disparity_px), &s);
      if (!m)
        return {s.code(), "stereo.max_disparity_px = " + std::to_string(g.max_disparity_px) + ": " + s.message()};
      matcher_ = std::move(m);
    }
    if (matcher_)
      if (Status s = matcher_->prepare(g.width, g.height); !s) return s;
    temporal_.reset();  // a new geometry (size, calibration) is a new sequence
    geometry_ = g;
    return Status::ok();
  }

  Status process(const FrameWork& w, FrameResult* out, std::vector<protocol::StageTiming>* stages) override {
    if (fault_) {
      fault_ = false;
      return {StatusCode::kInternal, "host path: injected fault"};
    }
    const capture::CapturedFrame& f = *w.frame;
    const bool pair = w.disparity == protocol::DisparitySource::kMatcher;
    if (pair && !matcher_) return {StatusCode::kFailedPrecondition, "host path: no stereo matcher"};
    // Rectify (both views only where the matcher needs the right one).
    auto t = Clock::now();
    ImageView<const std::uint8_t> left = f.left.cview(), right = f.right.cview();
    if (geometry_.maps) {
      if (Status s = remap_rgb_cpu(left, geometry_.maps->left_x, geometry_.maps->left_y, &rect_[0]); !s) return s;
      left = rect_[0].cview();
      if (pair) {
        if (Status s = remap_rgb_cpu(right, geometry_.maps->right_x, geometry_.maps->right_y, &rect_[1]); !s)
          return s;
        right = rect_[1].cview();
      }
    }
    stages->push_back({"rectify", to_us(ms_since(t))});
    // Stereo, then the temporal filter (its own stage) on the matcher's map.
    t = Clock::now();
    const char* stage = "stereo";
    ImageView<const float> disparity;
    if (pair) {
      if (Status s = matcher_->compute(stereo::StereoImage::from(left), stereo::StereoImage::from(right), &matched_);
          !s)
        return s;
      disparity = matched_.cview();
      if (w.temporal) {
        stages->push_back({"stereo", to_us(ms_since(t))});
        t = Clock::now();
        if (!temporal_on_) temporal_.reset();  // switched on: no history from before
        if (Status s = temporal_.set_params(w.temporal_params); !s) return {s.code(), "temporal." + s.message()};
        if (Status s = temporal_.apply(matched_.cview(), left, &filtered_); !s) return s;
        disparity = filtered_.cview();
        stage = "temporal";
      }
      temporal_on_ = w.temporal;
    } else if (w.disparity == protocol::DisparitySource::kGroundTruth) {
      disparity = f.ground_truth.cview();
    } else {
      if (none_.width() != f.left.width() || none_.height() != f.left.height()) {
        none_.resize(f.left.width(), f.left.height(), 1);
        none_.fill(-1.0f);
      }
      disparity = none_.cview();
    }
    stages->push_back({stage, to_us(ms_since(t))});
    // Depth cues.
    out->enhanced.resize(left.width, left.height, 3);
    if (w.want_refined) out->refined.resize(left.width, left.height, 1);
    FrameTimings timings;
    FrameInput in{left, disparity};
    FrameOutput fo{out->enhanced.view(), w.want_refined ? out->refined.view() : ImageView<float>{}};
    if (Status s = pipeline_->process(in, w.params, fo, &timings); !s) return s;
    for (int i = 0; i < timings.count; ++i) stages->push_back({timings.stages[i].name, to_us(timings.stages[i].ms)});
    if (w.want_rectified_left) copy_view(left, &out->rectified_left);
    if (w.want_matched && pair) {
      out->matched.resize(matched_.width(), matched_.height(), 1);
      for (int y = 0; y < matched_.height(); ++y)
        std::memcpy(out->matched.row(y), matched_.row(y), sizeof(float) * matched_.width());
    }
    return Status::ok();
  }

 private:
  std::unique_ptr<DepthCuePipeline> pipeline_;
  std::string stereo_;
  std::unique_ptr<stereo::StereoMatcher> matcher_;
  FrameGeometry geometry_;
  ImageU8 rect_[2];
  ImageF matched_, none_;
  TemporalDisparityFilter temporal_;  // the matcher's map -> filtered_
  ImageF filtered_;
  bool temporal_on_ = false;
  bool fault_ = false;
};

#if defined(DEPTHCUE_WITH_GPU_PATH)
// ---------------------------------------------------------------------------
// The GPU-resident path.
class GpuProcessor final : public FrameProcessor {
 public:
  GpuProcessor(std::unique_ptr<cuda::camera::GpuFramePath> path, bool matcher)
      : path_(std::move(path)), matcher_(matcher) {}
  const char* kind() const override { return "gpu"; }
  const char* backend() const override { return "cuda"; }
  const char* matcher() const override { return matcher_ ? "cuda" : ""; }
  bool uses_gpu() const override { return true; }
  const FrameGeometry& geometry() const override { return geometry_; }
  void inject_fault() override { path_->inject_fault(); }

  void pin(const void* data, std::size_t bytes) override {
    if (Status s = path_->register_host(data, bytes); !s)
      spdlog::warn("GPU path: pinning {} bytes: {} (that buffer is copied at lower speed)", bytes, s.message());
  }

  Status prepare(const FrameGeometry& g) override {
    if (g == geometry_) return Status::ok();
    if (Status s = path_->configure(g.width, g.height, sgm_params(g.max_disparity_px), g.maps.get()); !s) return s;
    geometry_ = g;
    return Status::ok();
  }

  Status process(const FrameWork& w, FrameResult* out, std::vector<protocol::StageTiming>* stages) override {
    const capture::CapturedFrame& f = *w.frame;
    const int width = f.left.width(), height = f.left.height();
    cuda::camera::GpuFrameInput in;
    in.left = f.left.cview();
    cuda::camera::DisparityMode mode = cuda::camera::DisparityMode::kNone;
    if (w.disparity == protocol::DisparitySource::kMatcher) {
      if (!matcher_) return {StatusCode::kFailedPrecondition, "GPU path: no stereo matcher"};
      mode = cuda::camera::DisparityMode::kMatcher;
      in.right = f.right.cview();
    } else if (w.disparity == protocol::DisparitySource::kGroundTruth) {
      mode = cuda::camera::DisparityMode::kGiven;
      in.disparity = f.ground_truth.cview();
    }
    // Output buffers keep their size from frame to frame: no allocation.
    out->enhanced.resize(width, height, 3);
    cuda::camera::GpuFrameOutput o;
    o.enhanced = out->enhanced.view();
    if (w.want_rectified_left) {
      out->rectified_left.resize(width, height, 3);
      o.rectified_left = out->rectified_left.view();
    }
    if (w.want_refined) {
      out->refined.resize(width, height, 1);
      o.refined = out->refined.view();
    }
    if (w.want_matched && mode == cuda::camera::DisparityMode::kMatcher) {
      out->matched.resize(width, height, 1);
      o.matched = out->matched.view();
    }
    // Every frame (a copy of the settings; the path starts the filter afresh when it
    // is switched on).
    if (Status s = path_->set_temporal_filter(w.temporal, w.temporal_params); !s)
      return {s.code(), "temporal." + s.message()};
    cuda::camera::GpuFrameTimes t;
    if (Status s = path_->process(in, mode, w.params, o, &t); !s) return s;
    stages->push_back({"upload", to_us(t.upload_ms)});
    stages->push_back({"rectify", to_us(t.rectify_ms)});
    stages->push_back({"stereo", to_us(t.stereo_ms)});
    stages->push_back({"cues", to_us(t.cues_ms)});
    stages->push_back({"download", to_us(t.download_ms)});
    stages->push_back({"gpu", to_us(t.total_ms)});
    return Status::ok();
  }

 private:
  std::unique_ptr<cuda::camera::GpuFramePath> path_;
  bool matcher_;
  FrameGeometry geometry_;
};
#endif

}  // namespace

stereo::SgmParams device_sgm_params(const std::string& stereo, int max_disparity_px) {
  stereo::SgmParams p = sgm_params(max_disparity_px);
  if (stereo == "opencv") {
    p.opencv.three_way = true;
    p.opencv.pad_left = true;
  }
  return p;
}

bool built_with_gpu_path() {
#if defined(DEPTHCUE_WITH_GPU_PATH)
  return true;
#else
  return false;
#endif
}

std::string resolve_stereo_backend(const std::string& name) {
  if (name != "auto") return name;
  Status s;
  if (stereo::make_stereo_matcher("cuda", sgm_params(128), &s)) return "cuda";
  if (stereo::make_stereo_matcher("opencv", sgm_params(128), &s)) return "opencv";
  return "reference";
}

ProcessorFactory make_processor_factory(const ProcessorChoice& choice, Status* status) {
  *status = Status::ok();
  ProcessorFactory f;
  const std::string stereo_name = choice.stereo.empty() ? "none" : choice.stereo;
  if (stereo_name != "none") {
    // Checks the name and the machine now (a cheap check: no buffers, no context).
    Status s;
    if (!stereo::make_stereo_matcher(stereo_name, sgm_params(choice.max_disparity_px), &s)) {
      *status = {s.code(), "--stereo " + stereo_name + ": " + s.message()};
      return f;
    }
  }
  Backend backend = choice.backend;
  if (backend == Backend::kAuto || backend == Backend::kCuda) {
    // Resolving "auto" needs to know whether CUDA works here; the pipeline itself
    // (a CUDA context, its tables) is made later, off the frame path.
#if defined(DEPTHCUE_WITH_GPU_PATH)
    const Status probe = cuda::camera::GpuFramePath::probe();
#else
    const Status probe(StatusCode::kUnavailable, "this build has no CUDA");
#endif
    if (probe.is_ok()) {
      backend = Backend::kCuda;
    } else if (backend == Backend::kCuda) {
      *status = {probe.code(), "--backend cuda: " + probe.message()};
      return f;
    } else {
      backend = Backend::kCpu;
    }
  }
#if defined(DEPTHCUE_WITH_GPU_PATH)
  if (backend == Backend::kCuda && (stereo_name == "cuda" || stereo_name == "none")) {
    const bool matcher = stereo_name == "cuda";
    f.describe = matcher ? "gpu-resident: rectify, cuda SGM and cuda depth cues on the GPU"
                         : "gpu-resident: rectify and cuda depth cues on the GPU (no matcher)";
    f.make = [matcher](Status* why) -> std::unique_ptr<FrameProcessor> {
      auto path = cuda::camera::GpuFramePath::create(why);
      if (!path) return nullptr;
      spdlog::info("GPU path on {}", path->device_name());
      return std::make_unique<GpuProcessor>(std::move(path), matcher);
    };
    f.reset_gpu = [] { return cuda::camera::GpuFramePath::reset_device(); };
    return f;
  }
#endif
  f.describe = std::string("host: ") + (stereo_name == "none" ? "no matcher" : stereo_name + " matcher") + ", " +
               to_string(backend) + " depth cues";
  f.make = [backend, stereo_name](Status* why) -> std::unique_ptr<FrameProcessor> {
    auto p = make_pipeline(backend, why);
    if (!p) return nullptr;
    return std::make_unique<HostProcessor>(std::move(p), stereo_name);
  };
  return f;
}

Status compute_device_maps(const stereo::StereoCalibration& c, std::shared_ptr<const stereo::RectificationMaps>* maps,
                           CameraModel* camera) {
  if (c.rectified) {
    maps->reset();
    *camera = c.camera_model();
    return Status::ok();
  }
#if defined(DEPTHCUE_WITH_STEREO_CV)
  auto m = std::make_shared<stereo::RectificationMaps>();
  if (Status s = stereo::compute_rectification(c, capture::kDeviceRectifyAlpha, m.get()); !s) return s;
  *camera = m->camera_model();
  *maps = std::move(m);
  return Status::ok();
#else
  return {StatusCode::kUnavailable, "calibration: this build cannot rectify (no OpenCV)"};
#endif
}

Status remap_rgb_cpu(ImageView<const std::uint8_t> in, const ImageF& map_x, const ImageF& map_y, ImageU8* out) {
  // The remap functions write into a StereoBuffer; lend it *out's storage.
  stereo::StereoBuffer b;
  b.type = stereo::PixelType::kRgb8;
  b.u8 = std::move(*out);
#if defined(DEPTHCUE_WITH_STEREO_CV)
  Status s = stereo::remap_cv(stereo::StereoImage::from(in), map_x, map_y, &b);
#else
  Status s = stereo::remap_reference(stereo::StereoImage::from(in), map_x, map_y, &b);
#endif
  *out = std::move(b.u8);
  return s;
}

}  // namespace depthcue::device
