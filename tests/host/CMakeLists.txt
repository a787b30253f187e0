# Tests of the host SDK (C++ and the C ABI, used from C) against an in-process
# device on loopback.
if(NOT TARGET depthcue_protocol OR NOT TARGET spdlog::spdlog)
  return()
endif()
depthcue_add_gtest(depthcue_host_tests
  SOURCES device_test.cpp c_api_test.cpp c_api_test.c picture_watch_test.cpp c_api_events_test.c
  LIBS depthcue_host depthcue_host_c depthcue_device depthcue_frame_sources
  LABELS host)
if(TARGET depthcue_host_tests)
  target_include_directories(depthcue_host_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/device)
  set_source_files_properties(c_api_test.c c_api_events_test.c PROPERTIES LANGUAGE C)
  target_compile_options(depthcue_host_tests PRIVATE $<$<COMPILE_LANGUAGE:C>:-std=c99 -Wall -Wextra -Wpedantic>)
  # H.264 through the C ABI needs the encoder (depthcue_codec_h264): skipped in a build without it.
  if(TARGET depthcue_codec_h264)
    target_compile_definitions(depthcue_host_tests PRIVATE DEPTHCUE_TEST_HAVE_H264=1)
  endif()
endif()
