# The GPU implementation (configured only where nvcc is found), compiled for
# DEPTHCUE_CUDA_ARCHITECTURES (sm_87 Jetson Orin, sm_90 H100).
# pipeline (the depth-cue stages) and stereo (the SGM) first, then camera, which uses both.
depthcue_add_subdirectories(pipeline stereo camera)
