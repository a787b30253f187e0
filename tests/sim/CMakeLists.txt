# Tests of the synthetic camera and the replay reader (device/sim).
depthcue_add_gtest(depthcue_sim_tests
  SOURCES test_street_scene.cpp
  LIBS depthcue_sim)
