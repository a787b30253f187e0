// depthcue: run-time choice of the depth-cue backend, and the registry backends
// join.
//
// The CPU reference is always there. Other backends register themselves when they
// are linked (register_pipeline_backend); the SDK never links them. Link
// depthcue::pipeline_all (device/backends) to get every backend this build has,
// as depthcue::stereo_all does for the stereo backends (depthcue/stereo/stereo_matcher.h).
//
// Thread-safety: make_pipeline, register_pipeline_backend and has_pipeline_backend
// are thread-safe.
#pragma once

#include <memory>
#include <string>

#include "depthcue/pipeline.h"

namespace depthcue {

/// Makes a backend's pipeline on this machine. Returns null and sets *why
/// (kUnavailable, naming what is missing) when the backend cannot run here.
using PipelineFactory = std::unique_ptr<DepthCuePipeline> (*)(Status* why);

/// Registers (or replaces) the factory of `backend` (kCuda; kCpu is built in, kAuto
/// is a choice, not a backend: both are refused with false). Returns true
/// otherwise, so that a library can write
/// `const bool registered = register_pipeline_backend(Backend::kCuda, &make);`.
bool register_pipeline_backend(Backend backend, PipelineFactory factory);

/// Creates the pipeline for `backend`:
///  - kCpu: the CPU reference, always available.
///  - kCuda: the CUDA backend; fails with kUnavailable and a clear reason when this
///    program has no CUDA backend linked or the machine has no usable GPU.
///  - kAuto: CUDA where it works, else the CPU; the reason for the fallback is
///    written to *note (empty when CUDA was chosen), for the caller to say once.
/// Returns null and sets *status on failure.
std::unique_ptr<DepthCuePipeline> make_pipeline(Backend backend, Status* status,
                                                std::string* note = nullptr);

/// True if `backend` can be asked for in this program: kCpu and kAuto always, kCuda
/// when its backend is linked (a GPU may still be missing).
bool has_pipeline_backend(Backend backend);

/// has_pipeline_backend(Backend::kCuda).
bool built_with_cuda();

}  // namespace depthcue
