# depthcue_sim: the synthetic stereo camera (procedural street scene with exact
# ground-truth disparity). It needs nothing but the core SDK.
add_library(depthcue_sim STATIC
  src/street_scene.cpp
  src/layout.cpp
  src/render.cpp
  src/texture.cpp
  src/street_textures.cpp)
target_include_directories(depthcue_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_sim PUBLIC depthcue_sdk PRIVATE depthcue_warnings depthcue_opt)
# Same bytes on every machine: no fused multiply-add contraction (aarch64 GCC would
# fuse a*b+c by default, x86-64 without FMA cannot), no fast-math.
target_compile_options(depthcue_sim PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-ffp-contract=off>)
add_library(depthcue::sim ALIAS depthcue_sim)
