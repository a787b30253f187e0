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

# depthcue_sim_unrectified: the street scene through an unrectified rig (lens
# distortion, relative rotation, offset principal points) with the calibration
# that undoes it (depthcue/sim/unrectified_scene.h). The sampling and the
# rectification maps use OpenCV (depthcue_stereo_cv): built only with it.
if(TARGET depthcue_stereo_cv)
  add_library(depthcue_sim_unrectified STATIC src/unrectified_scene.cpp src/calibration_board.cpp)
  target_link_libraries(depthcue_sim_unrectified PUBLIC depthcue_sim depthcue_stereo_cv
                        PRIVATE depthcue_warnings depthcue_opt)
  target_compile_options(depthcue_sim_unrectified PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-ffp-contract=off>)
  add_library(depthcue::sim_unrectified ALIAS depthcue_sim_unrectified)
else()
  message(STATUS "depthcue: skipping depthcue_sim_unrectified (the unrectified synthetic camera needs OpenCV)")
endif()
