// depthcue: the CUDA backend of the depth-cue pipeline, behind the common
// DepthCuePipeline interface (host memory in and out).
//
// make_cuda_pipeline() is what make_pipeline(Backend::kCuda | kAuto) calls. The
// returned object uploads each frame, runs the whole per-frame sequence on the GPU
// as one CUDA graph (gpu_depth_cue.h), downloads the enhanced image and the refined
// disparity into the caller's views and reports per-stage times (upload, to_lab,
// decompose, unweighted_disparity, recompose, download). process() returns when the
// outputs are written (it synchronises its own stream once per frame; the
// device-memory API in gpu_depth_cue.h does not). Frames of the configured size
// never allocate; a frame of another size reconfigures (allocates) first.
//
// This header carries no CUDA types, so code built without nvcc may include it.
//
// Thread-safety: the returned pipeline is thread-bound (one frame at a time);
// separate pipelines may run concurrently.
#pragma once

#include <memory>

#include "depthcue/pipeline.h"
#include "depthcue/status.h"

namespace depthcue::cuda {

/// The CUDA backend on the current CUDA device. Returns null and sets *why
/// (kUnavailable) when there is no usable GPU: no driver, no device, or a device
/// this build has no kernels for (the message names the device and what is missing).
std::unique_ptr<DepthCuePipeline> make_cuda_pipeline(Status* why);

}  // namespace depthcue::cuda
