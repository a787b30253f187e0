# depthcue_sim: the synthetic stereo camera (procedural street scene with exact
# ground-truth disparity) and the replay reader for stereo datasets on disk.
# The scene needs nothing but the core SDK; the replay reader needs OpenCV (through
# depthcue_sdk_cv) and answers kUnavailable in a build without it.
add_library(depthcue_sim STATIC
  src/street_scene.cpp
  src/layout.cpp
  src/render.cpp
  src/texture.cpp
  src/street_textures.cpp
  src/replay.cpp)
target_include_directories(depthcue_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_sim PUBLIC depthcue_sdk PRIVATE depthcue_warnings depthcue_opt)
# Same bytes on every machine: no fused multiply-add contraction (aarch64 GCC would
# fuse a*b+c by default, x86-64 without FMA cannot), no fast-math.
target_compile_options(depthcue_sim PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-ffp-contract=off>)
if(TARGET depthcue_sdk_cv)
  target_link_libraries(depthcue_sim PRIVATE depthcue_sdk_cv)
  target_compile_definitions(depthcue_sim PRIVATE DEPTHCUE_SIM_WITH_REPLAY=1)
else()
  message(STATUS "depthcue: depthcue_sim without the replay reader (it needs OpenCV)")
endif()
add_library(depthcue::sim ALIAS depthcue_sim)
