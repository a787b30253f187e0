# The simulated capture backends: "synthetic" (the street scene) and "replay:DIR"
# (stereo pairs from disk), adapters from device/sim to the FrameSource interface.
# Built where device/sim's library exists (device/ adds sim/ before capture/).
# depthcue_sim_sources joins depthcue_frame_sources (device/capture).
if(NOT TARGET depthcue_sim)
  message(STATUS "depthcue: device/capture/sim: no simulated street scene (device/sim) in this build: "
                 "only the test-pattern source is available")
  return()
endif()
add_library(depthcue_sim_sources OBJECT src/synthetic_source.cpp src/replay_source.cpp)
target_link_libraries(depthcue_sim_sources PUBLIC depthcue_capture depthcue_sim PRIVATE depthcue_warnings)
# The synthetic source's unrectified mode (SourceOptions::unrectified) needs the
# unrectified scene, built only with OpenCV; without it the mode is refused by name.
if(TARGET depthcue_sim_unrectified)
  target_link_libraries(depthcue_sim_sources PUBLIC depthcue_sim_unrectified)
  target_compile_definitions(depthcue_sim_sources PRIVATE DEPTHCUE_SOURCES_WITH_UNRECTIFIED=1)
endif()
