# depthcue_protocol: the control protocol both sides link: framing with hard size
# limits (transport-agnostic), the TCP transport, UDP discovery, the domain types
# of the protocol and the one adapter between them and the generated depthcue.v1
# types. Needs protobuf (depthcue_proto, proto/); skipped without it.
if(NOT TARGET depthcue_proto)
  message(STATUS "depthcue: skipping sdk/protocol (protobuf not found)")
  return()
endif()
if(NOT nlohmann_json_FOUND)
  message(STATUS "depthcue: skipping sdk/protocol (nlohmann_json not found)")
  return()
endif()
# The handshake's HMAC-SHA256 proofs and the credentials' random secrets (auth.h).
find_package(OpenSSL)
if(NOT OpenSSL_FOUND)
  message(STATUS "depthcue: skipping sdk/protocol (OpenSSL not found: libssl-dev)")
  return()
endif()
add_library(depthcue_protocol STATIC
  src/adapter.cpp
  src/auth.cpp
  src/config_paths.cpp
  src/discovery.cpp
  src/framing.cpp
  src/tcp.cpp
  src/types.cpp
  src/utf8.cpp
  src/version.cpp)
target_include_directories(depthcue_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(depthcue_protocol
  PUBLIC depthcue_sdk depthcue_stereo depthcue_proto Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json OpenSSL::Crypto depthcue_warnings)
add_library(depthcue::protocol ALIAS depthcue_protocol)
# Its headers are the host SDK's (depthcue/host/device.h includes them): installed with it.
install(DIRECTORY include/depthcue/protocol DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/depthcue COMPONENT host-dev
        FILES_MATCHING PATTERN "*.h")
