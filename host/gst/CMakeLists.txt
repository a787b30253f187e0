# host/gst: the GStreamer plugin libgstdepthcue.so with the source element
# depthcuesrc (docs/SDK.md, "GStreamer"), on the host SDK (depthcue_host).
# Needs GStreamer 1.x with its base and video libraries (Debian 12: 1.22,
# libgstreamer1.0-dev and libgstreamer-plugins-base1.0-dev). The plugin is
# written to BUILD/lib/gstreamer-1.0/, so GST_PLUGIN_PATH=BUILD/lib/gstreamer-1.0
# finds it in the build tree; installed, it goes where GStreamer looks.
set(DEPTHCUE_GSTREAMER "AUTO" CACHE STRING "Build the GStreamer plugin (host/gst): AUTO (if found), ON, OFF")
if(DEPTHCUE_GSTREAMER STREQUAL "OFF")
  return()
endif()
# After host/sdk (host/CMakeLists.txt): depthcue_host exists wherever protobuf was found.
if(NOT TARGET depthcue_host)
  depthcue_optional(DEPTHCUE_HAVE_GSTREAMER "${DEPTHCUE_GSTREAMER}" OFF "host/gst needs the host SDK (protobuf)")
  return()
endif()
if(PkgConfig_FOUND)
  pkg_check_modules(GSTREAMER QUIET IMPORTED_TARGET gstreamer-1.0>=1.20 gstreamer-base-1.0>=1.20 gstreamer-video-1.0>=1.20)
endif()
depthcue_optional(DEPTHCUE_HAVE_GSTREAMER "${DEPTHCUE_GSTREAMER}" GSTREAMER_FOUND
                  "GStreamer >= 1.20 (gstreamer-1.0, -base, -video) not found: no GStreamer plugin")
if(NOT DEPTHCUE_HAVE_GSTREAMER)
  return()
endif()

# The element's pure parts (timestamps, caps and buffers, settings, latency):
# the plugin and its unit tests link them.
add_library(depthcue_gst_parts STATIC src/exposure_clock.cpp src/frame_caps.cpp src/source_settings.cpp)
target_include_directories(depthcue_gst_parts PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(depthcue_gst_parts PUBLIC depthcue_host PkgConfig::GSTREAMER PRIVATE depthcue_warnings depthcue_opt)
set_target_properties(depthcue_gst_parts PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)

add_library(gstdepthcue MODULE src/plugin.cpp src/depthcue_src.cpp)
target_link_libraries(gstdepthcue PRIVATE depthcue_gst_parts depthcue_host PkgConfig::GSTREAMER
                                          depthcue_warnings depthcue_opt)
# The host SDK, with the protocol and its generated code, is libdepthcue_host.so,
# shared with an application that links it too (one copy of the schema in the
# process). Only the plugin's entry point is exported: its own code and the static
# libraries inside (the element's parts, the core) stay private to it.
set_target_properties(gstdepthcue PROPERTIES
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib/gstreamer-1.0)
target_link_options(gstdepthcue PRIVATE -Wl,--exclude-libs,ALL)
if(NOT DEPTHCUE_FUZZ AND NOT DEPTHCUE_SANITIZE)
  # Every symbol resolved at link time (a plugin that would fail to load fails
  # the build); not under sanitizers, whose runtime the executable brings.
  target_link_options(gstdepthcue PRIVATE -Wl,--no-undefined)
endif()
# With prefix /usr on Debian: /usr/lib/<multiarch>/gstreamer-1.0, GStreamer's own.
install(TARGETS gstdepthcue LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/gstreamer-1.0 COMPONENT gst)
depthcue_install_rpath(gstdepthcue ${CMAKE_INSTALL_LIBDIR}/gstreamer-1.0)
