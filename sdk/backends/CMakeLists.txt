# depthcue_backends: make_pipeline(cpu|cuda|auto). Links the CUDA pipeline where
# this build has one (the target is defined later, under cuda/; CMake resolves
# target names at generate time).
add_library(depthcue_backends STATIC src/backends.cpp)
target_include_directories(depthcue_backends PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_backends PUBLIC depthcue_sdk PRIVATE depthcue_warnings)
if(DEPTHCUE_HAVE_CUDA AND EXISTS ${PROJECT_SOURCE_DIR}/cuda/pipeline/CMakeLists.txt)
  target_compile_definitions(depthcue_backends PRIVATE DEPTHCUE_WITH_CUDA_PIPELINE=1)
  target_link_libraries(depthcue_backends PUBLIC depthcue_cuda_pipeline)
endif()
add_library(depthcue::backends ALIAS depthcue_backends)
