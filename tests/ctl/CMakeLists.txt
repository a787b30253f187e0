# depthcue-ctl end to end against a depthcued process on loopback.
if(NOT TARGET depthcue_protocol OR NOT TARGET spdlog::spdlog OR NOT TARGET CLI11::CLI11)
  return()
endif()
depthcue_add_gtest(depthcue_ctl_tests
  SOURCES ctl_test.cpp ctl_auth_test.cpp
  LIBS depthcue_protocol depthcue_device nlohmann_json::nlohmann_json
  LABELS ctl)
if(TARGET depthcue_ctl_tests)
  target_include_directories(depthcue_ctl_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/device)
  target_compile_definitions(depthcue_ctl_tests PRIVATE DEPTHCUE_CTL_PATH="$<TARGET_FILE:depthcue-ctl>"
                                                        DEPTHCUED_PATH="$<TARGET_FILE:depthcued>")
  add_dependencies(depthcue_ctl_tests depthcue-ctl depthcued)
  # record --codec h264 is checked by decoding its file with FFmpeg through OpenCV's videoio.
  if(TARGET opencv_videoio)
    target_link_libraries(depthcue_ctl_tests PRIVATE opencv_videoio opencv_core)
    target_compile_definitions(depthcue_ctl_tests PRIVATE DEPTHCUE_WITH_VIDEOIO=1)
  endif()
endif()
# calibrate and calibration rollback against the synthetic rig's chessboard
# (needs depthcue-ctl's calibrate: depthcue_calib, OpenCV).
if(TARGET depthcue_ctl_tests AND TARGET depthcue_calib)
  depthcue_add_gtest(depthcue_ctl_calibrate_tests
    SOURCES ctl_calibrate_test.cpp
    LIBS depthcue_protocol depthcue_device nlohmann_json::nlohmann_json
    LABELS ctl calib)
  target_include_directories(depthcue_ctl_calibrate_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/device)
  target_compile_definitions(depthcue_ctl_calibrate_tests PRIVATE DEPTHCUE_CTL_PATH="$<TARGET_FILE:depthcue-ctl>"
                                                                  DEPTHCUED_PATH="$<TARGET_FILE:depthcued>")
  add_dependencies(depthcue_ctl_calibrate_tests depthcue-ctl depthcued)
endif()
