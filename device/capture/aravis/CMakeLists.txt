# depthcue_capture_aravis: the Aravis capture backend (GigE Vision / USB3 Vision
# cameras), docs/CAPTURE.md "Aravis". Skipped where Aravis 0.8 is missing. Bayer
# demosaicing needs OpenCV (without it, Bayer formats are refused at start).
# The "aravis" FrameSource adapter (depthcue_aravis_frame_source, an object library)
# is joined to depthcue_frame_sources by device/capture.
if(NOT DEPTHCUE_HAVE_ARAVIS)
  message(STATUS "depthcue: skipping device/capture/aravis: Aravis 0.8 (pkg-config aravis-0.8) not found")
  return()
endif()

add_library(depthcue_capture_aravis STATIC
  src/aravis_source.cpp
  src/camera_connection.cpp
  src/config.cpp
  src/frame_timing.cpp
  src/pixel_convert.cpp)
target_include_directories(depthcue_capture_aravis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                                   PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(depthcue_capture_aravis PUBLIC depthcue_capture_pairing depthcue_sdk PkgConfig::ARAVIS Threads::Threads
                                              PRIVATE depthcue_warnings depthcue_opt)
if(DEPTHCUE_HAVE_OPENCV)
  target_compile_definitions(depthcue_capture_aravis PRIVATE DEPTHCUE_ARAVIS_HAVE_OPENCV=1)
  target_include_directories(depthcue_capture_aravis PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(depthcue_capture_aravis PRIVATE ${OpenCV_LIBS})
else()
  target_compile_definitions(depthcue_capture_aravis PRIVATE DEPTHCUE_ARAVIS_HAVE_OPENCV=0)
endif()
add_library(depthcue::capture_aravis ALIAS depthcue_capture_aravis)

add_library(depthcue_aravis_frame_source OBJECT src/aravis_frame_source.cpp)
target_link_libraries(depthcue_aravis_frame_source PUBLIC depthcue_capture depthcue_capture_aravis
                                                   PRIVATE depthcue_warnings)
