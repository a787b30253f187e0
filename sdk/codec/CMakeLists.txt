# depthcue_codec_annex_b: the NAL units of an H.264 byte stream (header-only, no
# library), for the host SDK in every build.
add_library(depthcue_codec_annex_b INTERFACE)
target_include_directories(depthcue_codec_annex_b INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Part of the host SDK's API (depthcue/host/frame_decoder.h): installed with it.
install(FILES include/depthcue/codec/annex_b.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/depthcue/codec COMPONENT host-dev)

# depthcue_codec_h264: H.264 encode (x264) and decode (libavcodec), RGB <-> 4:2:0
# through libyuv (libswscale for other decoded formats).
# Its own library: a build without them keeps JPEG, and one without TurboJPEG
# keeps H.264.
if(DEPTHCUE_HAVE_H264)
  add_library(depthcue_codec_h264 STATIC src/h264.cpp)
  target_include_directories(depthcue_codec_h264 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(depthcue_codec_h264 PUBLIC depthcue_sdk depthcue_codec_annex_b PRIVATE PkgConfig::X264 PkgConfig::LIBAV depthcue_libyuv
                                            depthcue_warnings depthcue_opt)
  add_library(depthcue::codec_h264 ALIAS depthcue_codec_h264)
else()
  message(STATUS "depthcue: skipping depthcue_codec_h264 (sdk/codec): x264, libavcodec or libyuv not found "
                 "(install libx264-dev libavcodec-dev libswscale-dev libyuv-dev, see tools/setup.sh)")
endif()

# depthcue_codec: JPEG encode/decode through libjpeg-turbo's TurboJPEG API.
if(NOT DEPTHCUE_HAVE_TURBOJPEG)
  message(STATUS "depthcue: skipping depthcue_codec (sdk/codec): TurboJPEG not found "
                 "(install libturbojpeg0-dev, see tools/setup.sh)")
  return()
endif()
add_library(depthcue_codec STATIC src/jpeg.cpp)
target_include_directories(depthcue_codec PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_codec PUBLIC depthcue_sdk PRIVATE PkgConfig::TURBOJPEG depthcue_warnings depthcue_opt)
add_library(depthcue::codec ALIAS depthcue_codec)
