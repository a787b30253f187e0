# depthcue-bench-h264: the H.264 stream codec on the synthetic street against
# JPEG, and the stream's glass-to-glass latency through the service and the
# host SDK (docs/BENCHMARKS.md, "H.264 stream codec"). Not a test: it prints numbers.
if(NOT TARGET depthcue_codec_h264 OR NOT TARGET depthcue_codec OR NOT TARGET depthcue_device OR
   NOT TARGET depthcue_host OR NOT TARGET depthcue_sim OR NOT TARGET CLI11::CLI11)
  message(STATUS "depthcue: skipping tools/bench_h264 (needs H.264, JPEG, the device service, the host SDK, "
                 "the synthetic street and CLI11)")
  return()
endif()
add_executable(depthcue-bench-h264 main.cpp)
target_link_libraries(depthcue-bench-h264 PRIVATE depthcue_codec_h264 depthcue_codec depthcue_device
                                          depthcue_frame_sources depthcue_host depthcue_sim depthcue_backends
                                          CLI11::CLI11 nlohmann_json::nlohmann_json depthcue_warnings depthcue_opt)
