# depthcued: the device service executable.
# (device/service, which defines depthcue_device, is configured after this
# folder: the same conditions as there, and the library is linked by name.)
if(NOT TARGET depthcue_protocol OR NOT TARGET spdlog::spdlog)
  message(STATUS "depthcue: skipping depthcued (no protocol or spdlog)")
  return()
endif()
if(NOT TARGET CLI11::CLI11)
  message(STATUS "depthcue: skipping depthcued (CLI11 not found)")
  return()
endif()
add_executable(depthcued main.cpp)
target_link_libraries(depthcued PRIVATE depthcue_device depthcue_frame_sources CLI11::CLI11 depthcue_warnings)
install(TARGETS depthcued RUNTIME DESTINATION bin)
