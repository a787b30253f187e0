# depthcue-ctl: the field configuration CLI, built on the host SDK.
if(NOT TARGET depthcue_host OR NOT TARGET CLI11::CLI11 OR NOT TARGET nlohmann_json::nlohmann_json)
  message(STATUS "depthcue: skipping depthcue-ctl (needs the host SDK, CLI11 and nlohmann_json)")
  return()
endif()
add_executable(depthcue-ctl main.cpp)
# The protocol comes with the host SDK (libdepthcue_host.so carries it).
target_link_libraries(depthcue-ctl PRIVATE depthcue_host CLI11::CLI11 nlohmann_json::nlohmann_json
                                   depthcue_warnings)
install(TARGETS depthcue-ctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)
depthcue_install_rpath(depthcue-ctl ${CMAKE_INSTALL_BINDIR})
# OpenCV FileStorage calibrations (`calibration load FILE.yml`) where the build has OpenCV.
if(TARGET depthcue_stereo_cv)
  target_link_libraries(depthcue-ctl PRIVATE depthcue_stereo_cv)
endif()
# `calibrate`: field calibration from chessboard views (depthcue_calib, OpenCV).
if(TARGET depthcue_calib)
  target_link_libraries(depthcue-ctl PRIVATE depthcue_calib)
  target_compile_definitions(depthcue-ctl PRIVATE DEPTHCUE_CTL_WITH_CALIB=1)
endif()
