// Registers the CUDA pipeline (cuda/pipeline, depthcue/cuda/cuda_pipeline.h) as the
// "cuda" backend of make_pipeline (depthcue/backends.h). Here, above sdk/ and cuda/,
// so that neither links the other; cuda/stereo registers its matcher the same way
// from its own library.
#include "depthcue/backends.h"
#include "depthcue/cuda/cuda_pipeline.h"

// Referenced by the INTERFACE link option --undefined=depthcue_pipeline_cuda_backend
// (device/backends/CMakeLists.txt), which keeps this object, and so the
// registration, in every program that links depthcue_pipeline_all.
extern "C" {
extern const bool depthcue_pipeline_cuda_backend;
const bool depthcue_pipeline_cuda_backend =
    depthcue::register_pipeline_backend(depthcue::Backend::kCuda, &depthcue::cuda::make_cuda_pipeline);
}
