# depthcue-camera-bench: a headless host-SDK client that measures a running
# depthcued end to end (fps, frames lost, latency, stages, cold start) and writes
# a JSON report; tools/gpu/run_camera.sh drives it (docs/BENCHMARKS.md).
if(NOT TARGET depthcue_host OR NOT TARGET CLI11::CLI11 OR NOT TARGET nlohmann_json::nlohmann_json)
  message(STATUS "depthcue: skipping depthcue-camera-bench (needs the host SDK, CLI11 and nlohmann_json)")
  return()
endif()
add_library(depthcue_camera_report STATIC camera_report.cpp)
target_include_directories(depthcue_camera_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(depthcue_camera_report PUBLIC depthcue_host nlohmann_json::nlohmann_json
                                             PRIVATE depthcue_warnings)
add_executable(depthcue-camera-bench main.cpp)
target_link_libraries(depthcue-camera-bench PRIVATE depthcue_camera_report depthcue_host CLI11::CLI11 depthcue_warnings)
install(TARGETS depthcue-camera-bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)
depthcue_install_rpath(depthcue-camera-bench ${CMAKE_INSTALL_BINDIR})
