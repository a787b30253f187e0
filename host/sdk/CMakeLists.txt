# depthcue_host: the host SDK integrators link (C++ API depthcue/host/device.h and
# the C ABI depthcue/host/depthcue_c.h). Built as a static library and as a shared
# one for C integrators (libdepthcue_host_c.so).
if(NOT TARGET depthcue_protocol)
  message(STATUS "depthcue: skipping host/sdk (no depthcue_protocol: protobuf not found)")
  return()
endif()
# The Device's parts (src/device_impl.h): the facade, the connection and its I/O loop,
# the subscriptions, the USB camera listing.
set(DEPTHCUE_HOST_DEVICE_SOURCES src/device.cpp src/connection.cpp src/subscriptions.cpp src/usb_cameras.cpp)
add_library(depthcue_host STATIC ${DEPTHCUE_HOST_DEVICE_SOURCES} src/c_api.cpp src/frame_file.cpp src/picture_watch.cpp)
target_include_directories(depthcue_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_host PUBLIC depthcue_protocol depthcue_sdk Threads::Threads
                                    PRIVATE depthcue_warnings depthcue_opt)
if(TARGET depthcue_codec)
  target_link_libraries(depthcue_host PRIVATE depthcue_codec)
  target_compile_definitions(depthcue_host PRIVATE DEPTHCUE_WITH_CODEC=1)
endif()
if(TARGET depthcue_sdk_cv)
  target_link_libraries(depthcue_host PRIVATE depthcue_sdk_cv)
  target_compile_definitions(depthcue_host PRIVATE DEPTHCUE_WITH_CV=1)
endif()
add_library(depthcue::host ALIAS depthcue_host)

# The C ABI as a shared library (everything inside, only depthcue_* exported).
add_library(depthcue_host_c SHARED ${DEPTHCUE_HOST_DEVICE_SOURCES} src/c_api.cpp src/picture_watch.cpp)
target_include_directories(depthcue_host_c PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_host_c PRIVATE depthcue_protocol depthcue_sdk Threads::Threads depthcue_warnings depthcue_opt)
if(TARGET depthcue_codec)
  target_link_libraries(depthcue_host_c PRIVATE depthcue_codec)
  target_compile_definitions(depthcue_host_c PRIVATE DEPTHCUE_WITH_CODEC=1)
endif()

# Both speak usb:// where host/usb's libusb part is built; without it,
# Device::connect("usb://...") is kUnavailable "built without USB support".
if(TARGET depthcue_usb_host)
  foreach(t depthcue_host depthcue_host_c)
    target_link_libraries(${t} PRIVATE depthcue_usb_host)
    target_compile_definitions(${t} PRIVATE DEPTHCUE_WITH_USB=1)
  endforeach()
endif()

# H.264: FrameDecoder decodes through depthcue_codec_h264 where it is built
# (else it answers kUnavailable for H.264 frames); the NAL units of a frame
# (annex_b.h) are offered in every build.
target_sources(depthcue_host PRIVATE src/frame_decoder.cpp)
target_link_libraries(depthcue_host PUBLIC depthcue_codec_annex_b)
if(TARGET depthcue_codec_h264)
  target_link_libraries(depthcue_host PRIVATE depthcue_codec_h264)
  target_compile_definitions(depthcue_host PRIVATE DEPTHCUE_WITH_H264=1)
endif()
