// Private to cuda/: the CUDA error checks of cuda/pipeline and cuda/stereo. Each
// macro is used in a function that returns depthcue::Status, and returns from it
// with Status(kInternal) naming the call, the place and the CUDA error; the
// message is built only on failure. Nothing here throws: a caller that cannot
// return a Status (a destructor) ignores the CUDA result with (void) instead.
//
//   DC_CUDA_TRY(expr)                   a runtime call, or any other expression
//                                       giving a cudaError_t
//   DC_CUDA_LAUNCHED("kernel", stream)  right after a <<<...>>> launch: its
//                                       cudaGetLastError()
//   DC_CUDA_TRY_LAUNCH(expr, stream)    a launcher that returns its launch's
//                                       cudaError_t (cuda/stereo's launch_*)
//
// With DEPTHCUE_CUDA_DEBUG_SYNC defined (the CMake option of that name) the two
// launch checks also synchronise the stream, outside graph capture, so that an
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

#define DC_CUDA_TRY(expr)                                                               \
  do {                                                                                  \
    const cudaError_t dc_err_ = (expr);                                                 \
    if (dc_err_ != cudaSuccess)                                                         \
      return ::depthcue::cuda::detail::cuda_status(dc_err_, #expr, __FILE__, __LINE__); \
  } while (0)

#define DC_CUDA_LAUNCHED(kernel_name, stream)                                                 \
  do {                                                                                        \
    cudaError_t dc_err_ = cudaGetLastError();                                                 \
    if (dc_err_ == cudaSuccess) dc_err_ = ::depthcue::cuda::detail::debug_sync(stream);       \
    if (dc_err_ != cudaSuccess)                                                               \
      return ::depthcue::cuda::detail::cuda_status(dc_err_, "launch of " kernel_name, __FILE__, \
                                                   __LINE__);                                 \
  } while (0)

#define DC_CUDA_TRY_LAUNCH(expr, stream)                                                \
  do {                                                                                  \
    cudaError_t dc_err_ = (expr);                                                       \
    if (dc_err_ == cudaSuccess) dc_err_ = ::depthcue::cuda::detail::debug_sync(stream); \
    if (dc_err_ != cudaSuccess)                                                         \
      return ::depthcue::cuda::detail::cuda_status(dc_err_, #expr, __FILE__, __LINE__); \
  } while (0)
