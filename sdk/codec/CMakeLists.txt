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
