# tools/gpu: the GPU-machine script (run_gpu_suite.sh, no build needed) and
# depthcue-export-scene, which converts Middlebury PNG scenes into the PPM/PFM
# files the CUDA parity tests read on the GPU machine (it has no PNG decoder).
if(TARGET depthcue_sdk_cv)
  add_executable(depthcue-export-scene export_scene.cpp)
  target_link_libraries(depthcue-export-scene PRIVATE depthcue_sdk_cv depthcue_warnings)
endif()
