# Benchmark programs of the device service and the transport (docs/BENCHMARKS.md,
# "Device service and transport"): the service (device/) with the host SDK (host/)
# as its client, so they live here, above both. Not tests: they print numbers.
if(NOT TARGET depthcue_device OR NOT TARGET depthcue_host OR NOT TARGET CLI11::CLI11)
  message(STATUS "depthcue: skipping tools/bench_device (no device service, host SDK or CLI11)")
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
