# depthcue_cuda_common: what cuda/pipeline and cuda/stereo share, private to cuda/
# (header only, never installed): depthcue/cuda/cuda_check.h, the CUDA error checks
# that turn a failed call or launch into a Status. Linked PRIVATE by both libraries;
# with DEPTHCUE_CUDA_DEBUG_SYNC it gives each of them DEPTHCUE_CUDA_DEBUG_SYNC=1.
add_library(depthcue_cuda_common INTERFACE)
target_include_directories(depthcue_cuda_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_cuda_common INTERFACE depthcue_sdk CUDA::cudart)
if(DEPTHCUE_CUDA_DEBUG_SYNC)
  target_compile_definitions(depthcue_cuda_common INTERFACE DEPTHCUE_CUDA_DEBUG_SYNC=1)
endif()
