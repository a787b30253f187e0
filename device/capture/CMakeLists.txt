# The device's capture library: every header under depthcue/capture/, every name in
# depthcue::capture (docs/CAPTURE.md).
#   depthcue_capture          the capture interface of the device service
#                             (FrameSource), its registry, the frame pacer and the
#                             built-in test pattern
#   depthcue_capture_pairing  left/right frames paired by timestamp
#                             (depthcue/capture/stereo_pairer.h), shared by the V4L2
#                             and Aravis backends; no device dependency
#   depthcue_frame_sources    every capture backend of this build, for executables
#                             and tests to link; assembled at the end of this file
#                             from the backends in the child folders (sim/, v4l2/,
#                             aravis/), each of which defines its FrameSource adapter
#                             as an object library (so that its self-registration is
#                             never dropped by the linker) and touches nothing else.
add_library(depthcue_capture STATIC src/frame_source.cpp src/frame_pacer.cpp src/paced_source.cpp
                                   src/test_pattern_source.cpp)
target_include_directories(depthcue_capture PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_capture PUBLIC depthcue_sdk Threads::Threads PRIVATE depthcue_warnings depthcue_opt)
add_library(depthcue::capture ALIAS depthcue_capture)

add_library(depthcue_capture_pairing STATIC src/stereo_pairer.cpp)
target_include_directories(depthcue_capture_pairing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_capture_pairing PUBLIC depthcue_sdk PRIVATE depthcue_warnings depthcue_opt)
add_library(depthcue::capture_pairing ALIAS depthcue_capture_pairing)

add_subdirectory(sim)
add_subdirectory(v4l2)
add_subdirectory(aravis)

add_library(depthcue_frame_sources INTERFACE)
target_link_libraries(depthcue_frame_sources INTERFACE depthcue_capture)
foreach(adapter depthcue_sim_sources depthcue_capture_v4l2_source depthcue_aravis_frame_source)
  if(TARGET ${adapter})
    target_sources(depthcue_frame_sources INTERFACE $<TARGET_OBJECTS:${adapter}>)
    target_link_libraries(depthcue_frame_sources INTERFACE ${adapter})
  endif()
endforeach()
