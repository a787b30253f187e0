# Tests of the codecs (sdk/codec): JPEG (skipped without TurboJPEG) and H.264
# (skipped without x264 and libavcodec).
if(TARGET depthcue_codec_h264)
  depthcue_add_gtest(depthcue_codec_h264_tests
    SOURCES test_h264.cpp
    LIBS depthcue_codec_h264 depthcue_sdk)
else()
  message(STATUS "depthcue: skipping tests/codec/test_h264.cpp: depthcue_codec_h264 is not built")
endif()
if(NOT TARGET depthcue_codec)
  message(STATUS "depthcue: skipping tests/codec: depthcue_codec is not built")
  return()
endif()
depthcue_add_gtest(depthcue_codec_tests
  SOURCES test_jpeg.cpp
  LIBS depthcue_codec depthcue_sdk)
