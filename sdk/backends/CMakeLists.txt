# depthcue_backends: make_pipeline(cpu|cuda|auto) and the registry that pipeline
# backends join (depthcue/backends.h). The CPU reference is built in; the CUDA
# backend registers itself where a program links it (depthcue::pipeline_all,
# device/backends). The SDK never links cuda/.
add_library(depthcue_backends STATIC src/backends.cpp)
target_include_directories(depthcue_backends PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_backends PUBLIC depthcue_sdk PRIVATE depthcue_warnings)
add_library(depthcue::backends ALIAS depthcue_backends)
