// Private: CUDA error checking for the pipeline. Every CUDA call goes through
// DC_CUDA_TRY; every launch is followed by DC_CUDA_LAUNCHED. Errors become
// Status(kInternal) naming the call, the place and the CUDA error; the message is
// built only on failure. With DEPTHCUE_CUDA_DEBUG_SYNC defined (CMake option of
// the same name) each launch is also synchronised, outside graph capture, so an
// asynchronous fault is reported at the kernel that caused it (cf. cub/util_debug.cuh).
#pragma once

#include <cuda_runtime_api.h>

#include <string>

#include "depthcue/status.h"

namespace depthcue::cuda::detail {

inline Status cuda_status(cudaError_t e, const char* what, const char* file, int line) {
  return {StatusCode::kInternal, std::string("CUDA error in ") + what + " (" + file + ":" +
                                     std::to_string(line) + "): " + cudaGetErrorName(e) + ": " +
                                     cudaGetErrorString(e)};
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

}  // namespace depthcue::cuda::detail

#define DC_CUDA_TRY(expr)                                                             \
  do {                                                                                \
    const cudaError_t dc_err_ = (expr);                                               \
    if (dc_err_ != cudaSuccess)                                                       \
      return ::depthcue::cuda::detail::cuda_status(dc_err_, #expr, __FILE__, __LINE__); \
  } while (0)

#define DC_CUDA_LAUNCHED(kernel_name, stream)                                             \
  do {                                                                                    \
    cudaError_t dc_err_ = cudaGetLastError();                                             \
    if (dc_err_ == cudaSuccess) dc_err_ = ::depthcue::cuda::detail::debug_sync(stream);   \
    if (dc_err_ != cudaSuccess)                                                           \
      return ::depthcue::cuda::detail::cuda_status(dc_err_, "launch of " kernel_name, __FILE__, \
                                                   __LINE__);                             \
  } while (0)
