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
# One registry for every gst test, built once before them (gst_registry_setup.cpp):
# a test process that found it fresh would scan every installed plugin itself,
# slowly, and under ASan LeakSanitizer would report GLib's arrays of that scan.
set(DEPTHCUE_GST_TEST_REGISTRY ${CMAKE_CURRENT_BINARY_DIR}/gst-test-registry.bin)
add_executable(depthcue_gst_registry_setup gst_registry_setup.cpp)
target_link_libraries(depthcue_gst_registry_setup PRIVATE PkgConfig::GSTREAMER_APP depthcue_warnings)
target_compile_definitions(depthcue_gst_registry_setup PRIVATE
  DEPTHCUE_GST_PLUGIN_DIR="$<TARGET_FILE_DIR:gstdepthcue>"
  DEPTHCUE_GST_REGISTRY="${DEPTHCUE_GST_TEST_REGISTRY}")
add_dependencies(depthcue_gst_registry_setup gstdepthcue)
set_property(GLOBAL APPEND PROPERTY DEPTHCUE_TEST_EXECUTABLES depthcue_gst_registry_setup)
set_property(GLOBAL APPEND PROPERTY DEPTHCUE_TEST_EXECUTABLES_gst depthcue_gst_registry_setup)
add_test(NAME gst.registry COMMAND depthcue_gst_registry_setup)
set_tests_properties(gst.registry PROPERTIES FIXTURES_SETUP gst_registry LABELS gst)
if(DEPTHCUE_SANITIZE STREQUAL "address")
  # The scan makes GLib's quark table outgrow its array twice (2048, then 4096
  # interned strings), and GLib leaves each old array allocated on purpose, for
  # readers that hold no lock: LeakSanitizer reports them (16 and 32 KiB from
  # g_malloc). Only this program, which runs no code of ours but the plugin's
  # registration, goes without leak checks; the tests, with the registry cached,
  # keep them (one that loads gst-libav still grows the table: docs/SECURITY.md).
  set_tests_properties(gst.registry PROPERTIES ENVIRONMENT_MODIFICATION "ASAN_OPTIONS=string_append::detect_leaks=0")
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
    DEPTHCUE_GST_INSPECT="${DEPTHCUE_GST_INSPECT}"
    DEPTHCUE_GST_REGISTRY="${DEPTHCUE_GST_TEST_REGISTRY}")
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
    DEPTHCUE_GST_PLUGIN_DIR="$<TARGET_FILE_DIR:gstdepthcue>"
    DEPTHCUE_GST_REGISTRY="${DEPTHCUE_GST_TEST_REGISTRY}")
  add_dependencies(depthcue_gst_sdk_tests depthcued gstdepthcue)
endif()
if(DEPTHCUE_TEST_SHARDS)
  # Shards (the sanitizer presets): the tests' names are known here. Which shard
  # holds the libav test is gtest's choice, so every shard of its program unwinds
  # fully under ASan (slower allocations for the program's other cases too).
  set_tests_properties(${depthcue_gst_tests_TESTS} ${depthcue_gst_sdk_tests_TESTS} PROPERTIES
    FIXTURES_REQUIRED gst_registry)
  if(DEPTHCUE_SANITIZE STREQUAL "address")
    set_tests_properties(${depthcue_gst_tests_TESTS} PROPERTIES
      ENVIRONMENT_MODIFICATION "ASAN_OPTIONS=string_append::fast_unwind_on_malloc=0")
  endif()
else()
  # The discovered tests of both programs need it (their names are known only when
  # CTest reads the discovery's files, after which this one is read).
  set(_gst_fixture_file ${CMAKE_CURRENT_BINARY_DIR}/gst_registry_fixture.cmake)
  file(WRITE ${_gst_fixture_file}
    "foreach(_t IN LISTS depthcue_gst_tests_TESTS depthcue_gst_sdk_tests_TESTS)\n"
    "  set_tests_properties(\"\${_t}\" PROPERTIES FIXTURES_REQUIRED gst_registry)\n"
    "endforeach()\n")
  if(DEPTHCUE_SANITIZE STREQUAL "address")
    # This test's decoder loads gst-libav, which grows GLib's quark table past its first
    # array; GLib leaves that array allocated on purpose. Its stack reaches the library
    # constructor that made it (what tools/sanitizers/lsan.supp names, the asan test
    # presets' LSAN_OPTIONS) only with full unwinding, slower, so for this test alone.
    file(APPEND ${_gst_fixture_file}
      "foreach(_t IN LISTS depthcue_gst_tests_TESTS)\n"
      "  if(_t STREQUAL \"DepthcueSrc.H264AccessUnitsThatADecoderDownstreamShows\")\n"
      "    set_tests_properties(\"\${_t}\" PROPERTIES\n"
      "      ENVIRONMENT_MODIFICATION \"ASAN_OPTIONS=string_append::fast_unwind_on_malloc=0\")\n"
      "  endif()\n"
      "endforeach()\n")
  endif()
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${_gst_fixture_file})
endif()
