// Private: CUDA error checking for the stereo code. Every CUDA call goes through
// DC_STEREO_TRY; errors become Status(kInternal) naming the call, the place and
// the CUDA error (the message is built only on failure). With
// DEPTHCUE_CUDA_DEBUG_SYNC each launch is also synchronised outside graph capture.
#pragma once

#include <cuda_runtime_api.h>

#include <string>

#include "depthcue/status.h"

namespace depthcue::cuda::stereo::detail {

inline Status cuda_status(cudaError_t e, const char* what, const char* file, int line) {
  return {StatusCode::kInternal, std::string("CUDA error in ") + what + " (" + file + ":" + std::to_string(line) +
                                     "): " + cudaGetErrorName(e) + ": " + cudaGetErrorString(e)};
}

inline cudaError_t debug_sync(cudaStream_t stream) {
#if defined(DEPTHCUE_CUDA_DEBUG_SYNC)
  cudaStreamCaptureStatus cs = cudaStreamCaptureStatusNone;
  if (cudaStreamIsCapturing(stream, &cs) == cudaSuccess && cs == cudaStreamCaptureStatusNone)
    return cudaStreamSynchronize(stream);
#else
  (void)stream;
#endif
  return cudaSuccess;
}

}  // namespace depthcue::cuda::stereo::detail

#define DC_STEREO_TRY(expr)                                                                  \
  do {                                                                                       \
    const cudaError_t dc_err_ = (expr);                                                      \
    if (dc_err_ != cudaSuccess)                                                              \
      return ::depthcue::cuda::stereo::detail::cuda_status(dc_err_, #expr, __FILE__, __LINE__); \
  } while (0)

// For launchers that return the launch's cudaError_t.
#define DC_STEREO_LAUNCH(expr, stream)                                                        \
  do {                                                                                        \
    cudaError_t dc_err_ = (expr);                                                             \
    if (dc_err_ == cudaSuccess) dc_err_ = ::depthcue::cuda::stereo::detail::debug_sync(stream); \
    if (dc_err_ != cudaSuccess)                                                               \
      return ::depthcue::cuda::stereo::detail::cuda_status(dc_err_, #expr, __FILE__, __LINE__);  \
  } while (0)
