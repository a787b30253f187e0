// depthcue: run-time choice of the depth-cue backend.
//
// Thread-safety: make_pipeline is reentrant.
#pragma once

#include <memory>
#include <string>

#include "depthcue/pipeline.h"

namespace depthcue {

/// Creates the pipeline for `backend`:
///  - kCpu: the CPU reference, always available.
///  - kCuda: the CUDA backend; fails with kUnavailable and a clear reason when this
///    build has no CUDA backend or the machine has no usable GPU.
///  - kAuto: CUDA where it works, else the CPU; the reason for the fallback is
///    written to *note (empty when CUDA was chosen), for the caller to say once.
/// Returns null and sets *status on failure.
std::unique_ptr<DepthCuePipeline> make_pipeline(Backend backend, Status* status,
                                                std::string* note = nullptr);

/// True if this build contains the CUDA backend (a GPU may still be missing).
bool built_with_cuda();

}  // namespace depthcue
