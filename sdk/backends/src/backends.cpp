#include "depthcue/backends.h"

#include <mutex>

namespace depthcue {
namespace {

// Only kCuda can be registered today; a table keyed by Backend keeps the door open
// without a map.
struct Registry {
  std::mutex mutex;
  PipelineFactory cuda = nullptr;
};

Registry& registry() {
  static Registry r;  // constructed on first use: safe from other static initialisers
  return r;
}

PipelineFactory factory_of(Backend backend) {
  if (backend != Backend::kCuda) return nullptr;
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  return r.cuda;
}

std::unique_ptr<DepthCuePipeline> try_cuda(Status* why) {
  PipelineFactory f = factory_of(Backend::kCuda);
  if (!f) {
    *why = {StatusCode::kUnavailable,
            "this program has no CUDA backend (configured without nvcc, or depthcue::pipeline_all not linked)"};
    return nullptr;
  }
  auto p = f(why);
  if (!p && why->is_ok()) *why = {StatusCode::kUnavailable, "CUDA backend unavailable"};
  return p;
}

}  // namespace

bool register_pipeline_backend(Backend backend, PipelineFactory factory) {
  if (backend != Backend::kCuda) return false;
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.cuda = factory;
  return true;
}

bool has_pipeline_backend(Backend backend) {
  return backend != Backend::kCuda || factory_of(backend) != nullptr;
}

bool built_with_cuda() { return has_pipeline_backend(Backend::kCuda); }

std::unique_ptr<DepthCuePipeline> make_pipeline(Backend backend, Status* status, std::string* note) {
  *status = Status::ok();
  if (note) note->clear();
  switch (backend) {
    case Backend::kCpu:
      return make_cpu_pipeline();
    case Backend::kCuda:
      return try_cuda(status);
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
