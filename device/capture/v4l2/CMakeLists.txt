# The V4L2 capture backend (docs/CAPTURE.md, "V4L2"):
#   depthcue_capture_v4l2    the kernel V4L2 API directly: mmap streaming, YUYV/GREY/MJPEG;
#                            two nodes paired by depthcue_capture_pairing (device/capture)
#   depthcue_capture_v4l2_source (object library) the "v4l2" FrameSource of depthcued;
#                            device/capture joins it to depthcue_frame_sources
if(NOT CMAKE_SYSTEM_NAME STREQUAL "Linux")
  message(STATUS "depthcue: skipping depthcue_capture_v4l2 (device/capture/v4l2): V4L2 is Linux only")
  return()
endif()
include(CheckIncludeFileCXX)
check_include_file_cxx(linux/videodev2.h DEPTHCUE_HAVE_VIDEODEV2)
if(NOT DEPTHCUE_HAVE_VIDEODEV2)
  message(STATUS "depthcue: skipping depthcue_capture_v4l2: linux/videodev2.h not found (install linux-libc-dev)")
  return()
endif()
if(NOT TARGET depthcue_codec)
  message(STATUS "depthcue: skipping depthcue_capture_v4l2: depthcue_codec (TurboJPEG, for MJPEG) is not built")
  return()
endif()

add_library(depthcue_capture_v4l2 STATIC
  src/config.cpp src/pixel_conversion.cpp src/v4l2_node.cpp src/stereo_capture.cpp)
target_include_directories(depthcue_capture_v4l2 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_capture_v4l2
  PUBLIC depthcue_capture_pairing depthcue_sdk
  PRIVATE depthcue_codec depthcue_warnings depthcue_opt)
add_library(depthcue::capture_v4l2 ALIAS depthcue_capture_v4l2)

add_library(depthcue_capture_v4l2_source OBJECT src/v4l2_frame_source.cpp)
target_link_libraries(depthcue_capture_v4l2_source PUBLIC depthcue_capture_v4l2 depthcue_capture PRIVATE depthcue_warnings)
