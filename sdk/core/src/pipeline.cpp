#include "depthcue/pipeline.h"

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "depthcue/cpu_reference.h"
#include "depthcue/fill_median.h"

namespace depthcue {

Status parse_backend(std::string_view text, Backend* out) {
  if (text == "cpu") *out = Backend::kCpu;
  else if (text == "cuda") *out = Backend::kCuda;
  else if (text == "auto") *out = Backend::kAuto;
  else
    return {StatusCode::kInvalidArgument,
            "backend '" + std::string(text) + "' is not one of cpu, cuda, auto"};
  return Status::ok();
}

const char* to_string(Backend b) {
  switch (b) {
    case Backend::kCpu: return "cpu";
    case Backend::kCuda: return "cuda";
    case Backend::kAuto: return "auto";
  }
  return "?";
}

std::string FrameTimings::to_string() const {
  std::string s;
  char buf[96];
  for (int i = 0; i < count; ++i) {
    std::snprintf(buf, sizeof buf, "%s%s %.2f ms", i ? ", " : "", stages[i].name, stages[i].ms);
    s += buf;
  }
  std::snprintf(buf, sizeof buf, "%stotal %.2f ms", count ? "; " : "", total_ms);
  return s + buf;
}

Status check_frame(const FrameInput& in, const FrameOutput& out) {
  if (in.rgb.empty()) return {StatusCode::kInvalidArgument, "input image is empty"};
  if (in.rgb.channels != 3)
    return {StatusCode::kInvalidArgument,
            "input image has " + std::to_string(in.rgb.channels) + " channels, expected 3 (RGB)"};
  const int w = in.rgb.width, h = in.rgb.height;
  const std::string size = std::to_string(w) + "x" + std::to_string(h);
  if (in.disparity.empty() || !in.disparity.same_size(w, h) || in.disparity.channels != 1)
    return {StatusCode::kInvalidArgument,
            "disparity map is " + std::to_string(in.disparity.width) + "x" +
                std::to_string(in.disparity.height) + "x" + std::to_string(in.disparity.channels) +
                ", expected " + size + "x1"};
  if (out.rgb.empty() || !out.rgb.same_size(w, h) || out.rgb.channels != 3)
    return {StatusCode::kInvalidArgument, "output image must be " + size + "x3"};
  if (!out.refined_disparity.empty() &&
      (!out.refined_disparity.same_size(w, h) || out.refined_disparity.channels != 1))
    return {StatusCode::kInvalidArgument, "refined disparity output must be " + size + "x1"};
  if (in.rgb.stride < static_cast<std::ptrdiff_t>(w) * 3 || in.disparity.stride < w ||
      out.rgb.stride < static_cast<std::ptrdiff_t>(w) * 3)
    return {StatusCode::kInvalidArgument, "a row stride is smaller than the row"};
  return Status::ok();
}

Status DepthCuePipeline::configure(int width, int height) {
  if (width <= 0 || height <= 0)
    return {StatusCode::kInvalidArgument,
            "frame size " + std::to_string(width) + "x" + std::to_string(height) + " must be positive"};
  return allocate(width, height);
}

Status DepthCuePipeline::process(const FrameInput& in, const Params& params, const FrameOutput& out,
                                 FrameTimings* timings) {
  if (Status s = validate(params); !s) return s;
  if (Status s = check_frame(in, out); !s) return s;
  if (timings) timings->clear();
  return run(in, params, out, timings);
}

namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

class CpuPipeline final : public DepthCuePipeline {
 public:
  const char* name() const override { return "cpu"; }

 protected:
  Status allocate(int width, int height) override {
    lab_.resize(width, height);
    out_lab_.resize(width, height);
    disparity_.resize(width, height);
    return Status::ok();
  }

  Status run(const FrameInput& in, const Params& params, const FrameOutput& out, FrameTimings* timings) override {
    auto t0 = std::chrono::steady_clock::now();
    cpu::srgb8_to_lab(in.rgb, lab_);
    cpu::sanitize_disparity(in.disparity, disparity_);
    if (timings) timings->add("to_lab", ms_since(t0));
    const ImageF* refined = nullptr;
    if (params.refinement == Refinement::kFillMedian) {
      t0 = std::chrono::steady_clock::now();
      const FillMedianParams& f = params.fill_median;
      if (!tables_ || f.radius != tables_for_.radius || f.sigma_color != tables_for_.sigma_color ||
          f.sigma_space != tables_for_.sigma_space) {
        if (!tables_) tables_ = std::make_unique<FillMedianTables>();
        make_fill_median_tables(f.radius, f.sigma_color, f.sigma_space, tables_.get());
        tables_for_ = f;
      }
      cpu::fill_median(in.rgb, disparity_.cview(), *tables_, &filled_, &refined_, &fill_rows_);
      refined = &refined_;
      if (timings) timings->add("fill_median", ms_since(t0));
    }
    cpu::decompose(lab_, disparity_, params, dec_, timings, refined);
    t0 = std::chrono::steady_clock::now();
    cpu::recompose(lab_, dec_, params, out_lab_);
    cpu::lab_to_srgb8(out_lab_, out.rgb);
    if (!out.refined_disparity.empty()) {
      for (int y = 0; y < dec_.D_c.height(); ++y) {
        const float* s = dec_.D_c.row(y);
        float* d = out.refined_disparity.row(y);
        for (int x = 0; x < dec_.D_c.width(); ++x) d[x] = s[x];
      }
    }
    if (timings) timings->add("recompose", ms_since(t0));
    return Status::ok();
  }

 private:
  cpu::LabPlanes lab_, out_lab_;
  ImageF disparity_;
  cpu::Decomposition dec_;
  // Refinement::kFillMedian: the weight tables (made again when the window
  // changes), the background fill and the refined map.
  std::unique_ptr<FillMedianTables> tables_;
  FillMedianParams tables_for_;
  ImageF filled_, refined_;
  std::vector<char> fill_rows_;
};

}  // namespace

std::unique_ptr<DepthCuePipeline> make_cpu_pipeline() { return std::make_unique<CpuPipeline>(); }

}  // namespace depthcue
