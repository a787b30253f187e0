# depthcue-render: the offline renderer (docs/RENDER.md). Needs OpenCV (PNG/JPEG)
# and CLI11, skipped with a message where either is missing; its --right mode takes
# any stereo backend of depthcue::stereo_all, --backend any of depthcue::pipeline_all.
if(NOT TARGET depthcue_sdk_cv)
  message(STATUS "depthcue: skipping depthcue-render: OpenCV not available")
  return()
endif()
if(NOT TARGET CLI11::CLI11)
  message(STATUS "depthcue: skipping depthcue-render: CLI11 not found")
  return()
endif()
add_executable(depthcue-render main.cpp render_options.cpp)
target_link_libraries(depthcue-render PRIVATE depthcue_sdk_cv depthcue::pipeline_all depthcue::stereo_all CLI11::CLI11
                      depthcue_warnings depthcue_opt)
install(TARGETS depthcue-render RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)
