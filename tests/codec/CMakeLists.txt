# Tests and benchmark of the JPEG codec (sdk/codec). Skipped with the codec itself
# when TurboJPEG is missing.
if(NOT TARGET depthcue_codec)
  message(STATUS "depthcue: skipping tests/codec: depthcue_codec is not built")
  return()
endif()
depthcue_add_gtest(depthcue_codec_tests
  SOURCES test_jpeg.cpp
  LIBS depthcue_codec depthcue_sdk)
