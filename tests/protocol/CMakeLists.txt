# Tests of sdk/protocol: framing, adapter, TCP transport and discovery on loopback.
if(NOT TARGET depthcue_protocol)
  return()
endif()
depthcue_add_gtest(depthcue_protocol_tests
  SOURCES framing_test.cpp adapter_test.cpp calibration_config_test.cpp focus_config_test.cpp
          refinement_temporal_config_test.cpp
          tcp_test.cpp discovery_test.cpp utf8_test.cpp auth_test.cpp
  LIBS depthcue_protocol
  LABELS protocol)
