# depthcue_capture: the capture interface of the device service (FrameSource),
# its registry and the built-in test pattern. The simulated sources (synthetic,
# replay) are in device/sources/; Aravis and V4L2 come next, behind the same
# interface.
add_library(depthcue_capture STATIC src/frame_source.cpp src/frame_pacer.cpp src/test_pattern_source.cpp)
target_include_directories(depthcue_capture PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_capture PUBLIC depthcue_sdk Threads::Threads PRIVATE depthcue_warnings depthcue_opt)
add_library(depthcue::capture ALIAS depthcue_capture)

# depthcue_capture_pairing: left/right frames paired by timestamp
# (depthcue/capture/stereo_pairer.h), shared by the V4L2 and Aravis backends; no
# device dependency (host-tested everywhere, tests/capture).
add_library(depthcue_capture_pairing STATIC src/stereo_pairer.cpp)
target_include_directories(depthcue_capture_pairing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_capture_pairing PUBLIC depthcue_sdk PRIVATE depthcue_warnings depthcue_opt)
add_library(depthcue::capture_pairing ALIAS depthcue_capture_pairing)

# Every capture backend of this build, for executables and tests to link:
# backends defined in later folders add their object files here (so their
# self-registration is never dropped by the linker).
add_library(depthcue_frame_sources INTERFACE)
target_link_libraries(depthcue_frame_sources INTERFACE depthcue_capture)

# Backends in child folders (v4l2/, aravis/) add themselves.
depthcue_add_subdirectories()
