# The host SDK integrators link:
#   depthcue_host         libdepthcue_host.so: the C++ API (depthcue/host/device.h) and the
#                         whole control protocol with its generated protobuf code
#                         (depthcue_protocol, depthcue_proto). protobuf registers a schema
#                         once per process (a second copy of the generated code aborts the
#                         process), so this is the one object that carries it: the C ABI,
#                         the GStreamer plugin, the Python module and depthcue-ctl link it
#                         instead of holding copies, and an application that links the SDK
#                         can load the plugin.
#   depthcue_host_c       libdepthcue_host_c.so: the C ABI (depthcue/host/depthcue_c.h), on
#                         libdepthcue_host.so.
#   depthcue_host_static  the same objects as a static library, for depthcued's set-up page
#                         (a client of the service in the daemon's own process), so that the
#                         device side needs no host library installed.
if(NOT TARGET depthcue_protocol)
  message(STATUS "depthcue: skipping host/sdk (no depthcue_protocol: protobuf not found)")
  return()
endif()
# The Device's parts (src/device_impl.h): the facade, the connection and its I/O loop,
# the subscriptions, the USB camera listing; then frame files, the picture watch and
# the frame decoder.
add_library(depthcue_host_objects OBJECT
  src/device.cpp src/connection.cpp src/subscriptions.cpp src/usb_cameras.cpp
  src/frame_file.cpp src/picture_watch.cpp src/frame_decoder.cpp)
target_include_directories(depthcue_host_objects PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Hidden but for what the headers mark DEPTHCUE_HOST_API (depthcue/host/export.h).
set_target_properties(depthcue_host_objects PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_libraries(depthcue_host_objects PUBLIC depthcue_protocol depthcue_sdk depthcue_codec_annex_b Threads::Threads
                                            PRIVATE depthcue_warnings depthcue_opt)
if(TARGET depthcue_codec)
  target_link_libraries(depthcue_host_objects PRIVATE depthcue_codec)
  target_compile_definitions(depthcue_host_objects PRIVATE DEPTHCUE_WITH_CODEC=1)
endif()
if(TARGET depthcue_sdk_cv)
  target_link_libraries(depthcue_host_objects PRIVATE depthcue_sdk_cv)
  target_compile_definitions(depthcue_host_objects PRIVATE DEPTHCUE_WITH_CV=1)
endif()
# usb:// where host/usb's libusb part is built; without it, Device::connect("usb://...")
# is kUnavailable "built without USB support".
if(TARGET depthcue_usb_host)
  target_link_libraries(depthcue_host_objects PRIVATE depthcue_usb_host)
  target_compile_definitions(depthcue_host_objects PRIVATE DEPTHCUE_WITH_USB=1)
endif()
# H.264: FrameDecoder decodes through depthcue_codec_h264 where it is built (else it
# answers kUnavailable for H.264 frames); the NAL units of a frame (annex_b.h) are
# offered in every build.
if(TARGET depthcue_codec_h264)
  target_link_libraries(depthcue_host_objects PRIVATE depthcue_codec_h264)
  target_compile_definitions(depthcue_host_objects PRIVATE DEPTHCUE_WITH_H264=1)
endif()

add_library(depthcue_host_static STATIC)
target_link_libraries(depthcue_host_static PUBLIC depthcue_host_objects)

add_library(depthcue_host SHARED)
# The objects, and the protocol and its generated code whole (an integrator's or a
# tool's use of any of it resolves here, never to a second copy). The archives are
# named again by the objects' usage requirements; with every member already in,
# nothing more is taken from them.
target_link_libraries(depthcue_host PRIVATE depthcue_host_objects)
target_link_options(depthcue_host PRIVATE "LINKER:--whole-archive" $<TARGET_FILE:depthcue_protocol>
                    $<TARGET_FILE:depthcue_proto> "LINKER:--no-whole-archive")
# What a consumer compiles against: the SDK's headers and those they include (the
# protocol's, the core's, the stereo calibration's, the generated messages', as
# system headers), the core (depthcue::core: what the objects do not carry comes
# from it), protobuf (the generated headers' inline code) and threads. In the build
# tree also depthcue_stereo, for what of it a program uses beyond what this library
# carries.
target_include_directories(depthcue_host PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:$<TARGET_PROPERTY:depthcue_protocol,INTERFACE_INCLUDE_DIRECTORIES>>
  $<BUILD_INTERFACE:$<TARGET_PROPERTY:depthcue_codec_annex_b,INTERFACE_INCLUDE_DIRECTORIES>>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_include_directories(depthcue_host SYSTEM PUBLIC
  $<BUILD_INTERFACE:$<TARGET_PROPERTY:depthcue_proto,INTERFACE_INCLUDE_DIRECTORIES>>)
target_link_libraries(depthcue_host PUBLIC depthcue_sdk protobuf::libprotobuf Threads::Threads
                                           $<BUILD_INTERFACE:depthcue_stereo>)
# Exported: of the SDK's own code, what its headers mark DEPTHCUE_HOST_API (its
# sources are compiled hidden); of the archives linked in, every symbol that names
# depthcue (the protocol, ::v1 and the core's, their type information, the schema's
# descriptor tables); hidden: the third-party code linked in (nlohmann_json, the std::
# instantiations of other types). exports.map says why that pattern is wide.
target_link_options(depthcue_host PRIVATE "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/exports.map")
set_target_properties(depthcue_host PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${DEPTHCUE_SOVERSION}
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/exports.map
  EXPORT_NAME host)
add_library(depthcue::host ALIAS depthcue_host)

# The C ABI, on libdepthcue_host.so: only depthcue_* exported (exports_c.map). The
# calibration file readers come from depthcue_stereo (no protocol in them).
add_library(depthcue_host_c SHARED src/c_api.cpp)
target_include_directories(depthcue_host_c PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(depthcue_host_c PRIVATE depthcue_host depthcue_stereo depthcue_warnings depthcue_opt)
target_link_options(depthcue_host_c PRIVATE "LINKER:--version-script=${CMAKE_CURRENT_SOURCE_DIR}/exports_c.map")
set_target_properties(depthcue_host_c PROPERTIES
  VERSION ${PROJECT_VERSION} SOVERSION ${DEPTHCUE_SOVERSION}
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/exports_c.map
  EXPORT_NAME host_c)
add_library(depthcue::host_c ALIAS depthcue_host_c)
depthcue_install_rpath(depthcue_host_c ${CMAKE_INSTALL_LIBDIR})

if(NOT DEPTHCUE_FUZZ AND NOT DEPTHCUE_SANITIZE)
  # Every symbol resolved at link time (a library that would fail to load fails the
  # build); not under sanitizers, whose runtime the executable brings.
  target_link_options(depthcue_host PRIVATE "LINKER:--no-undefined")
  target_link_options(depthcue_host_c PRIVATE "LINKER:--no-undefined")
endif()

# Installed (cmake/DepthcueInstall.cmake writes the package files): the libraries
# (component host; the namelinks with the headers, component host-dev), and the
# headers of the SDK and of what they include.
install(TARGETS depthcue_host depthcue_host_c EXPORT depthcueTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT host NAMELINK_COMPONENT host-dev)
install(DIRECTORY include/depthcue/host DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/depthcue COMPONENT host-dev
        FILES_MATCHING PATTERN "*.h")
# The stereo calibration's types, which the protocol's and the SDK's headers use
# (the rest of sdk/stereo is not part of the SDK).
install(FILES ${PROJECT_SOURCE_DIR}/sdk/stereo/include/depthcue/stereo/calibration.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/depthcue/stereo COMPONENT host-dev)
