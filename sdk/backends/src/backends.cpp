#include "depthcue/backends.h"

#if defined(DEPTHCUE_WITH_CUDA_PIPELINE)
#include "depthcue/cuda/cuda_pipeline.h"
#endif

namespace depthcue {

bool built_with_cuda() {
#if defined(DEPTHCUE_WITH_CUDA_PIPELINE)
  return true;
#else
  return false;
#endif
}

namespace {
std::unique_ptr<DepthCuePipeline> try_cuda(Status* why) {
#if defined(DEPTHCUE_WITH_CUDA_PIPELINE)
  return cuda::make_cuda_pipeline(why);
#else
  *why = {StatusCode::kUnavailable, "this build of depthcue has no CUDA backend (configured without nvcc)"};
  return nullptr;
#endif
}
}  // namespace

std::unique_ptr<DepthCuePipeline> make_pipeline(Backend backend, Status* status, std::string* note) {
  *status = Status::ok();
  if (note) note->clear();
  switch (backend) {
    case Backend::kCpu:
      return make_cpu_pipeline();
    case Backend::kCuda: {
      auto p = try_cuda(status);
      if (!p && status->is_ok()) *status = {StatusCode::kUnavailable, "CUDA backend unavailable"};
      return p;
    }
    case Backend::kAuto: {
      Status why;
      if (auto p = try_cuda(&why)) return p;
      if (note) *note = "backend auto: using the CPU (" + why.message() + ")";
      return make_cpu_pipeline();
    }
  }
  *status = {StatusCode::kInvalidArgument, "unknown backend"};
  return nullptr;
}

}  // namespace depthcue
