# Tests of the GStreamer source element depthcuesrc (host/gst): its pure parts,
# and pipelines (in process with gst_parse_launch, and gst-launch-1.0 /
# gst-inspect-1.0 as programs) against a real depthcued process on loopback.
# The pipeline program asks the device through depthcue-ctl. It links the static
# libraries for their headers only; nothing of them that it does not call ends up
# in it.
if(NOT TARGET gstdepthcue OR NOT TARGET depthcue-ctl)
  return()
endif()
pkg_check_modules(GSTREAMER_APP QUIET IMPORTED_TARGET gstreamer-app-1.0)
find_program(DEPTHCUE_GST_LAUNCH gst-launch-1.0)
find_program(DEPTHCUE_GST_INSPECT gst-inspect-1.0)
if(NOT GSTREAMER_APP_FOUND OR NOT DEPTHCUE_GST_LAUNCH OR NOT DEPTHCUE_GST_INSPECT)
  message(STATUS "depthcue: skipping the GStreamer tests (gstreamer-app-1.0, gst-launch-1.0 or gst-inspect-1.0 "
                 "not found: gstreamer1.0-tools, libgstreamer-plugins-base1.0-dev)")
  return()
endif()
depthcue_add_gtest(depthcue_gst_tests
  SOURCES gst_parts_test.cpp depthcuesrc_test.cpp
  LIBS depthcue_gst_parts depthcue_device PkgConfig::GSTREAMER_APP
  LABELS gst)
if(TARGET depthcue_gst_tests)
  target_include_directories(depthcue_gst_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/device)
  target_compile_definitions(depthcue_gst_tests PRIVATE
    DEPTHCUED_PATH="$<TARGET_FILE:depthcued>"
    DEPTHCUE_CTL_PATH="$<TARGET_FILE:depthcue-ctl>"
    DEPTHCUE_GST_PLUGIN_DIR="$<TARGET_FILE_DIR:gstdepthcue>"
    DEPTHCUE_GST_LAUNCH="${DEPTHCUE_GST_LAUNCH}"
    DEPTHCUE_GST_INSPECT="${DEPTHCUE_GST_INSPECT}")
  add_dependencies(depthcue_gst_tests depthcued depthcue-ctl gstdepthcue)
endif()

# The SDK, the C ABI and the plugin in one process (an application that configures
# the camera through the SDK and shows it through depthcuesrc): one copy of the
# protocol's schema, in libdepthcue_host.so.
depthcue_add_gtest(depthcue_gst_sdk_tests
  SOURCES sdk_and_plugin_test.cpp
  LIBS depthcue_host depthcue_host_c depthcue_device PkgConfig::GSTREAMER_APP
  LABELS gst)
if(TARGET depthcue_gst_sdk_tests)
  target_include_directories(depthcue_gst_sdk_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/device)
  target_compile_definitions(depthcue_gst_sdk_tests PRIVATE
    DEPTHCUED_PATH="$<TARGET_FILE:depthcued>"
    DEPTHCUE_GST_PLUGIN_DIR="$<TARGET_FILE_DIR:gstdepthcue>")
  add_dependencies(depthcue_gst_sdk_tests depthcued gstdepthcue)
endif()
