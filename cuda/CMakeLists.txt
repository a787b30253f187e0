# The GPU implementation (configured only where nvcc is found), compiled for
# DEPTHCUE_CUDA_ARCHITECTURES (sm_87 Jetson Orin, sm_90 H100). Folders in
# dependency order: each uses only the ones before it (and sdk/). pipeline and
# stereo use common, never each other; camera uses pipeline and stereo.
option(DEPTHCUE_CUDA_DEBUG_SYNC "Synchronise after every CUDA launch (debugging)" OFF)
depthcue_add_subdirectories(
  common     # depthcue_cuda_common: cuda_check.h, the CUDA error checks (header only, private to cuda/)
  pipeline   # depthcue_cuda_pipeline: the depth-cue pipeline, the `cuda` backend of make_pipeline
  stereo     # depthcue_cuda_stereo: our SGM and the remap, the `cuda` backend of make_stereo_matcher
  camera)    # depthcue_cuda_camera: the device's GPU-resident frame path, chaining stereo and pipeline
