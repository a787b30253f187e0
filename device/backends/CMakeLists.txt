# The composition root of the backends: sdk/ holds the interfaces and their
# registries (DepthCuePipeline with make_pipeline, depthcue/backends.h; StereoMatcher
# with make_stereo_matcher, depthcue/stereo/stereo_matcher.h), cuda/ the GPU
# backends; neither links the other. This folder, configured after both, links
# every backend this build has, for the programs and tests that choose one by name
# at run time:
#
#   depthcue_stereo_all    the stereo backends: "reference" (depthcue_stereo),
#                          "opencv" (depthcue_stereo_cv) and "cuda" (cuda/stereo),
#                          each registered from its own static initialiser.
#   depthcue_pipeline_all  the pipeline backends: the CPU reference (built into
#                          depthcue_backends) and "cuda" (cuda/pipeline), which
#                          registers itself from its own static initialiser.
#
# A backend library's registration object is kept in programs that link the static
# library by an INTERFACE link option --undefined=<symbol> (GNU ld, gold and lld).
add_library(depthcue_stereo_all INTERFACE)
target_link_libraries(depthcue_stereo_all INTERFACE depthcue_stereo)
if(TARGET depthcue_stereo_cv)
  target_link_libraries(depthcue_stereo_all INTERFACE depthcue_stereo_cv)
endif()
if(TARGET depthcue_cuda_stereo)
  target_link_libraries(depthcue_stereo_all INTERFACE depthcue_cuda_stereo)
endif()
add_library(depthcue::stereo_all ALIAS depthcue_stereo_all)

add_library(depthcue_pipeline_all INTERFACE)
target_link_libraries(depthcue_pipeline_all INTERFACE depthcue_backends)
if(TARGET depthcue_cuda_pipeline)
  target_link_libraries(depthcue_pipeline_all INTERFACE depthcue_cuda_pipeline)
endif()
add_library(depthcue::pipeline_all ALIAS depthcue_pipeline_all)
