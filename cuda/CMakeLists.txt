# The GPU implementation (configured only where nvcc is found), compiled for
# DEPTHCUE_CUDA_ARCHITECTURES (sm_87 Jetson Orin, sm_90 H100).
depthcue_add_subdirectories()
