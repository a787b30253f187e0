# Field calibration (sdk/calib) on the unrectified synthetic rig with a chessboard
# (device/sim): the recovery of the rig's true calibration.
if(TARGET depthcue_calib AND TARGET depthcue_sim_unrectified)
  depthcue_add_gtest(depthcue_calib_tests
    SOURCES stereo_calibrator_test.cpp
    LIBS depthcue_calib depthcue_sim_unrectified depthcue_stereo_all)
  if(TARGET depthcue_calib_tests)
    target_include_directories(depthcue_calib_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/sim)
  endif()
endif()
