# depthcue_calib: stereo calibration in the field from chessboard views (OpenCV
# calib3d): the one implementation `depthcue-ctl calibrate` and the set-up page's
# wizard share (docs/FIELD.md).
if(NOT TARGET depthcue_stereo_cv)
  message(STATUS "depthcue: skipping depthcue_calib (field calibration needs OpenCV)")
  return()
endif()
add_library(depthcue_calib STATIC src/stereo_calibrator.cpp)
target_include_directories(depthcue_calib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_calib PUBLIC depthcue_stereo depthcue_sdk PRIVATE depthcue_stereo_cv ${OpenCV_LIBS}
                      depthcue_warnings depthcue_opt)
target_include_directories(depthcue_calib PRIVATE ${OpenCV_INCLUDE_DIRS})
add_library(depthcue::calib ALIAS depthcue_calib)
