# Tests of the synthetic camera and the replay reader (device/sim).
depthcue_add_gtest(depthcue_sim_tests
  SOURCES test_street_scene.cpp
  LIBS depthcue_sim)
# The replay reader decodes with OpenCV; the tests write their folders with the
# SDK's OpenCV image I/O.
if(TARGET depthcue_sdk_cv)
  depthcue_add_gtest(depthcue_sim_replay_tests
    SOURCES test_replay.cpp
    LIBS depthcue_sim depthcue_sdk_cv)
endif()
# The unrectified synthetic camera (needs OpenCV, like its library).
if(TARGET depthcue_sim_unrectified)
  depthcue_add_gtest(depthcue_sim_unrectified_tests
    SOURCES test_unrectified_scene.cpp
    LIBS depthcue_sim_unrectified depthcue_stereo_all)
endif()
# The synthetic capture backend's unrectified mode (device/capture/sim); only the
# capture backends, not the service.
if(TARGET depthcue_sim_unrectified AND TARGET depthcue_sim_sources)
  depthcue_add_gtest(depthcue_sim_unrectified_source_tests
    SOURCES test_unrectified_source.cpp
    LIBS depthcue_frame_sources depthcue_sim_unrectified)
endif()
# The unrectified option of the synthetic backend in every build (refused by name
# without OpenCV).
if(TARGET depthcue_sim_sources)
  depthcue_add_gtest(depthcue_sim_source_mode_tests
    SOURCES test_synthetic_source_modes.cpp
    LIBS depthcue_frame_sources)
  if(TARGET depthcue_sim_source_mode_tests AND TARGET depthcue_sim_unrectified)
    target_compile_definitions(depthcue_sim_source_mode_tests PRIVATE DEPTHCUE_TEST_HAVE_UNRECTIFIED=1)
  endif()
endif()
