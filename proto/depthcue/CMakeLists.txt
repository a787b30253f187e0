# depthcue_proto: the control protocol schema (package depthcue.v1), compiled to
# C++ with protoc. Skipped, with a message, where protobuf is missing (the GPU
# machine): the protocol, the device service, the host SDK and the CLI skip too.
if(NOT DEPTHCUE_HAVE_PROTOBUF)
  message(STATUS "depthcue: skipping proto (protobuf not found)")
  return()
endif()
if(TARGET protobuf::protoc)
  set(DEPTHCUE_PROTOC $<TARGET_FILE:protobuf::protoc>)
else()
  set(DEPTHCUE_PROTOC ${Protobuf_PROTOC_EXECUTABLE})
endif()

set(proto_root ${PROJECT_SOURCE_DIR}/proto)
set(gen_root ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(GLOB proto_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/v1/*.proto)
set(gen_sources "")
set(gen_headers "")
foreach(p ${proto_files})
  get_filename_component(stem ${p} NAME_WE)
  set(cc ${gen_root}/depthcue/v1/${stem}.pb.cc)
  set(h ${gen_root}/depthcue/v1/${stem}.pb.h)
  add_custom_command(
    OUTPUT ${cc} ${h}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${gen_root}
    COMMAND ${DEPTHCUE_PROTOC} --proto_path=${proto_root} --cpp_out=${gen_root} ${p}
    DEPENDS ${proto_files}
    COMMENT "protoc depthcue/v1/${stem}.proto"
    VERBATIM)
  list(APPEND gen_sources ${cc})
  list(APPEND gen_headers ${h})
endforeach()

add_library(depthcue_proto STATIC ${gen_sources} ${gen_headers})
target_include_directories(depthcue_proto SYSTEM PUBLIC ${gen_root} ${Protobuf_INCLUDE_DIRS})
target_link_libraries(depthcue_proto PUBLIC protobuf::libprotobuf)
add_library(depthcue::proto ALIAS depthcue_proto)
# The schema (for integrators who speak the protocol themselves: protoc
# -I<prefix>/include) and the generated headers the host SDK's headers include.
install(FILES ${proto_files} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/depthcue/v1 COMPONENT host-dev)
install(FILES ${gen_headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/depthcue/v1 COMPONENT host-dev)
