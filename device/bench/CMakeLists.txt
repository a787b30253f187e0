# Benchmark programs of the device service and the transport (docs/BENCHMARKS.md,
# "Device service and transport"). Not tests: they print numbers.
if(NOT TARGET depthcue_protocol OR NOT TARGET spdlog::spdlog OR NOT TARGET CLI11::CLI11)
  return()
endif()
add_executable(depthcue-bench-device device_bench.cpp)
target_link_libraries(depthcue-bench-device PRIVATE depthcue_device depthcue_frame_sources depthcue_host
                                            CLI11::CLI11 nlohmann_json::nlohmann_json depthcue_warnings)
if(TARGET depthcue_codec)
  add_executable(depthcue-bench-transport transport_bench.cpp)
  target_link_libraries(depthcue-bench-transport PRIVATE depthcue_device depthcue_frame_sources depthcue_host
                                                 depthcue_codec CLI11::CLI11 nlohmann_json::nlohmann_json
                                                 depthcue_warnings)
else()
  message(STATUS "depthcue: skipping depthcue-bench-transport (no depthcue_codec)")
endif()
